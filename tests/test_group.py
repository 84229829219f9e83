"""Groups: K runs that differ only in seed, trained in one process as batched networks."""

import json
import random
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import torch
from train_cli import TINY
from train_cli import train_cli as cli

from td3core.config import resolve, seed_spec
from td3core.group import Group
from td3core.options import RunOptions
from td3core.runtime import configure_process, cpu_kind
from td3core.train import train
from td3core.values import FINAL_KINDS, KINDS

RUN_FILES = ("evaluations.csv", "values.csv", "actor.pt", "critic.pt")


def same_files(a, b, names=RUN_FILES) -> bool:
    for name in names:
        if name.endswith(".pt"):
            x, y = torch.load(a / name, weights_only=True), torch.load(b / name, weights_only=True)
            if x.keys() != y.keys() or not all(torch.equal(x[k], y[k]) for k in x):
                return False
        elif (a / name).read_bytes() != (b / name).read_bytes():
            return False
    return True


def learn(cfg, seeds, updates, device="cpu"):
    """The training loop's own steps (act, step, store, update) for `updates` learning steps."""
    group = Group(cfg, seeds, torch.device(device), None)
    while group.step < cfg.start_steps + updates:
        group.env_step(group.explore_actions())
        if group.step > cfg.start_steps:
            group.update()
    return group


# Where seed 3 sits: alone, first or second of two (with different companions), fourth of ten (the
# paper scale's group size). Its position moves its slice of every stacked tensor.
PLACEMENTS = {"alone": [3], "first of 2": [3, 4], "second of 2": [5, 3], "fourth of 10": list(range(10))}


@pytest.mark.slow  # trains
@pytest.mark.parametrize("precision", ["fp32", "bf16"])
@pytest.mark.parametrize("method", ["td3", "ddpg"])
def test_a_member_computes_what_it_computes_alone_and_in_any_group(method, precision):
    """The first 100 updates of seed 3, in every placement: bit for bit the same actor, critic and
    targets. td3 (256-256, batch 256) and ddpg (400-300, batch 64, the action at the second layer)
    reach different kernels: ddpg's shapes once made MKL round a one-column product differently for
    a batch of one than for a batch of two. Nothing of a member may depend on its group."""
    configure_process(1)
    cfg = resolve(method, {"start_steps": 100, "total_steps": 1000, "precision": precision})
    groups = {where: learn(cfg, seeds, 100) for where, seeds in PLACEMENTS.items()}
    where_cpu = f"{method} {precision} on {cpu_kind()}"
    alone = groups["alone"]
    assert alone.agent.critic_updates == 100 and alone.agent.actor_updates == 100 // cfg.policy_delay
    for where, group in groups.items():
        k = PLACEMENTS[where].index(3)
        for name in ("actor", "critic", "actor_target", "critic_target"):
            mine, single = (getattr(g.agent, name).member_state_dict(i) for g, i in ((group, k), (alone, 0)))
            for key in single:
                assert torch.equal(mine[key], single[key]), f"{where_cpu}: seed 3 {where}: {name} {key} differs"
        np.testing.assert_array_equal(group.buffer.member(k)["obs"], alone.buffer.member(0)["obs"], err_msg=where)
    # The members of a group are different runs (a test that cannot tell them apart proves nothing).
    ten = groups["fourth of 10"].agent.critic
    assert not torch.equal(ten.member_state_dict(3)["weights.0"], ten.member_state_dict(4)["weights.0"])


@pytest.mark.slow  # trains
def test_group_writes_a_run_folder_per_member_and_is_deterministic(tmp_path):
    args = [
        "--seeds",
        "0-1",
        "--total-steps",
        "1000",
        "--measure-every",
        "500",
        "--value-states",
        "200",
        "--true-value-rollouts",
        "20",
        "--true-value-horizon",
        "60",
    ]
    cli(tmp_path / "a" / "seed{seed}", *args)
    cli(tmp_path / "b" / "seed{seed}", *args)
    for s in (0, 1):
        a, b = tmp_path / "a" / f"seed{s}", tmp_path / "b" / f"seed{s}"
        assert same_files(a, b), s
        info = json.loads((a / "run.json").read_text())
        assert info["seed"] == s and info["config"]["seed"] == s and info["completed_steps"] == 1000
        assert info["group"] == {"seeds": [0, 1], "members": 2, "requested_seeds": [0, 1]}
        # 2 measurements x 6 kinds, and the final one's 3 more
        assert len((a / "values.csv").read_text().splitlines()) == 1 + 2 * len(KINDS) + len(FINAL_KINDS)
    assert not same_files(tmp_path / "a" / "seed0", tmp_path / "a" / "seed1", ["evaluations.csv"])
    assert not list((tmp_path / "a").glob("checkpoint*"))  # deleted once the group finished
    # A member trained alone gets its group's numbers (bit for bit at these network shapes).
    cli(tmp_path / "single", "--seed", "1", *args[2:])
    assert same_files(tmp_path / "single", tmp_path / "a" / "seed1"), f"member 1 of 2 differs on {cpu_kind()}"


@pytest.mark.slow  # trains
def test_killed_group_resumes_to_the_same_files(tmp_path):
    args = [
        "--seeds",
        "2,5",
        "--total-steps",
        "2500",
        "--checkpoint-every",
        "500",
        "--measure-every",
        "1000",
        "--value-states",
        "500",
        "--true-value-rollouts",
        "30",
        "--true-value-horizon",
        "60",
    ]
    cli(tmp_path / "whole" / "s{seed}", *args)
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "td3core", "train", "--out", str(out / "s{seed}"), *TINY, *args]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ckpt = out / "checkpoint-seeds2,5.pt"
    deadline = time.time() + 300
    while not ckpt.exists() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(random.uniform(0.0, 1.5))  # a random moment after the first checkpoint
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    if (out / "s2" / "run.json").exists():
        pytest.skip("the group finished before it was killed (machine too fast for this test)")
    assert ckpt.exists()
    p = cli(out / "s{seed}", *args)
    assert "resumed from" in p.stdout
    for s in (2, 5):
        assert same_files(out / f"s{s}", tmp_path / "whole" / f"s{s}"), s
        assert json.loads((out / f"s{s}" / "run.json").read_text())["resumed_from"] in (500, 1000, 1500, 2000)


def test_a_diverged_member_stops_alone_and_the_others_are_untouched(tmp_path, monkeypatch):
    """Member 1 diverges at step 1000: its folder is written then, marked diverged; member 0 goes on to the
    end with exactly the numbers of a group in which nothing diverged."""
    configure_process(1)
    cfg = resolve(
        "td3",
        {
            "hidden": "32,32",
            "batch_size": 32,
            "start_steps": 200,
            "total_steps": 2000,
            "eval_every": 500,
            "eval_episodes": 2,
            "checkpoint_every": 0,
        },
    )
    train(cfg, [0, 1], RunOptions(out=tmp_path / "calm" / "seed{seed}"), log=lambda s: None)
    from td3core.agent import TD3Agent

    real = TD3Agent.last_q_abs_max
    monkeypatch.setattr(TD3Agent, "last_q_abs_max", lambda self: real(self) * np.array([1.0, np.inf]))
    lines = []
    infos = train(cfg, [0, 1], RunOptions(out=tmp_path / "div" / "seed{seed}"), log=lines.append)
    assert [i["diverged"] for i in infos] == [False, True]
    assert infos[1]["diverged_step"] == 1000 and infos[1]["completed_steps"] == 1000
    assert infos[0]["completed_steps"] == 2000
    assert (tmp_path / "div" / "seed1" / "evaluations.csv").read_text().splitlines()[-1].startswith("1000,")
    assert any("seed 1: step 1000: diverged" in line for line in lines)
    assert same_files(tmp_path / "div" / "seed0", tmp_path / "calm" / "seed0")


@pytest.mark.slow  # trains
def test_finished_members_are_not_retrained(tmp_path):
    """One run's files deleted, the group command again: only that run trains, and it gets its numbers back."""
    args = ["--seeds", "0-2", "--total-steps", "700"]
    cli(tmp_path / "seed{seed}", *args)
    kept = {s: {f: (tmp_path / f"seed{s}" / f).stat().st_mtime_ns for f in (*RUN_FILES, "run.json")} for s in (0, 2)}
    original = (tmp_path / "seed1" / "evaluations.csv").read_bytes()
    for f in (*RUN_FILES, "run.json", "timings.csv"):
        (tmp_path / "seed1" / f).unlink()
    p = cli(tmp_path / "seed{seed}", *args)
    assert "seeds 0,2: finished runs of this configuration found; not retrained" in p.stdout
    assert json.loads((tmp_path / "seed1" / "run.json").read_text())["group"]["seeds"] == [1]
    assert (tmp_path / "seed1" / "evaluations.csv").read_bytes() == original, f"retrained alone on {cpu_kind()}"
    for s, files in kept.items():
        assert {f: (tmp_path / f"seed{s}" / f).stat().st_mtime_ns for f in files} == files
    p = cli(tmp_path / "seed{seed}", *args)
    assert "nothing to do" in p.stdout


@pytest.mark.slow  # trains
def test_a_finished_member_of_another_configuration_is_an_error_and_is_kept(tmp_path):
    cli(tmp_path / "seed{seed}", "--seeds", "0-1", "--total-steps", "400")
    before = (tmp_path / "seed0" / "evaluations.csv").read_bytes()
    p = cli(tmp_path / "seed{seed}", "--seeds", "0-1", "--total-steps", "400", "--tau", "0.01", check=False)
    assert p.returncode != 0 and "seed0" in p.stderr and "tau" in p.stderr and "finished run" in p.stderr
    assert (tmp_path / "seed0" / "evaluations.csv").read_bytes() == before


@pytest.mark.slow  # trains
def test_fixed_actor_group_fixes_each_members_own_actor(tmp_path):
    cli(tmp_path / "src" / "seed{seed}", "--seeds", "0-1", "--total-steps", "400")
    fixed = ["--seeds", "0-1", "--total-steps", "600", "--tau", "1"]
    fixed += ["--fixed-actor", str(tmp_path / "src" / "seed{seed}" / "actor.pt")]
    cli(tmp_path / "fixed" / "seed{seed}", *fixed)
    for s in (0, 1):
        assert same_files(tmp_path / "src" / f"seed{s}", tmp_path / "fixed" / f"seed{s}", ["actor.pt"])
        assert not same_files(tmp_path / "src" / f"seed{s}", tmp_path / "fixed" / f"seed{s}", ["critic.pt"])
    # Seed 1's source actor changes (retrained longer): its critic-only run is stale and trains again.
    cli(tmp_path / "longer", "--seed", "1", "--total-steps", "500")
    (tmp_path / "src" / "seed1" / "actor.pt").write_bytes((tmp_path / "longer" / "actor.pt").read_bytes())
    p = cli(tmp_path / "fixed" / "seed{seed}", *fixed)
    assert "seeds 0: finished runs of this configuration found; not retrained" in p.stdout
    assert same_files(tmp_path / "longer", tmp_path / "fixed" / "seed1", ["actor.pt"])


@pytest.mark.parametrize(
    "args, names",
    [
        (["--seeds", "0-2"], "{seed}"),  # a group needs one folder per run
        (["--seeds", "3-1"], "seeds"),
        (["--seeds", "a"], "seeds"),
        (["--seeds", "1,1"], "seeds"),
        (["--seeds", "0-1", "--seed", "0"], "seeds"),
    ],
)
def test_bad_group_input_names_the_argument_and_writes_nothing(tmp_path, args, names):
    out = tmp_path / "out"
    p = cli(out, *args, check=False)
    assert p.returncode != 0 and names in p.stderr, p.stderr
    assert not out.exists()


def test_group_value_measurement_equals_each_members_own():
    """One lock-step batch of every member's rollouts gives each member what it would measure alone."""
    from td3core.values import ValueMeter

    cfg = resolve(
        "td3",
        {
            "start_steps": 300,
            "total_steps": 1000,
            "value_states": 300,
            "true_value_rollouts": 20,
            "true_value_horizon": 40,
        },
    )
    pair, alone = learn(cfg, [3, 4], 20), learn(cfg, [4], 20)
    rngs = lambda seeds: [np.random.default_rng([s, 320, 0x7D3]) for s in seeds]  # noqa: E731
    both = ValueMeter(pair.envs[0], 2, 20).measure(pair.agent, pair.buffer, cfg, rngs([3, 4]))
    own = ValueMeter(alone.envs[0], 1, 20).measure(alone.agent, alone.buffer, cfg, rngs([4]))
    assert both[1].keys() == own[0].keys() and both[0] != both[1]
    for kind in own[0]:
        assert both[1][kind] == pytest.approx(own[0][kind], rel=1e-9, abs=1e-9), kind


def test_seed_spec_names_a_group_compactly():
    assert seed_spec([0, 1, 2, 3]) == "0-3" and seed_spec([0, 2, 3, 7]) == "0,2-3,7" and seed_spec([5]) == "5"
