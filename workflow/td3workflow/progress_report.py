"""The invocation's progress line: how far the training of one snakemake invocation has come.

    progress: 3/39 runs done, 41,200/96,000 member-steps (43%), 310 member-steps/s, about 3 min left

watch.py starts it at `onstart` (never for dry runs, "Nothing to be done" or a cluster's job
processes) when the invocation trains: a daemon thread of the snakemake process that prints one
line every EVERY_SECONDS (the environment's TD3_PROGRESS_SECONDS, for tests) to Snakemake's log
(the terminal and .snakemake/log; `--quiet progress` silences it) and ends with the workflow.

It reads files, not log text: the runs the invocation trains are those of its planned training jobs
that had no run.json when it started, each with its steps; a run is done once its run.json is
there, and a run training has td3core's `progress.json` in its folder (td3core/progress.py,
docs/run-contract.md), rewritten every few seconds. The rate is the member-steps trained since the
invocation started over the seconds since then (a resumed run counts from its checkpoint), and the
time left is the member-steps left at that rate.
"""

from __future__ import annotations

import json
import os
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from td3core import progress

EVERY_SECONDS = 60.0


def every_seconds() -> float:
    """The period of the line: TD3_PROGRESS_SECONDS where set (tests), else a minute."""
    try:
        return max(float(os.environ.get("TD3_PROGRESS_SECONDS", EVERY_SECONDS)), 0.1)
    except ValueError:
        return EVERY_SECONDS


@dataclass
class Tally:
    runs_done: int
    runs: int
    steps_done: int
    steps: int
    trained: int  # member-steps trained since the invocation started
    seconds: float  # since then

    @property
    def rate(self) -> float:
        return self.trained / self.seconds if self.seconds > 0 else 0.0

    @property
    def finished(self) -> bool:
        return self.runs_done == self.runs


def time_left(seconds: float) -> str:
    if seconds < 60:
        return "under a minute left"
    if seconds < 90 * 60:
        return f"about {round(seconds / 60)} min left"
    return f"about {seconds / 3600:.1f} h left"


def line(t: Tally) -> str:
    """The progress line of a tally."""
    pct = 100 * t.steps_done // t.steps if t.steps else 100
    text = f"progress: {t.runs_done}/{t.runs} runs done, {t.steps_done:,}/{t.steps:,} member-steps ({pct}%)"
    if t.finished:
        return text
    if t.trained <= 0:
        return text + ", no step trained yet (the jobs are starting)"
    left = (t.steps - t.steps_done) / t.rate
    return text + f", {t.rate:,.0f} member-steps/s, {time_left(left)}"


class Progress:
    """The training runs of one invocation ({run folder: its steps}, those without run.json at the
    start) and how far they have come (`tally`)."""

    def __init__(self, runs: dict[str, int], clock: Callable[[], float] = time.monotonic):
        self.clock, self.t0 = clock, clock()
        self.steps = {Path(d): int(n) for d, n in runs.items()}
        # A progress file there at the start was left by a process that was killed: its run goes on
        # from its checkpoint (none: from 0), and files of this invocation's processes differ from it.
        self.stale = {d: progress.read(d) for d in self.steps}
        self.base = {d: (p or {}).get("checkpoint_step") or 0 for d, p in self.stale.items()}
        self.done: dict[Path, int] = {}  # finished runs: their completed steps (a diverged run stops early)

    def _finished_steps(self, d: Path) -> int | None:
        if d not in self.done:
            try:
                info = json.loads((d / "run.json").read_text())
            except (OSError, ValueError):
                return None
            self.done[d] = min(int(info.get("completed_steps") or self.steps[d]), self.steps[d])
        return self.done[d]

    def _step(self, d: Path) -> int:
        """The step a run not yet finished stands at (its own progress file, else where it starts)."""
        p = progress.read(d)
        if p is None or p == self.stale[d]:
            return self.base[d]
        # A process of this invocation: it started at its checkpoint, which may be older than the one
        # the stale file named (a checkpoint deleted or refused since).
        self.base[d] = min(self.base[d], int(p.get("from_step") or 0))
        return min(p["step"], self.steps[d])

    def tally(self) -> Tally:
        runs_done = steps_done = total = trained = 0
        for d, steps in self.steps.items():
            finished = self._finished_steps(d)
            now = self._step(d) if finished is None else finished
            total += steps if finished is None else finished
            steps_done += now
            trained += max(now - self.base[d], 0)
            runs_done += finished is not None
        return Tally(runs_done, len(self.steps), steps_done, total, trained, self.clock() - self.t0)


class Reporter:
    """The thread that emits `line(progress.tally())` every `every` seconds until `stop` (or until
    every run is done, which it says once)."""

    def __init__(self, progress: Progress, emit: Callable[[str], None], every: float | None = None):
        self.progress, self.emit = progress, emit
        self.every = every_seconds() if every is None else every
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._run, name="td3-progress", daemon=True)

    def start(self) -> Reporter:
        self.thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()

    def _run(self) -> None:
        while not self._stop.wait(self.every):
            try:
                t = self.progress.tally()
            except Exception:  # noqa: BLE001 - a progress line is never worth a failed workflow
                continue
            if self._stop.is_set():
                return
            self.emit(line(t))
            if t.finished:
                return
