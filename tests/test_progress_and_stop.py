"""The invocation's progress line and its clean stop: td3core's progress files, the line that
sums them (td3workflow.progress_report), the message of a stop (td3workflow.clean_stop), and, slow,
a real smoke invocation stopped with SIGINT and run again."""

from __future__ import annotations

import json
import logging
import os
import re
import signal
import subprocess
import sys
import time

import psutil
import pytest
from snakemake_interface_logger_plugins.common import LogEvent
from workflow_support import REPO, snakemake, snakemake_command

from td3core import progress
from td3core.options import RunOptions
from td3workflow import clean_stop, progress_report, study_config, study_grid


def test_progress_files_are_written_while_training_and_removed_with_the_run(tmp_path, monkeypatch):
    a, b = tmp_path / "seed0", tmp_path / "seed1"
    files = progress.ProgressFiles([a, b], [0, 1], total_steps=2000, from_step=0, checkpoint_step=None)
    assert progress.read(a)["step"] == 0 and progress.read(b)["checkpoint_step"] is None
    files.update(100)  # within EVERY_SECONDS of the last write: not rewritten
    assert progress.read(a)["step"] == 0
    monkeypatch.setattr(progress, "EVERY_SECONDS", 0.0)
    files.due = 0.0  # as if EVERY_SECONDS had passed
    files.update(300)
    assert progress.read(a)["step"] == 300
    files.checkpoint(500)
    assert progress.read(b)["checkpoint_step"] == 500 and progress.read(b)["step"] == 500
    files.close(0)  # member 0's folder is written
    files.update(700)
    assert progress.read(a) is None and progress.read(b)["step"] == 700
    assert sorted(p.name for p in b.iterdir()) == [progress.FILE]  # no temporary file left


def _progress_file(folder, **fields):
    folder.mkdir(parents=True, exist_ok=True)
    base = {"total_steps": 2000, "from_step": 0, "checkpoint_step": None, "pid": 1, "started_at": 1.0}
    (folder / progress.FILE).write_text(json.dumps({**base, **fields}))


def test_the_line_sums_runs_done_training_and_resumed(tmp_path):
    done, training, resumed, waiting = (tmp_path / n for n in ("done", "training", "resumed", "waiting"))
    # A run killed in an earlier invocation at step 1,500, its checkpoint at 1,000: it goes on from 1,000.
    _progress_file(resumed, step=1500, checkpoint_step=1000, pid=7)
    now = [100.0]
    p = progress_report.Progress({str(d): 2000 for d in (done, training, resumed, waiting)}, clock=lambda: now[0])
    t = p.tally()
    assert (t.runs_done, t.runs, t.steps_done, t.steps, t.trained) == (0, 4, 1000, 8000, 0)
    assert progress_report.line(t).endswith("no step trained yet (the jobs are starting)")
    now[0] = 200.0
    done.mkdir()
    (done / "run.json").write_text(json.dumps({"completed_steps": 800}))  # diverged at 800: done there
    _progress_file(training, step=600, pid=8, started_at=2.0)
    _progress_file(resumed, step=1400, from_step=1000, checkpoint_step=1000, pid=9, started_at=2.0)
    t = p.tally()
    assert (t.runs_done, t.runs, t.steps_done, t.steps) == (1, 4, 800 + 600 + 1400, 800 + 3 * 2000)
    assert t.trained == 800 + 600 + 400 and t.rate == pytest.approx(1800 / 100)
    assert progress_report.line(t) == (
        "progress: 1/4 runs done, 2,800/6,800 member-steps (41%), 18 member-steps/s, about 4 min left"
    )
    for d in (training, resumed, waiting):
        d.mkdir(exist_ok=True)
        (d / "run.json").write_text(json.dumps({"completed_steps": 2000}))
    t = p.tally()
    assert t.finished and progress_report.line(t) == "progress: 4/4 runs done, 6,800/6,800 member-steps (100%)"


def test_time_left_reads_in_minutes_then_hours():
    assert progress_report.time_left(30) == "under a minute left"
    assert progress_report.time_left(185) == "about 3 min left"
    assert progress_report.time_left(3 * 3600) == "about 3.0 h left"


def test_the_reporter_prints_until_stopped_and_once_everything_is_done(tmp_path, monkeypatch):
    run = tmp_path / "run"
    lines = []
    reporter = progress_report.Reporter(progress_report.Progress({str(run): 100}), lines.append, every=0.05)
    reporter.start()
    deadline = time.time() + 10
    while len(lines) < 2 and time.time() < deadline:
        time.sleep(0.05)
    assert lines and all(line.startswith("progress: 0/1 runs done") for line in lines)
    run.mkdir()
    (run / "run.json").write_text("{}")
    reporter.thread.join(10)
    assert not reporter.thread.is_alive() and lines[-1].startswith("progress: 1/1 runs done")
    monkeypatch.setenv("TD3_PROGRESS_SECONDS", "2.5")
    assert progress_report.every_seconds() == 2.5


def _record(event, **fields):
    r = logging.LogRecord("snakemake.logging", logging.INFO, __file__, 0, "", (), None)
    r.__dict__.update(event=event, **fields)
    return r


def test_the_stop_message_names_the_running_jobs_and_the_command(tmp_path):
    tracker = clean_stop.JobTracker()
    tracker.handle(_record(LogEvent.JOB_INFO, jobid=3, rule_name="train_x", output=["r/x/seed0/run.json (update)"]))
    tracker.handle(_record(LogEvent.JOB_INFO, jobid=5, rule_name="final_evaluation", output=["r/y/f.csv"]))
    tracker.handle(_record(LogEvent.JOB_INFO, jobid=6, rule_name="aggregate", output=["t.csv"]))
    tracker.handle(_record(LogEvent.JOB_FINISHED, job_id=6))
    assert tracker.snapshot() == [("train_x", "r/x/seed0/run.json"), ("final_evaluation", "r/y/f.csv")]
    seed0 = tmp_path / "x" / "seed0"
    _progress_file(seed0, step=1400, checkpoint_step=1000)
    checkpoint = tmp_path / "x" / "checkpoint-seeds0.pt"
    checkpoint.write_bytes(b"")
    training = {"train_x": clean_stop.TrainingJob([str(seed0)], str(checkpoint), 2000)}
    text = clean_stop.message("SIGINT", tracker.snapshot(), training, "snakemake --cores 2")
    assert text.splitlines() == [
        "Stopped by SIGINT. Running when it came:",
        "  train_x: step 1,400 of 2,000; its checkpoint (step 1,000) is kept",
        "  final_evaluation (r/y/f.csv): it reruns",
        "To go on, run the same command; training resumes from the checkpoints:",
        "  snakemake --cores 2",
    ]
    checkpoint.unlink()
    assert "no checkpoint yet: it starts over" in clean_stop.message("SIGTERM", tracker.snapshot(), training, "x")


def test_the_resume_command_is_the_command_line():
    assert clean_stop.resume_command([".venv/bin/snakemake", "--cores", "2", "--config", "scale=quick"]) == (
        ".venv/bin/snakemake --cores 2 --config scale=quick"
    )
    as_module = clean_stop.resume_command(["/x/snakemake/__main__.py", "-n", "a b"])
    assert as_module == f"{sys.executable} -m snakemake -n 'a b'"


@pytest.mark.slow
def test_sigint_stops_the_invocation_cleanly_and_the_same_command_resumes(tmp_path, presets):
    """A smoke invocation that trains one group shows the progress line; SIGINT to snakemake alone ends it
    within seconds with the short message, keeps the checkpoint, and the same command resumes it."""
    # A checkpoint at every 500 steps: the first comes with the end of the random steps, 1,500 before the end.
    overrides = ["scale=smoke", 'scales={"smoke": {"checkpoint_every": 500}}']
    cfg = study_config.load_config(scale="smoke")
    run = next(m.run for m in study_grid.experiment_cells(cfg, "learning_curve", presets))
    group = next(g for g in study_grid.study_groups(cfg, presets) if run in g.runs)
    target = f"{run.dir}/run.json"
    args = [target, "--cores", "1", "--config", *overrides]  # targets before --config
    checkpoint = tmp_path / RunOptions(out=group.out).checkpoint_path(group.seeds)
    out_file = tmp_path.parent / f"{tmp_path.name}-first.out"
    env = {**os.environ, "TD3_PROGRESS_SECONDS": "1"}
    with open(out_file, "w") as out:
        proc = subprocess.Popen(
            snakemake_command(tmp_path, *args), cwd=REPO, stdout=out, stderr=subprocess.STDOUT, env=env,
            start_new_session=True,
        )  # fmt: skip
    rate_line = r"progress: 0/2 runs done, [\d,]+/4,000 member-steps \(\d+%\), [\d,]+ member-steps/s, \w+"
    try:
        deadline = time.time() + 900
        while proc.poll() is None and time.time() < deadline:
            if checkpoint.exists() and re.search(rate_line, out_file.read_text()):
                break
            time.sleep(0.2)
        if proc.poll() is not None:
            pytest.skip("the run finished before it could be interrupted")
        assert checkpoint.exists(), out_file.read_text()[-3000:]
        t0 = time.time()
        proc.send_signal(signal.SIGINT)  # snakemake alone, as `kill -INT` does (Ctrl-C signals its jobs too)
        proc.wait(timeout=120)
        seconds = time.time() - t0
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    text = out_file.read_text()
    stop = text[text.index("Stopping on SIGINT") :]
    assert seconds < 60, text[-3000:]
    assert proc.returncode != 0
    assert re.search(rate_line, text)
    assert "Traceback" not in text and "Error in rule" not in text, text[-3000:]
    assert f"  {group.rule_name}: step " in stop and "is kept" in stop, stop
    assert "To go on, run the same command" in stop and f"--directory {tmp_path}" in stop, stop
    assert checkpoint.exists()
    log = (tmp_path / f"results/logs/train/{group.id}.log").read_text()
    assert "stopped by SIGTERM: its checkpoint" in log and "Traceback" not in log, log[-3000:]
    assert not [p for p in psutil.process_iter(["cwd"]) if p.info["cwd"] == str(tmp_path)]  # no job left behind

    _, again = snakemake(*args, workdir=tmp_path)  # the same command: no --unlock needed
    info = json.loads((tmp_path / target).read_text())
    assert info["resumed_from"] and info["resumed_from"] % 500 == 0 and info["completed_steps"] == run.steps
    assert not (tmp_path / run.dir / progress.FILE).exists() and not checkpoint.exists()
