"""Whole runs through the command line: determinism, resume after a kill, divergence, bad input."""

import json
import subprocess
import sys
import time

import pytest
import torch
from train_cli import TINY, kill_at_first_checkpoint
from train_cli import train_cli as run

from td3core.runtime import code_commit, machine

pytestmark = pytest.mark.slow  # every test trains through the command line


def test_same_arguments_give_identical_evaluations(tmp_path):
    run(tmp_path / "a", "--total-steps", "1000", "--seed", "3")
    run(tmp_path / "b", "--total-steps", "1000", "--seed", "3")
    run(tmp_path / "c", "--total-steps", "1000", "--seed", "4")
    a, b, c = ((tmp_path / x / "evaluations.csv").read_bytes() for x in "abc")
    assert a == b and a != c
    assert (tmp_path / "a" / "actor.pt").exists() and not (tmp_path / "a" / "checkpoint.pt").exists()
    rows = a.decode().splitlines()
    assert rows[0] == "step,mean_return,std_return,episode_returns"
    assert [int(r.split(",")[0]) for r in rows[1:]] == [0, 500, 1000]


def test_killed_run_resumes_to_the_same_evaluations(tmp_path):
    args = [
        "--total-steps",
        "2500",
        "--checkpoint-every",
        "500",
        "--seed",
        "1",
        "--measure-every",
        "1000",
        "--value-states",
        "500",
        "--true-value-rollouts",
        "50",
        "--true-value-horizon",
        "60",
    ]
    run(tmp_path / "whole", *args)

    out = tmp_path / "killed"
    kill_at_first_checkpoint(out, *args)
    assert (out / "checkpoint.pt").exists() and not (out / "run.json").exists()
    assert not (out / "evaluations.csv").exists()  # nothing half-written among the final outputs

    p = run(out, *args)
    assert "resumed from" in p.stdout
    info = json.loads((out / "run.json").read_text())
    assert info["resumed_from"] in (500, 1000, 1500, 2000)
    # resumed where it started, by the same code: an entry per process, the second from the checkpoint's step
    here = machine(torch.device("cpu"))  # the CPU kind, and the product path off the default one
    assert [(m["machine"], m["commit"], m["from_step"]) for m in info["trained_on"]] == [
        (here, code_commit(), 0),
        (here, code_commit(), info["resumed_from"]),
    ]
    for name in ("evaluations.csv", "values.csv"):
        assert (out / name).read_bytes() == (tmp_path / "whole" / name).read_bytes(), name
    for name in ("actor.pt", "critic.pt"):
        a = torch.load(out / name, weights_only=True)
        b = torch.load(tmp_path / "whole" / name, weights_only=True)
        assert all(torch.equal(a[k], b[k]) for k in a)
    # The live view shows each evaluation once: what the killed process logged after its checkpoint is discarded.
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    events = EventAccumulator(str(out / "tensorboard"))
    events.Reload()
    assert [e.step for e in events.Scalars("eval/mean_return")] == [0, 500, 1000, 1500, 2000, 2500]


def _partial_checkpoint(tmp_path, *extra):
    """A run stopped right after its first checkpoint (SIGKILL once the file appears)."""
    out = tmp_path / "run"
    cmd = [
        sys.executable,
        "-m",
        "td3core",
        "train",
        "--out",
        str(out),
        *TINY,
        "--total-steps",
        "100000",
        "--checkpoint-every",
        "300",
        *extra,
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    while not (out / "checkpoint.pt").exists() and proc.poll() is None:
        time.sleep(0.05)
    proc.kill()
    proc.wait()
    return out


def test_a_resume_on_its_own_machine_and_commit_records_when_it_started_and_from_which_step(tmp_path):
    """run.json's trained_on has an entry for every process that trained the run, a resume by the same
    code on the same machine included: its start time and the step it took over from."""
    out = _partial_checkpoint(tmp_path)  # stopped right after its checkpoint at step 300
    p = run(out, "--total-steps", "600", "--checkpoint-every", "300")
    assert "resumed from" in p.stdout and "WARNING" not in p.stdout
    info = json.loads((out / "run.json").read_text())
    first, second = info["trained_on"]
    keys = ["machine", "products", "commit", "started_at", "from_step", "from_seconds"]
    assert list(first) == list(second) == keys and first["products"] == second["products"] == info["products"]
    assert first["machine"] == second["machine"] and first["commit"] == second["commit"] == code_commit()
    assert (first["from_step"], second["from_step"]) == (0, info["resumed_from"]) == (0, 300)
    assert first["from_seconds"] == 0.0 < second["from_seconds"] <= info["total_seconds"]
    assert info["started_at"] == first["started_at"] <= second["started_at"] <= info["finished_at"]


def test_checkpoint_with_other_hyperparameters_is_refused_by_name(tmp_path):
    out = _partial_checkpoint(tmp_path)
    before = (out / "checkpoint.pt").read_bytes()
    p = run(out, "--total-steps", "100000", "--checkpoint-every", "300", "--tau", "0.01", check=False)
    assert p.returncode != 0
    assert "checkpoint.pt" in p.stderr and "tau" in p.stderr
    assert (out / "checkpoint.pt").read_bytes() == before  # nothing lost
    assert not (out / "run.json").exists()


def test_truncated_checkpoint_is_reported_and_restart_starts_over(tmp_path):
    out = _partial_checkpoint(tmp_path)
    data = (out / "checkpoint.pt").read_bytes()
    (out / "checkpoint.pt").write_bytes(data[: len(data) // 2])
    p = run(out, "--total-steps", "600", check=False)
    assert p.returncode != 0 and "checkpoint.pt" in p.stderr and "cannot be loaded" in p.stderr
    p = run(out, "--total-steps", "600", "--restart")
    assert "starting over" in p.stdout
    assert json.loads((out / "run.json").read_text())["resumed_from"] is None


def test_divergence_is_recorded_not_a_crash(tmp_path):
    out = tmp_path / "div"
    run(out, "--total-steps", "3000", "--divergence-bound", "1e-3", "--seed", "0")
    info = json.loads((out / "run.json").read_text())
    assert info["diverged"] is True and info["diverged_step"] == 1000 and info["completed_steps"] == 1000
    assert (out / "evaluations.csv").read_text().splitlines()[-1].startswith("1000,")


def test_fixed_actor_mode_trains_critic_only(tmp_path):
    run(tmp_path / "src", "--total-steps", "400")
    actor = tmp_path / "src" / "actor.pt"
    run(tmp_path / "fixed", "--total-steps", "700", "--fixed-actor", str(actor), "--tau", "1")
    a, b = torch.load(actor, weights_only=True), torch.load(tmp_path / "fixed" / "actor.pt", weights_only=True)
    assert all(torch.equal(a[k], b[k]) for k in a)
    c0 = torch.load(tmp_path / "src" / "critic.pt", weights_only=True)
    c1 = torch.load(tmp_path / "fixed" / "critic.pt", weights_only=True)
    assert not all(torch.equal(c0[k], c1[k]) for k in c0)


@pytest.mark.parametrize(
    "args, names",
    [
        (["--method", "td4"], "method"),
        (["--total-steps", "-1"], "total_steps"),
        (["--tau", "0"], "tau"),
        (["--tau", "1.5"], "tau"),
        (["--policy-delay", "0"], "policy_delay"),
        (["--config", "/no/such/file.yaml"], "/no/such/file.yaml"),
        (["--hidden", "abc"], "hidden"),
        (["--measure-every", "10k"], "measure_every"),
        (["--measure-every", "-5"], "measure_every"),
        (["--threads", "0"], "threads"),
    ],
)
def test_bad_input_names_the_argument_and_writes_nothing(tmp_path, args, names):
    out = tmp_path / "out"
    p = run(out, *args, check=False)
    assert p.returncode != 0 and names in p.stderr, p.stderr
    assert not out.exists()


def test_unparsable_config_file_is_named(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("tau: [unclosed\n")
    p = run(tmp_path / "out", "--config", str(bad), check=False)
    assert p.returncode != 0 and "bad.yaml" in p.stderr
    bad.write_text("taus: 0.1\n")
    p = run(tmp_path / "out", "--config", str(bad), check=False)
    assert p.returncode != 0 and "taus" in p.stderr


def test_finished_run_is_not_overwritten(tmp_path):
    """The same command again has nothing to do; another configuration is refused, naming what differs."""
    run(tmp_path / "r", "--total-steps", "300")
    before = (tmp_path / "r" / "evaluations.csv").read_bytes()
    p = run(tmp_path / "r", "--total-steps", "300")
    assert "nothing to do" in p.stdout
    p = run(tmp_path / "r", "--total-steps", "300", "--seed", "9", check=False)
    assert p.returncode != 0 and "finished run" in p.stderr and "seed (saved 0, now 9)" in p.stderr
    assert (tmp_path / "r" / "evaluations.csv").read_bytes() == before


def test_a_run_measures_at_the_union_of_its_periods_and_its_last_step_and_trains_the_same(tmp_path):
    """measure_every 400,600 with measure_final: steps 400, 600, 800, 1000 (last); never measuring
    gives the same training bit for bit (the measurement has its own random streams)."""
    measure = ["--value-states", "100", "--true-value-rollouts", "8", "--true-value-horizon", "30"]
    run(tmp_path / "m", "--total-steps", "1000", "--measure-every", "600,400", "--measure-final", "true", *measure)
    run(tmp_path / "none", "--total-steps", "1000")
    steps = [int(r.split(",")[0]) for r in (tmp_path / "m" / "values.csv").read_text().splitlines()[1:]]
    assert sorted(set(steps)) == [400, 600, 800, 1000]
    kinds_at = {s: [r for r in steps if r == s] for s in (400, 1000)}
    assert len(kinds_at[1000]) > len(kinds_at[400])  # the last step adds the smoothed-policy rollouts
    assert (tmp_path / "m" / "evaluations.csv").read_bytes() == (tmp_path / "none" / "evaluations.csv").read_bytes()
    for name in ("actor.pt", "critic.pt"):
        a, b = (torch.load(tmp_path / x / name, weights_only=True) for x in ("m", "none"))
        assert all(torch.equal(a[k], b[k]) for k in a), name
    info = json.loads((tmp_path / "m" / "run.json").read_text())
    assert info["config"]["measure_every"] == [400, 600] and info["measurements"]["count"] == 4
    assert info["measurements"]["copy_steps"] == (4 + 1) * 8 * 30 and info["measurements"]["seconds"] > 0
    # The schedule is not part of a run's identity: the finished run is kept, not refused or retrained.
    p = run(tmp_path / "m", "--total-steps", "1000", "--measure-every", "100", *measure)
    assert "nothing to do" in p.stdout


def test_presets_command_prints_every_method():
    p = subprocess.run([sys.executable, "-m", "td3core", "presets"], capture_output=True, text=True, check=True)
    presets = json.loads(p.stdout)
    assert set(presets) == {"td3", "td3-cdq", "td3-dp", "td3-tps", "ourddpg", "ddpg"}
    assert presets["td3-dp"]["policy_delay"] == 1 and presets["td3"]["policy_delay"] == 2


def test_the_final_evaluation_scores_every_seed_on_the_same_targets(tmp_path):
    """`python -m td3core evaluate` on a short group of two seeds: N episodes each, whose initial
    states (Reacher's target positions, the last two of qpos) are the same for both seeds and differ
    between episodes; the file is reproducible; run.json records the command as a user types it."""
    import numpy as np
    import pandas as pd

    from td3core import final_eval

    run(tmp_path / "seed{seed}", "--total-steps", "600", "--seeds", "0-1")
    for s in (0, 1):
        for _ in range(2):
            p = subprocess.run(
                [sys.executable, "-m", "td3core", "evaluate", "--run", str(tmp_path / f"seed{s}"), "--episodes", "6"],
                capture_output=True,
                text=True,
                timeout=300,
            )
            assert p.returncode == 0, p.stderr
        info = json.loads((tmp_path / f"seed{s}" / "run.json").read_text())
        assert info["command"].startswith("python -m td3core train ") and "--seeds 0-1" in info["command"]
    a, b = (pd.read_csv(tmp_path / f"seed{s}" / final_eval.FILE) for s in (0, 1))
    assert list(a.columns) == list(final_eval.COLUMNS) and len(a) == len(b) == 6
    assert list(a["reset_seed"]) == [final_eval.FIRST_RESET_SEED + i for i in range(6)]
    targets = lambda df: np.array([[float(v) for v in q.split(";")][-2:] for q in df["init_qpos"]])  # noqa: E731
    assert np.array_equal(targets(a), targets(b)) and len(np.unique(targets(a), axis=0)) == 6
    assert (a["length"] == 50).all() and np.isfinite(a["return"]).all()
    assert not np.array_equal(a["return"], b["return"])  # two policies, scored on the same targets
    p = subprocess.run(
        [sys.executable, "-m", "td3core", "evaluate", "--run", str(tmp_path / "nothing")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 2 and "actor.pt" in p.stderr and "nothing" in p.stderr
