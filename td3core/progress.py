"""How far a training run has come, for whoever watches it: `progress.json` in each member's run folder.

While a member trains, its folder holds `progress.json` (docs/run-contract.md), rewritten atomically
every EVERY_SECONDS, at the process's first step and at each checkpoint; it is removed when the
member's folder is written, so a finished run's files are what they always were. A killed process
leaves its last one behind: the step it had reached and the step of the checkpoint it resumes from.
The workflow's progress line sums these over an invocation's runs (workflow/td3workflow/progress_report.py).

The file is advisory: it is written beside the results, never read by training, touches no random
stream, and a failure to write it never stops a run. Standard library only: the workflow reads it in
the snakemake process, which never imports torch.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
import time
from pathlib import Path

FILE = "progress.json"
EVERY_SECONDS = 10.0  # how stale the file may be while the run trains


def read(folder: Path) -> dict | None:
    """A run folder's progress file, or None where there is none (or it cannot be read)."""
    try:
        data = json.loads((Path(folder) / FILE).read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) and isinstance(data.get("step"), int) else None


def _write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


class ProgressFiles:
    """The progress files of a group's members (folders[k]: member k's run folder)."""

    def __init__(
        self, folders: list[Path], active: list[int], total_steps: int, from_step: int, checkpoint_step: int | None
    ):
        self.folders = [Path(f) for f in folders]
        self.open = set(active)  # members still training (one that diverged before a checkpoint has its folder)
        self.fields = {
            "total_steps": total_steps,
            "from_step": from_step,  # where this process started: 0, or the checkpoint it resumed
            "checkpoint_step": checkpoint_step,  # the checkpoint a rerun resumes from; None: none yet
            "pid": os.getpid(),
            "started_at": time.time(),  # when this process started (seconds since the epoch)
        }
        self.due = 0.0
        self.update(from_step, force=True)

    def update(self, step: int, force: bool = False) -> None:
        """Rewrite the open members' files when EVERY_SECONDS have passed (or `force`)."""
        now = time.monotonic()
        if not force and now < self.due:
            return
        self.due = now + EVERY_SECONDS
        text = json.dumps({"step": step, **self.fields, "updated_at": time.time()}) + "\n"
        for k in sorted(self.open):
            with contextlib.suppress(OSError):  # advisory: a full disk or a read-only folder never stops training
                _write(self.folders[k] / FILE, text)

    def checkpoint(self, step: int) -> None:
        """A checkpoint at `step` was written: a rerun resumes from here."""
        self.fields["checkpoint_step"] = step
        self.update(step, force=True)

    def close(self, k: int) -> None:
        """Member k's folder was written: its progress file goes."""
        self.open.discard(k)
        (self.folders[k] / FILE).unlink(missing_ok=True)
