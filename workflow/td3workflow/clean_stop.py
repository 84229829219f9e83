"""A clean stop: Ctrl-C (SIGINT) or SIGTERM ends a local snakemake invocation with a short message.

    Stopped by SIGINT. Running when it came:
      train_td3_tau0_005_d2_steps2000_seeds0_1: step 1,400 of 2,000; its checkpoint (step 1,000) is kept
      final_evaluation (results/runs/td3/tau0.005_d1/steps2000/seed0/final_evaluation.csv): it reruns
    To go on, run the same command; training resumes from the checkpoints:
      .venv/bin/snakemake --cores 2 --config scale=quick

Without it, Ctrl-C raises KeyboardInterrupt wherever Snakemake's main thread is (often inside its
asyncio runner: "RuntimeError: This event loop is already running"), every job reports "Error in
rule", and a SIGINT sent to the snakemake process alone waits for the running jobs to finish. watch.py
installs `CleanStop` at `onstart`, for local execution only (on a cluster Snakemake's own Ctrl-C
cancels the cluster's jobs). Its handler, for either signal:

1. silences Snakemake's terminal output (a logging filter on its stream handlers; the log file
   under .snakemake/log keeps everything) and says in one line that it stops;
2. then, in a thread of its own (a handler may interrupt the main thread while it holds the
   scheduler's lock), stops the progress line, calls the SIGTERM handler it replaced, Snakemake's
   own graceful exit, which starts no new job and ends the invocation once the running ones have
   ended, and sends SIGTERM to every process below snakemake (the jobs; SIGKILL to any left after
   GRACE_SECONDS): td3core ends a training job at once, keeping its checkpoint (td3core/cli.py).

At `onerror` (Snakemake's hook when the invocation fails, as a stopped one does) `finish` waits for
the jobs' processes and prints the message. A second signal kills the jobs at once.
"""

from __future__ import annotations

import contextlib
import logging
import os
import shlex
import signal
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from snakemake_interface_logger_plugins.common import LogEvent

from td3core import progress

GRACE_SECONDS = 20.0
SIGNALS = (signal.SIGINT, signal.SIGTERM)
MARK = "td3_clean_stop"  # a log record with this attribute passes the silencing filter


def resume_command(argv: list[str] | None = None) -> str:
    """The command line of this invocation, as it can be typed again."""
    argv = list(sys.argv if argv is None else argv)
    if argv and argv[0].endswith(("__main__.py", "-m")):  # python -m snakemake
        argv = [sys.executable, "-m", "snakemake", *argv[1:]]
    return shlex.join(argv)


class JobTracker(logging.Handler):
    """The jobs running now, {jobid: (rule, first output)}, from Snakemake's own job events (the records
    a logger plugin receives): a job is running from its JOB_INFO until its JOB_FINISHED or JOB_ERROR."""

    def __init__(self):
        super().__init__(logging.INFO)
        self.running: dict[int, tuple[str, str]] = {}
        self._lock = threading.RLock()  # reentrant: the signal handler may interrupt the main thread in emit

    def emit(self, record: logging.LogRecord) -> None:
        event = getattr(record, "event", None)
        with self._lock:
            if event == LogEvent.JOB_INFO and getattr(record, "jobid", None) is not None:
                outputs = list(getattr(record, "output", None) or [])
                first = str(outputs[0]).split(" (")[0] if outputs else ""  # without flags: " (update)"
                self.running[record.jobid] = (getattr(record, "rule_name", "?"), first)
            elif event == LogEvent.JOB_FINISHED:
                self.running.pop(getattr(record, "job_id", None), None)
            elif event == LogEvent.JOB_ERROR:
                self.running.pop(getattr(record, "jobid", None), None)

    def snapshot(self) -> list[tuple[str, str]]:
        with self._lock:
            return [self.running[j] for j in sorted(self.running)]


@dataclass
class TrainingJob:
    """What the message says of a training job: its run folders and its checkpoint file."""

    runs: list[str]
    checkpoint: str
    steps: int


def training_job_line(name: str, job: TrainingJob) -> str:
    """One running training job, after the stop: how far its runs came and whether its checkpoint is there."""
    states = [p for p in (progress.read(Path(d)) for d in job.runs) if p]
    reached = max((p["step"] for p in states), default=None)
    saved = max((p.get("checkpoint_step") or 0 for p in states), default=0)
    where = f"step {reached:,} of {job.steps:,}; " if reached is not None else ""
    if Path(job.checkpoint).exists():
        kept = f"its checkpoint (step {saved:,}) is kept" if saved else "its checkpoint is kept"
    else:
        kept = "no checkpoint yet: it starts over"
    return f"  {name}: {where}{kept}"


def message(signame: str, running: list[tuple[str, str]], training: dict[str, TrainingJob], command: str) -> str:
    lines = [f"Stopped by {signame}." + (" Running when it came:" if running else " No job was running.")]
    for rule, output in running:
        if rule in training:
            lines.append(training_job_line(rule, training[rule]))
        else:
            lines.append(f"  {rule}{f' ({output})' if output else ''}: it reruns")
    resumes = any(rule in training for rule, _ in running)
    lines.append(f"To go on, run the same command{'; training resumes from the checkpoints' if resumes else ''}:")
    lines.append(f"  {command}")
    return "\n".join(lines)


@dataclass
class CleanStop:
    """The handler of SIGINT and SIGTERM in the snakemake process (module docstring)."""

    logger: logging.Logger
    training: dict[str, TrainingJob]  # {training rule: its job}
    on_stop: list[Callable[[], None]] = field(default_factory=list)
    command: str = field(default_factory=resume_command)
    signum: int | None = None
    tracker: JobTracker = field(default_factory=JobTracker)
    _previous: object = None
    _running: list = field(default_factory=list)
    _procs: list = field(default_factory=list)
    _signalled: threading.Event = field(default_factory=threading.Event)

    def install(self) -> CleanStop:
        """From the main thread, once the scheduler exists (onstart): it installs Snakemake's SIGTERM handler."""
        self.logger.addHandler(self.tracker)
        self._previous = signal.getsignal(signal.SIGTERM)
        for s in SIGNALS:
            signal.signal(s, self.handle)
        return self

    def handle(self, signum, frame) -> None:
        # A signal handler runs in the main thread between two bytecodes, maybe while it holds a lock
        # (a logging handler's, the scheduler's): the handler takes none that the main thread may hold;
        # its line goes out by os.write, and the rest is done by a thread of its own.
        if self.signum is not None:  # a second signal: the jobs end now
            self._signal_jobs(signal.SIGKILL)
            return
        self.signum = signum
        self._running = self.tracker.snapshot()
        for h in self.logger.handlers:  # the terminal's handlers; the log file keeps everything
            if h is not self.tracker and not isinstance(h, logging.FileHandler):
                h.addFilter(lambda record: hasattr(record, MARK))
        name = signal.Signals(signum).name
        os.write(2, f"\nStopping on {name}: ending the running jobs (training keeps its checkpoints).\n".encode())
        if not callable(self._previous):  # no handler of Snakemake's to hand over to: its own Ctrl-C
            raise KeyboardInterrupt
        threading.Thread(target=self._stop, args=(signum,), name="td3-clean-stop", daemon=True).start()

    def _stop(self, signum: int) -> None:
        for stop in self.on_stop:
            stop()
        # Snakemake's graceful exit (its SIGTERM handler) first: no new job; it ends when the running ones have.
        self._previous(signum, None)
        self._procs = self._signal_jobs(signal.SIGTERM)
        self._signalled.set()
        time.sleep(GRACE_SECONDS)
        self._signal_jobs(signal.SIGKILL)  # the last resort, should a job outlive its SIGTERM

    def _signal_jobs(self, signum: int) -> list:
        import psutil  # Snakemake's own dependency

        try:
            procs = psutil.Process().children(recursive=True)
        except psutil.Error:
            return []
        for p in procs:
            with contextlib.suppress(psutil.Error):
                p.send_signal(signum)
        return procs

    def finish(self) -> None:
        """onerror (and onsuccess): after a stop, wait for the jobs' processes and say what was kept."""
        if self.signum is None:
            return
        import psutil

        self._signalled.wait(GRACE_SECONDS)
        _, alive = psutil.wait_procs(self._procs, timeout=GRACE_SECONDS)
        for p in alive:
            with contextlib.suppress(psutil.Error):
                p.kill()
        text = message(signal.Signals(self.signum).name, self._running, self.training, self.command)
        self.logger.warning(text, extra={MARK: True})
