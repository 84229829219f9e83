"""True-value measurement: lock-step Monte Carlo rollouts from replay states."""

import numpy as np
import pytest
import torch

from td3core.envs import Env, LockstepReacher
from td3core.networks import Actor
from td3core.values import discounted_returns, smoothing_noise


def zero_actor():
    actor = Actor(10, 2, (8, 8))
    with torch.no_grad():
        last = actor.net[-1]
        last.weight.zero_()
        last.bias.zero_()
    return actor


def test_true_value_of_a_resting_arm_is_the_closed_form_geometric_sum():
    """Arm at rest, zero torque: the fingertip never moves, so every reward is -distance."""
    env = Env()
    sim = LockstepReacher(env, 3)
    qpos = np.array([[0.0, 0.0, 0.05, 0.1], [0.0, 0.0, -0.1, 0.02], [0.0, 0.0, 0.15, -0.1]])
    qvel = np.zeros((3, 4))
    t0 = np.array([0, 20, 49])
    tip = np.array([0.21, 0.0])  # link lengths 0.1 + 0.11 along x
    target = np.array([0.1, -0.1]) + qpos[:, 2:] - env.model.qpos0[2:]
    dist = np.linalg.norm(tip - target, axis=1)
    gamma, horizon = 0.99, 400
    full, episode, control = discounted_returns(
        sim, zero_actor(), qpos, qvel, np.zeros((3, 2)), t0, gamma, horizon, 50, "cpu"
    )
    np.testing.assert_allclose(full, -dist * (1 - gamma**horizon) / (1 - gamma), rtol=1e-4)
    np.testing.assert_allclose(episode, -dist * (1 - gamma ** (50 - t0)) / (1 - gamma), rtol=1e-4)
    assert np.all(control == 0.0)  # zero torque costs nothing


@pytest.mark.parametrize("smoothed", [False, True])
def test_rollout_return_equals_stepping_the_environment_with_the_policy(smoothed):
    """Against Env.step (rtol: the observation differs by ~1e-6, see LockstepReacher); with noise, the
    policy acts as the smoothed target's action does."""
    env = Env()
    env.reset(seed=4)
    for _ in range(10):
        env.step(np.array([0.5, -0.5]))
    qpos, qvel = env.physics_state()
    torch.manual_seed(0)
    actor = Actor(10, 2, (16, 16))
    first = np.array([0.3, 0.1])
    horizon = 60
    noise = np.random.default_rng(1).normal(0, 0.4, (horizon, 2, 2)) if smoothed else None
    sim = LockstepReacher(env, 2)
    got = discounted_returns(
        sim,
        actor,
        np.tile(qpos, (2, 1)),
        np.tile(qvel, (2, 1)),
        np.tile(first, (2, 1)),
        np.array([10, 10]),
        0.99,
        horizon,
        50,
        "cpu",
        noise,
    )
    ret, ep_ret, ctrl, w, a = 0.0, 0.0, 0.0, 1.0, first
    for k in range(horizon):
        obs, r, _, _ = env.step(a)
        ret += w * r
        ep_ret += w * r if k < 40 else 0.0
        ctrl -= w * np.square(a).sum()
        w *= 0.99
        with torch.no_grad():
            a = actor(torch.as_tensor(obs, dtype=torch.float32)).double().numpy()
        if smoothed and k + 1 < horizon:
            a = np.clip(a + noise[k + 1, 1], -1.0, 1.0)  # rollout 1's own noise
    np.testing.assert_allclose(got.full[1], ret, rtol=1e-4)
    np.testing.assert_allclose(got.episode[1], ep_ret, rtol=1e-4)
    np.testing.assert_allclose(got.control[1], ctrl, rtol=1e-4)
    assert (abs(got.full[0] - got.full[1]) > 1e-3) == smoothed  # each rollout draws its own noise


def test_smoothing_noise_is_clipped_and_per_member():
    from td3core.config import resolve

    cfg = resolve("td3", {})
    rngs = lambda: [np.random.default_rng(s) for s in (0, 1)]  # noqa: E731
    noise = smoothing_noise(rngs(), 300, 50, 2, cfg, 1.0)
    assert noise.shape == (50, 600, 2)
    assert np.abs(noise).max() <= cfg.noise_clip and np.abs(noise).max() == cfg.noise_clip  # clipping bites
    assert abs(noise.std() - cfg.policy_noise) < 0.01  # clipping at 2.5 sigma barely narrows it
    alone = smoothing_noise([np.random.default_rng(1)], 300, 50, 2, cfg, 1.0)
    np.testing.assert_array_equal(noise[:, 300:], alone)  # member 1's noise does not depend on member 0
