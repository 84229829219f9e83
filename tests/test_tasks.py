"""Tasks other than Reacher: per-task protocol defaults, true termination through the
training loop, and true-value rollouts that follow the task's own reward and termination."""

import json
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
import torch
from train_cli import train_cli

from td3core.agent import TD3Agent
from td3core.buffer import Batch
from td3core.config import resolve
from td3core.envs import Env, LockstepTask
from td3core.group import Group
from td3core.networks import Actor
from td3core.values import discounted_returns


def test_start_steps_follow_the_task_unless_set():
    assert resolve("td3", {"env_id": "Hopper-v5"}).start_steps == 25_000  # the authors' locomotion setting
    assert resolve("ddpg", {"env_id": "Walker2d-v5"}).start_steps == 25_000
    assert resolve("td3").start_steps == resolve("td3", {"env_id": "InvertedPendulum-v5"}).start_steps == 1000
    assert resolve("td3", {"env_id": "Hopper-v5", "start_steps": 300}).start_steps == 300


def test_an_unknown_or_non_mujoco_task_is_named(tmp_path):
    for env_id, words in (("Hoppr-v5", "is not a gymnasium task"), ("CartPole-v1", "is not a MuJoCo task")):
        out = tmp_path / env_id
        p = train_cli(out, "--env-id", env_id, "--total-steps", "300", check=False)
        assert p.returncode != 0 and f"env_id: '{env_id}' {words}" in p.stderr, p.stderr
        assert not out.exists()


def test_a_fall_is_terminal_and_the_next_step_starts_a_new_episode():
    """Hopper-v5 ends an episode when it falls. Through the loop's own Group.env_step: that transition is
    stored with not_done = 0 and its true next observation; the next one starts from a reset."""
    cfg = resolve("td3", {"env_id": "Hopper-v5", "hidden": "16,16", "total_steps": 400})
    group = Group(cfg, [0, 1], torch.device("cpu"), None)
    ends = [[], []]
    for step in range(400):
        returned = []
        for e in group.envs:  # record what each environment returns, as Group.env_step sees it
            original = e.step
            e.step = lambda a, original=original, returned=returned: returned.append(original(a)) or returned[-1]
        group.env_step(group.explore_actions())
        for k, e in enumerate(group.envs):
            del e.step
            obs, _, terminated, truncated = returned[k]
            assert not truncated  # 1000-step limit: never reached here
            if terminated:
                ends[k].append(step)
                np.testing.assert_array_equal(group.buffer.next_obs[k, step], obs.astype(np.float32))
                assert e.t == 0 and not np.allclose(group.obs[k], obs)  # reset after the fall
    buf = group.buffer
    for k in range(2):
        assert len(ends[k]) >= 3, "random actions make Hopper fall within a few dozen steps"
        done = np.flatnonzero(buf.not_done[k, :400, 0] == 0.0)
        assert done.tolist() == ends[k]
        assert all(buf.t[k, i + 1] == 0 for i in ends[k] if i + 1 < 400)


def test_the_bellman_target_stops_at_a_termination_and_bootstraps_otherwise():
    cfg = resolve("td3", {"env_id": "Hopper-v5", "hidden": "16,16"})
    agent = TD3Agent(cfg, [0], 11, 3, 1.0, torch.device("cpu"))
    g = torch.Generator().manual_seed(0)
    b = Batch(
        obs=torch.randn(1, 4, 11, generator=g),
        action=torch.rand(1, 4, 3, generator=g) * 2 - 1,
        reward=torch.tensor([[[1.0], [2.0], [3.0], [4.0]]]),
        next_obs=torch.randn(1, 4, 11, generator=g),
        not_done=torch.tensor([[[0.0], [1.0], [0.0], [1.0]]]),
    )
    y = agent.bellman_target(b)[0, :, 0]
    assert y[0] == 1.0 and y[2] == 3.0  # terminal: the reward alone
    assert y[1] != 2.0 and y[3] != 4.0  # not terminal: reward + gamma * Q'


def hopper_start(seed: int, steps: int):
    env = Env("Hopper-v5")
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        env.step(rng.uniform(-0.3, 0.3, 3))
    return env.physics_state()


@pytest.mark.parametrize("noisy", [False, True])
def test_task_rollouts_equal_stepping_gymnasium_reward_for_reward(noisy):
    """From restored states, LockstepTask's discounted return (and its time-limit cut and control cost)
    equals stepping gymnasium's own Hopper-v5 by hand, including where the policy makes it fall."""
    starts = [hopper_start(s, 5 + 3 * s) for s in range(3)]
    qpos, qvel = np.stack([p for p, _ in starts]), np.stack([v for _, v in starts])
    first = np.array([[0.2, -0.1, 0.3], [0.0, 0.5, -0.5], [-0.4, 0.4, 0.1]])
    t0 = np.array([0, 950, 30])
    torch.manual_seed(0)
    actor = Actor(11, 3, (16, 16))
    horizon, gamma = 300, 0.99
    noise = np.random.default_rng(1).normal(0, 0.3, (horizon, 3, 3)) if noisy else None
    sim = LockstepTask(Env("Hopper-v5"), 3)
    got = discounted_returns(sim, actor, qpos, qvel, first, t0, gamma, horizon, 1000, "cpu", noise)
    fell = 0
    for i in range(3):
        env = gym.make("Hopper-v5").unwrapped
        env.reset(seed=0)
        env.set_state(qpos[i], qvel[i])
        full = episode = ctrl = 0.0
        a, w = first[i], 1.0
        for k in range(horizon):
            obs, r, terminated, _, _ = env.step(a)
            full += w * r
            episode += w * r if k < 1000 - t0[i] else 0.0
            ctrl -= w * env._ctrl_cost_weight * np.square(a).sum()
            w *= gamma
            if terminated:
                fell += 1
                break
            with torch.no_grad():
                a = actor(torch.as_tensor(obs, dtype=torch.float32)).double().numpy()
            if noisy and k + 1 < horizon:
                a = np.clip(a + noise[k + 1, i], -1.0, 1.0)
        # rel 1e-7: the rollout's batched float32 policy forward rounds ~1e-9 apart from a one-row one.
        assert got.full[i] == pytest.approx(full, rel=1e-7), i
        assert got.episode[i] == pytest.approx(episode, rel=1e-7), i
        assert got.control[i] == pytest.approx(ctrl, rel=1e-7), i
    assert fell >= 1, "the untrained policy should make Hopper fall within the horizon"


@pytest.fixture(scope="module")
def hopper_run(tmp_path_factory):
    """Two tiny Hopper-v5 runs in one group, measuring their values."""
    out = tmp_path_factory.mktemp("hopper")
    args = ["--env-id", "Hopper-v5", "--seeds", "0-1", "--total-steps", "600", "--start-steps", "300"]
    args += ["--measure-every", "300", "--value-states", "100", "--true-value-rollouts", "8"]
    args += ["--true-value-horizon", "60"]
    train_cli(str(out) + "/seed{seed}", *args)
    return out


def test_a_hopper_run_measures_its_values_through_the_training_loop(hopper_run):
    for seed in (0, 1):
        info = json.loads((hopper_run / f"seed{seed}" / "run.json").read_text())
        assert info["config"]["env_id"] == "Hopper-v5" and info["config"]["start_steps"] == 300
        v = pd.read_csv(hopper_run / f"seed{seed}" / "values.csv")
        final = v[v["step"] == 600].set_index("kind")["value"]
        assert {"true_value", "estimate_min_paired", "true_value_smoothed", "true_value_ctrl"} <= set(final.index)
        assert np.isfinite(final).all()
        # Hopper's reward is +1 per healthy step plus forward speed minus control: a short positive value.
        assert 0 < final["true_value"] < 60


def test_rendering_films_the_runs_own_task(hopper_run, tmp_path):
    from PIL import Image

    actor = hopper_run / "seed0" / "actor.pt"
    cmd = [sys.executable, "-m", "td3core", "render", "--actor", str(actor), "--frames", "4", "--size", "96"]
    cmd += ["--out-scene", str(tmp_path / "scene.png"), "--out-filmstrip", str(tmp_path / "strip.png")]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert "episode:" in p.stdout and "final distance" not in p.stdout  # Hopper's caption, not Reacher's
    with Image.open(tmp_path / "strip.png") as im:
        assert im.size == (4 * 96, 96)
        assert len(np.unique(np.asarray(im.convert("L")))) > 10  # a picture, not a blank frame
    p = subprocess.run([*cmd, "--env-id", "Walker2d-v5"], capture_output=True, text=True, timeout=300)
    assert p.returncode != 0 and "trained on 'Hopper-v5'" in p.stderr
