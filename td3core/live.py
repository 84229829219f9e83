"""The live view of a training study: every run's scalars as TensorBoard event files, while it trains.

    tensorboard --logdir results/runs        # every run of the study, updated as they train

One writer per member, into `<run folder>/tensorboard/`, so TensorBoard names each run by its
path (method, tau, d, steps, seed). Scalars, against environment steps:
- `eval/mean_return`: each evaluation (the deterministic policy's mean over its episodes);
- `value/<kind>` for every kind of values.csv, and `value/bias` (estimate_min_paired - true_value):
  each value measurement;
- `speed/member_steps_per_s`: each progress line of the log.

Event files hold wall-clock times, so they are not among a run's reproducible outputs
(docs/run-contract.md). A run that starts from step 0 removes the event files of whatever was in
its folder before; a resumed run asks TensorBoard to discard what the killed process wrote after the
checkpoint (`purge_step`), so every step shows once.
"""

from __future__ import annotations

import shutil
from pathlib import Path

FOLDER = "tensorboard"
FLUSH_SECONDS = 30  # how stale the view may be


class LiveView:
    """TensorBoard writers for the members of a group (member k writes into folders[k]/tensorboard)."""

    def __init__(self, folders: list[Path], resumed_from: int | None):
        from torch.utils.tensorboard import SummaryWriter  # 0.6 s of imports, once per job

        self.writers = []
        for folder in folders:
            logdir = Path(folder) / FOLDER
            if resumed_from is None and logdir.exists():
                shutil.rmtree(logdir)  # a run that starts over: earlier events are not its own
            # Steps up to the checkpoint's were logged by the killed process and are not repeated.
            purge = resumed_from + 1 if resumed_from is not None else None
            self.writers.append(SummaryWriter(str(logdir), purge_step=purge, flush_secs=FLUSH_SECONDS))

    def evaluation(self, k: int, step: int, mean_return: float) -> None:
        self.writers[k].add_scalar("eval/mean_return", mean_return, step)

    def measurement(self, k: int, step: int, kinds: dict[str, float]) -> None:
        w = self.writers[k]
        for kind, value in kinds.items():
            w.add_scalar(f"value/{kind}", value, step)
        w.add_scalar("value/bias", kinds["estimate_min_paired"] - kinds["true_value"], step)

    def speed(self, members: list[int], step: int, member_steps_per_s: float) -> None:
        for k in members:
            self.writers[k].add_scalar("speed/member_steps_per_s", member_steps_per_s, step)

    def flush(self) -> None:
        for w in self.writers:
            w.flush()

    def close(self, k: int) -> None:
        """Member k finished: its events are flushed and its writer closed."""
        self.writers[k].close()
