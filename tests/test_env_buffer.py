"""Reacher-v5 stepping, truncation, and putting a simulator back into a buffered state."""

import numpy as np
import torch

from td3core.buffer import ReplayBuffer
from td3core.envs import Env, LockstepReacher


def fill(env, buffer, steps, seed=0):
    rng = np.random.default_rng(seed)
    obs = env.reset(seed=seed)
    for _ in range(steps):
        a = rng.uniform(-1, 1, env.act_dim)
        qpos, qvel = env.physics_state()
        t = env.t
        nxt, r, term, trunc = env.step(a)
        buffer.add(obs, a, r, nxt, term, qpos, qvel, t)
        obs = env.reset() if term or trunc else nxt


def test_reacher_step_equals_gymnasium_bit_for_bit():
    """The fast Reacher step gives gymnasium's observations and rewards exactly, across resets."""
    import gymnasium as gym

    ours, theirs = Env(), gym.make("Reacher-v5").unwrapped
    assert ours._fast_reacher
    rng = np.random.default_rng(3)
    o1, (o2, _) = ours.reset(seed=7), theirs.reset(seed=7)
    for t in range(120):
        a = rng.uniform(-1, 1, 2) * (3.0 if t % 17 == 0 else 1.0)  # now and then beyond the limits
        o1, r1, term, trunc = ours.step(a)
        o2, r2, *_ = theirs.step(a)
        np.testing.assert_array_equal(o1, o2)
        assert r1 == r2 and not term
        if trunc:
            o1, (o2, _) = ours.reset(), theirs.reset()
            np.testing.assert_array_equal(o1, o2)
    with np.testing.assert_raises(ValueError):
        ours.step(np.zeros(3))


def test_time_limit_is_a_truncation_not_a_termination():
    env = Env()
    env.reset(seed=0)
    flags = [env.step(np.zeros(2))[2:] for _ in range(50)]
    assert flags[-1] == (False, True)
    assert all(f == (False, False) for f in flags[:-1])


def test_truncated_transitions_are_stored_as_not_done():
    env = Env()
    buffer = ReplayBuffer(env.obs_dim, env.act_dim, env.model.nq, env.model.nv, 200)
    fill(env, buffer, 120)
    assert buffer.not_done[:120].min() == 1.0
    assert list(buffer.t[:120]) == [i % 50 for i in range(120)]


def test_restoring_a_buffered_state_and_its_action_reproduces_next_obs_and_reward():
    env = Env()
    buffer = ReplayBuffer(env.obs_dim, env.act_dim, env.model.nq, env.model.nv, 500)
    fill(env, buffer, 400, seed=3)
    probe = Env()
    probe.reset(seed=99)
    for i in np.random.default_rng(0).integers(0, 400, 25):
        probe.env.set_state(buffer.qpos[i], buffer.qvel[i])
        obs, r, _, _ = probe.step(buffer.action[i].astype(np.float64))
        np.testing.assert_allclose(obs, buffer.next_obs[i], atol=1e-5)
        np.testing.assert_allclose(r, buffer.reward[i, 0], atol=1e-5)


def test_lockstep_rollout_matches_a_fresh_environment_stepped_from_that_state():
    env = Env()
    env.reset(seed=5)
    for _ in range(13):
        env.step(np.array([0.7, -0.4]))
    qpos, qvel = env.physics_state()
    sim = LockstepReacher(env, 4)
    sim.restore(np.tile(qpos, (4, 1)), np.tile(qvel, (4, 1)))
    fresh = Env()
    fresh.reset(seed=1)
    fresh.env.set_state(qpos, qvel)
    rng = np.random.default_rng(2)
    for _ in range(50):
        a = rng.uniform(-1, 1, 2)
        obs, r, _, _ = fresh.step(a)
        obs_b, r_b = sim.step(np.tile(a, (4, 1)))
        # Joint angles, target and velocities agree to 1e-6; the fingertip vector to the RK4
        # last-stage difference described in LockstepReacher (so a looser bound there).
        np.testing.assert_allclose(obs_b[:, :8], np.tile(obs[:8], (4, 1)), atol=1e-5)
        np.testing.assert_allclose(obs_b[:, 8:], np.tile(obs[8:], (4, 1)), atol=5e-3)
        np.testing.assert_allclose(r_b, r, atol=5e-3)


def test_env_state_round_trip_continues_an_episode_exactly():
    env = Env()
    env.reset(seed=0)
    for _ in range(30):
        env.step(np.array([0.2, 0.9]))
    saved = env.get_state()
    seq = lambda: [env.step(np.array([-0.5, 0.3]))[0] for _ in range(40)] + [env.reset()]  # noqa: E731
    first = seq()
    env.set_state(saved)
    assert env.t == 30
    np.testing.assert_array_equal(np.array(first), np.array(seq()))


def test_buffer_checkpoint_round_trip():
    env = Env()
    a = ReplayBuffer(env.obs_dim, env.act_dim, env.model.nq, env.model.nv, 100)
    fill(env, a, 70)
    b = ReplayBuffer(env.obs_dim, env.act_dim, env.model.nq, env.model.nv, 100)
    b.load_state_dict(a.state_dict())
    for f in ReplayBuffer.FIELDS:
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    r1, r2 = np.random.default_rng(0), np.random.default_rng(0)
    for x, y in zip(a.sample(r1, 16, torch.device("cpu")), b.sample(r2, 16, torch.device("cpu"))):
        assert torch.equal(x, y)
