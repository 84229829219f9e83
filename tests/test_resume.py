"""Resuming and targeted reruns: a killed run resumes from its checkpoint; on the smoke run (its fixture
is in tests/conftest.py), a second invocation has nothing to do, a deleted run retrains alone, and a
change of the plotting code reruns the figures alone. The slow tests train (a few minutes on 2 cores)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time

import pytest
from workflow_support import REPO, planned_rules, smoke_config, smoke_study, snakemake, snakemake_command, train_jobs

import td3core.config
from td3workflow import study_config, study_grid, study_paths


@pytest.mark.xdist_group("smoke")
@pytest.mark.slow
def test_smoke_second_invocation_has_nothing_to_do(smoke):
    _, out = snakemake("-n", *smoke_config(smoke), workdir=smoke)
    assert "Nothing to be done" in out, out


@pytest.mark.xdist_group("smoke")
@pytest.mark.slow
def test_deleting_one_run_retrains_that_run_alone(smoke, presets):
    """One run's files deleted: its group's job and the run's dependants are planned; when they run,
    only that run trains (its group's job skips the finished member: its files keep their bytes;
    snakemake touches a finished job's outputs, so their times change), no other group's file is
    touched, and the run gets its numbers back."""
    cfg = smoke_study(smoke)
    group = next(g for g in study_grid.study_groups(cfg, presets) if g.runs[0].method == "td3-cdq")
    run, companion = group.runs[1], group.runs[0]
    original = (smoke / run.dir / "evaluations.csv").read_bytes()
    files = [p for p in (smoke / "results/runs").rglob("*") if p.is_file() and run.dir not in str(p)]
    others = {p: p.stat().st_mtime_ns for p in files if group.dir not in str(p)}
    kept = {p: p.read_bytes() for p in files if companion.dir in str(p)}
    assert others and kept
    for f in study_paths.RUN_FILES:
        (smoke / run.dir / f).unlink()
    _, out = snakemake("-n", *smoke_config(smoke), workdir=smoke)
    rules = planned_rules(out)
    assert train_jobs(rules) == {group.rule_name: 1}, out
    # td3-cdq is in the ablations (Figure 8, PoI against steps) and the returns table (and its value
    # error exhibit), nowhere else. Snakemake sees every output of the group's job as updated, so each
    # member's final evaluation runs again: deterministic, its companion's comes back byte for byte.
    assert {r: n for r, n in rules.items() if not r.startswith("train_")} == {
        "final_evaluation": len(group.runs),
        "aggregate": 2,
        "fig8_ablations": 1,
        "poi_steps": 1,
        "table3_returns": 1,
        "table3_extended": 1,
        "paired_comparisons": 1,
        "reference_comparison": 1,
        "table1_hyperparameters": 1,
        "table2_architecture": 1,
        "value_error_methods": 1,
        "all": 1,
    }, out
    _, out = snakemake("--cores", "2", *smoke_config(smoke), workdir=smoke)
    # The start-up message costs what this invocation trains, not the scale.
    assert "finished, 1 to train for this invocation's targets (1 group(s)): about" in out
    from td3core.runtime import cpu_kind  # torch: only where a test needs it

    assert (smoke / run.dir / "evaluations.csv").read_bytes() == original, f"retrained alone on {cpu_kind()}"
    assert json.loads((smoke / run.dir / "run.json").read_text())["group"]["seeds"] == [run.seed]
    assert {p: p.stat().st_mtime_ns for p in others} == others
    assert {p: p.read_bytes() for p in kept} == kept
    assert (
        "seeds 0: finished runs of this configuration found; not retrained"
        in (smoke / "results/logs/train" / f"{group.id}.log").read_text()
    )
    _, out = snakemake("-n", *smoke_config(smoke), workdir=smoke)
    assert "Nothing to be done" in out


@pytest.mark.xdist_group("smoke")
@pytest.mark.slow
def test_changing_plot_code_reruns_only_plots(smoke):
    """Editing the shared plotting module reruns the figures, no training or aggregation.

    (A mere touch is not a change: snakemake compares the checksums of small inputs.)
    """
    plotting = REPO / "workflow" / "td3workflow" / "plotting.py"
    original, st = plotting.read_bytes(), plotting.stat()
    try:
        plotting.write_bytes(original + b"\n# a change to the plotting code\n")
        _, out = snakemake("-n", *smoke_config(smoke), workdir=smoke)
        rules = planned_rules(out)
        assert not train_jobs(rules) and "aggregate" not in rules, out
        assert {"fig7_learning_curve", "fig8_ablations", "fig9_ddpg", "fig6_policy_delay"} <= set(rules), out
    finally:
        plotting.write_bytes(original)
        os.utime(plotting, ns=(st.st_atime_ns, st.st_mtime_ns))


@pytest.mark.slow
def test_killed_run_resumes_from_its_checkpoint(tmp_path, presets):
    """Kill the workflow in the middle of a run; the rerun continues from the checkpoint."""
    cfg = study_config.load_config(scale="smoke")
    run = next(m.run for m in study_grid.experiment_cells(cfg, "learning_curve", presets))
    group = next(g for g in study_grid.study_groups(cfg, presets) if run in g.runs)
    target = f"{run.dir}/run.json"
    cmd = snakemake_command(tmp_path, target, "--cores", "1", "--config", "scale=smoke")  # targets before --config
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    checkpoint = tmp_path / group.dir / f"checkpoint-seeds{td3core.config.seed_spec(group.seeds)}.pt"
    deadline = time.time() + 600
    while not checkpoint.exists() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.2)
    if proc.poll() is not None:
        pytest.skip("the run finished before it could be interrupted")
    assert checkpoint.exists()
    os.killpg(proc.pid, signal.SIGKILL)  # snakemake and its training job, as a crash would
    proc.wait()
    assert checkpoint.exists()
    snakemake("--unlock", workdir=tmp_path)  # a killed snakemake leaves its lock
    snakemake(target, "--cores", "1", "--config", "scale=smoke", workdir=tmp_path)
    info = json.loads((tmp_path / target).read_text())
    assert info["resumed_from"] is not None and info["completed_steps"] == run.steps
