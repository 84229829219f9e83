"""Reacher-v5 stepping, truncation, and putting a simulator back into a buffered state."""

import mujoco
import numpy as np
import torch

from td3core.buffer import ReplayBuffer
from td3core.envs import Env, LockstepReacher, collision_free


def fill(env, buffer, steps, seed=0):
    """A one-member buffer filled with uniform random steps."""
    rng = np.random.default_rng(seed)
    obs = env.reset(seed=seed)
    for _ in range(steps):
        a = rng.uniform(-1, 1, env.act_dim)
        qpos, qvel = env.physics_state()
        t = env.t
        nxt, r, term, trunc = env.step(a)
        buffer.add(
            obs=obs[None],
            action=a[None],
            reward=[r],
            next_obs=nxt[None],
            terminated=[term],
            qpos=qpos[None],
            qvel=qvel[None],
            t=[t],
        )
        obs = env.reset() if term or trunc else nxt


def one_member_buffer(env, capacity):
    return ReplayBuffer(1, env.obs_dim, env.act_dim, env.model.nq, env.model.nv, capacity)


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
    """Through the training loop's own step (Group.env_step): the time limit ends the episode (the next
    observation comes from a reset) but the transition is stored as not done, so the target bootstraps."""
    from td3core.config import resolve
    from td3core.group import Group

    cfg = resolve("td3", {"hidden": "16,16", "total_steps": 200, "start_steps": 200})
    group = Group(cfg, [0, 1], torch.device("cpu"), None)
    starts = []
    for _ in range(120):
        before = [e.t for e in group.envs]
        group.env_step(group.explore_actions())
        starts.append([e.t == 0 for e in group.envs])
        assert all(b + 1 == 50 or e.t == b + 1 for b, e in zip(before, group.envs))
    buf = group.buffer
    assert buf.size == 120 and buf.not_done[:, :120].min() == 1.0
    assert (buf.t[:, :120] == np.arange(120) % 50).all()
    # Steps 49 and 99 hit the time limit: the environment was reset after them, for every member.
    assert [i for i, s in enumerate(starts) if all(s)] == [49, 99] and not any(any(s) for s in starts[:49])
    # The stored next observation of a truncated step is the state the limit cut, not the reset one.
    assert not np.allclose(buf.next_obs[:, 49], buf.obs[:, 50])


def test_restoring_a_buffered_state_and_its_action_reproduces_next_obs_and_reward():
    env = Env()
    buffer = one_member_buffer(env, 500)
    fill(env, buffer, 400, seed=3)
    probe = Env()
    probe.reset(seed=99)
    for i in np.random.default_rng(0).integers(0, 400, 25):
        probe.env.set_state(buffer.qpos[0, i], buffer.qvel[0, i])
        obs, r, _, _ = probe.step(buffer.action[0, i].astype(np.float64))
        np.testing.assert_allclose(obs, buffer.next_obs[0, i], atol=1e-5)
        np.testing.assert_allclose(r, buffer.reward[0, i, 0], atol=1e-5)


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
        obs_b, r_b, terminated = sim.step(np.tile(a, (4, 1)))
        assert not terminated.any()
        # Joint angles, target and velocities agree to 1e-6; the fingertip vector to the RK4
        # last-stage difference described in LockstepReacher (so a looser bound there).
        np.testing.assert_allclose(obs_b[:, :8], np.tile(obs[:8], (4, 1)), atol=1e-5)
        np.testing.assert_allclose(obs_b[:, 8:], np.tile(obs[8:], (4, 1)), atol=5e-3)
        np.testing.assert_allclose(r_b, r, atol=5e-3)


def test_lockstep_reacher_skips_collision_detection_and_computes_the_same_states_bit_for_bit():
    """Reacher's geoms can never touch (contype 0), so its rollouts skip collision detection; the
    states must equal those of the task's own model, collision detection on, over a long random walk
    that also drives the elbow into its joint limit (a constraint the solver must still see)."""
    env = Env()
    assert collision_free(env.model)
    sim = LockstepReacher(env, 64)
    assert sim.model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    assert not env.model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT  # training's model untouched
    rng = np.random.default_rng(0)
    qpos = np.column_stack(
        [rng.uniform(-np.pi, np.pi, 64), rng.uniform(-2.9, 2.9, 64), rng.uniform(-0.2, 0.2, (64, 2))]
    )
    qvel = np.column_stack([rng.normal(0, 5, (64, 2)), np.zeros((64, 2))])
    reference = LockstepReacher(env, 64)
    reference.model = env.model  # the task's own model: collision detection on
    sim.restore(qpos, qvel)
    reference.restore(qpos, qvel)
    elbow = []
    for a in rng.choice([-1.0, 1.0], (300, 64, 2)):  # bang-bang: elbows swing into their +-3 rad limits
        sim.step(a)
        reference.step(a)
        np.testing.assert_array_equal(sim.state, reference.state)
        elbow.append(reference.state[:, 2])
    assert (np.abs(np.array(elbow)) > 3.0).any(), (
        "the walk never reached the elbow's joint limit: the test lost its point"
    )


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
    a = one_member_buffer(env, 100)
    fill(env, a, 70)
    b = one_member_buffer(env, 100)
    b.load_state_dict(a.state_dict())
    for f in ReplayBuffer.FIELDS:
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    r1, r2 = np.random.default_rng(0), np.random.default_rng(0)
    for x, y in zip(a.sample([r1], 16, torch.device("cpu")), b.sample([r2], 16, torch.device("cpu"))):
        assert torch.equal(x, y)


def test_each_member_samples_its_own_rows_with_its_own_stream():
    """Member k's minibatch is rows idx_k of member k's buffer, idx_k drawn from rngs[k] alone."""
    buf = ReplayBuffer(3, 2, 1, 1, 1, 50)
    for i in range(40):
        m = np.arange(3)[:, None] * 1000.0 + i  # row i of member m holds m * 1000 + i
        buf.add(
            obs=m.repeat(2, 1),
            action=m,
            reward=m[:, 0],
            next_obs=m.repeat(2, 1),
            terminated=[False] * 3,
            qpos=m,
            qvel=m,
            t=[i] * 3,
        )
    rngs = [np.random.default_rng(s) for s in (7, 8, 9)]
    b = buf.sample(rngs, 16, torch.device("cpu"))
    assert b.obs.shape == (3, 16, 2) and b.reward.shape == (3, 16, 1)
    for k, s in enumerate((7, 8, 9)):
        idx = np.random.default_rng(s).integers(0, 40, 16)
        np.testing.assert_array_equal(b.reward[k, :, 0].numpy(), k * 1000.0 + idx)
