"""True-value measurement: lock-step Monte Carlo rollouts from replay states."""

import numpy as np
import torch

from td3core.envs import Env, LockstepReacher
from td3core.networks import Actor
from td3core.values import discounted_returns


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
    full, episode = discounted_returns(sim, zero_actor(), qpos, qvel, np.zeros((3, 2)), t0, gamma, horizon, 50, "cpu")
    np.testing.assert_allclose(full, -dist * (1 - gamma**horizon) / (1 - gamma), rtol=1e-4)
    np.testing.assert_allclose(episode, -dist * (1 - gamma ** (50 - t0)) / (1 - gamma), rtol=1e-4)


def test_rollout_return_equals_stepping_the_environment_with_the_policy():
    env = Env()
    env.reset(seed=4)
    for _ in range(10):
        env.step(np.array([0.5, -0.5]))
    qpos, qvel = env.physics_state()
    torch.manual_seed(0)
    actor = Actor(10, 2, (16, 16))
    first = np.array([0.3, 0.1])
    sim = LockstepReacher(env, 2)
    full, episode = discounted_returns(
        sim,
        actor,
        np.tile(qpos, (2, 1)),
        np.tile(qvel, (2, 1)),
        np.tile(first, (2, 1)),
        np.array([10, 10]),
        0.99,
        60,
        50,
        "cpu",
    )
    ret, ep_ret, w, a = 0.0, 0.0, 1.0, first
    for k in range(60):
        obs, r, _, _ = env.step(a)
        ret += w * r
        ep_ret += w * r if k < 40 else 0.0
        w *= 0.99
        with torch.no_grad():
            a = actor(torch.as_tensor(obs, dtype=torch.float32)).double().numpy()
    np.testing.assert_allclose(full, ret, atol=1e-3)
    np.testing.assert_allclose(episode, ep_ret, atol=1e-3)
