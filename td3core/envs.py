"""Reacher-v5 with the time limit counted here, and the simulator state at hand.

Gymnasium's TimeLimit wrapper hides when an episode was cut by time; we step the unwrapped MuJoCo
environment and report `truncated` ourselves, so the Bellman target can treat a time-limit
truncation as non-terminal. Saving and restoring the physics state serves checkpoints (the full
integration state, so a resumed episode continues bit for bit) and value measurement (qpos, qvel of
replay states).
"""

from __future__ import annotations

import copy

import gymnasium as gym
import mujoco
import numpy as np
from mujoco import rollout

_FULL_STATE = mujoco.mjtState.mjSTATE_INTEGRATION
_PHYSICS = mujoco.mjtState.mjSTATE_FULLPHYSICS  # time, qpos, qvel, act: what rollout takes


def collision_free(model: mujoco.MjModel) -> bool:
    """Whether no two geoms of the model can ever touch: no explicit contact pair, no flex, and no
    geom whose contype matches another's conaffinity (MuJoCo's contact filter). Reacher's are all 0."""
    ct, ca = model.geom_contype, model.geom_conaffinity
    can_touch = (ct[:, None] & ca[None, :]) | (ca[:, None] & ct[None, :])
    return model.npair == 0 and getattr(model, "nflex", 0) == 0 and not can_touch.any()


class Env:
    """One MuJoCo task with explicit termination, truncation and state access."""

    def __init__(self, env_id: str = "Reacher-v5", **kwargs):
        try:
            wrapped = gym.make(env_id, disable_env_checker=True, **kwargs)
        except gym.error.Error as e:
            raise ValueError(f"env_id: {env_id!r} is not a gymnasium task ({e})") from None
        if not hasattr(wrapped.unwrapped, "model") or wrapped.spec.max_episode_steps is None:
            raise ValueError(f"env_id: {env_id!r} is not a MuJoCo task with a time limit (td3core steps MuJoCo tasks)")
        self.env_id = env_id
        self.max_episode_steps = wrapped.spec.max_episode_steps
        self.env = wrapped.unwrapped
        self.model = self.env.model
        self.data = self.env.data
        self.obs_dim = self.env.observation_space.shape[0]
        self.act_dim = self.env.action_space.shape[0]
        self.max_action = float(self.env.action_space.high[0])
        self.t = 0  # steps taken in the current episode
        # Reacher's step done here with the same MuJoCo calls and formulas as ReacherEnv.step, without
        # its per-call Python (name lookups, info dict): 75 -> 30 us. tests/test_env_buffer.py checks
        # observations and rewards equal gymnasium's bit for bit. Other tasks go through gymnasium.
        self.is_reacher = type(self.env).__name__ == "ReacherEnv"
        self._fast_reacher = self.is_reacher and self.env.render_mode is None
        if self._fast_reacher:
            self._tip, self._target = self.model.body("fingertip").id, self.model.body("target").id
            self._w_dist, self._w_ctrl = self.env._reward_dist_weight, self.env._reward_control_weight

    def reset(self, seed: int | None = None) -> np.ndarray:
        obs, _ = self.env.reset(seed=seed)
        self.t = 0
        return obs

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool]:
        if self._fast_reacher:
            obs, reward, terminated = self._reacher_step(action)
        else:
            obs, reward, terminated, _, _ = self.env.step(action)
        self.t += 1
        truncated = (not terminated) and self.t >= self.max_episode_steps
        return obs, float(reward), bool(terminated), truncated

    def _reacher_step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool]:
        d = self.data
        if np.shape(action) != (self.model.nu,):
            raise ValueError(f"action: expected shape ({self.model.nu},), got {np.shape(action)}")
        d.ctrl[:] = action
        mujoco.mj_step(self.model, d, nstep=self.env.frame_skip)
        mujoco.mj_rnePostConstraint(self.model, d)
        vec = d.xpos[self._tip] - d.xpos[self._target]
        reward = -np.linalg.norm(vec) * self._w_dist + -np.square(action).sum() * self._w_ctrl
        qpos, qvel = d.qpos, d.qvel
        obs = np.concatenate([np.cos(qpos[:2]), np.sin(qpos[:2]), qpos[2:], qvel[:2], vec[:2]])
        return obs, reward, False

    def physics_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(qpos, qvel): enough to put a simulator back into this state (value measurement)."""
        return self.data.qpos.copy(), self.data.qvel.copy()

    def get_state(self) -> dict:
        """Everything needed to continue this episode exactly, including the RNG for resets."""
        full = np.empty(mujoco.mj_stateSize(self.model, _FULL_STATE))
        mujoco.mj_getState(self.model, self.data, full, _FULL_STATE)
        # Plain lists (exact for float64) so checkpoints load with torch's weights_only unpickler.
        return {
            "physics": full.tolist(),
            "t": self.t,
            "rng": self.env.np_random.bit_generator.state,
            "obs": self.env._get_obs().tolist(),
        }

    def set_state(self, s: dict) -> np.ndarray:
        mujoco.mj_setState(self.model, self.data, np.asarray(s["physics"], dtype=np.float64), _FULL_STATE)
        mujoco.mj_forward(self.model, self.data)
        self.t = int(s["t"])
        self.env.np_random.bit_generator.state = s["rng"]
        return np.asarray(s["obs"])

    def close(self) -> None:
        self.env.close()


class LockstepReacher:
    """n copies of the Reacher simulator stepped together in C, for Monte Carlo rollouts.

    Physics runs through `mujoco.rollout` (no Python loop over copies). Observation and reward use
    Reacher-v5's own formulas (`ReacherEnv._get_obs`, `_get_rew`); the fingertip and target
    positions they need come from the planar forward kinematics of the two-link arm, with link
    offsets read from the model, evaluated on the state after the step. (Reacher integrates with
    RK4, and the environment reads `xpos` left over from the last RK4 stage, which differs from the
    kinematics of the final state by ~1e-6, up to ~1e-3 at extreme joint velocities; positions,
    velocities and actions are identical.)
    """

    def __init__(self, env: Env, n: int):
        self.model = copy.copy(env.model)  # its own options (below), never the training environment's
        if collision_free(self.model):
            # Collision detection finds nothing on such a model, at a quarter of each RK4 stage's cost:
            # skipping it gives the same states bit for bit (tests/test_env_buffer.py), ~1.3x faster.
            self.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        self.frame_skip = env.env.frame_skip
        self.data = mujoco.MjData(self.model)
        self.n = n
        self.nq, self.nv = self.model.nq, self.model.nv
        pos = {name: self.model.body(name).pos.copy() for name in ("body0", "body1", "fingertip", "target")}
        self.base, self.link1, self.link2, self.target = (
            pos["body0"],
            pos["body1"][0],
            pos["fingertip"][0],
            pos["target"],
        )
        self.qpos0 = self.model.qpos0.copy()  # joint reference positions (the target's slides have ref != 0)
        self.state = np.zeros((n, mujoco.mj_stateSize(self.model, _PHYSICS)))
        self.w_dist, self.ctrl_weight = env.env._reward_dist_weight, env.env._reward_control_weight
        self.steps_taken = 0  # copy-steps simulated so far

    def restore(self, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Put copy i into the state (qpos[i], qvel[i]), as `MujocoEnv.set_state` does."""
        self.state[:] = 0.0
        self.state[:, 1 : 1 + self.nq] = qpos
        self.state[:, 1 + self.nq : 1 + self.nq + self.nv] = qvel

    def fingertip_minus_target(self, qpos: np.ndarray) -> np.ndarray:
        """(x, y) of fingertip minus target: both bodies sit at the same height."""
        q = qpos - self.qpos0
        a1, a12 = q[:, 0], q[:, 0] + q[:, 1]
        tip_x = self.base[0] + self.link1 * np.cos(a1) + self.link2 * np.cos(a12)
        tip_y = self.base[1] + self.link1 * np.sin(a1) + self.link2 * np.sin(a12)
        return np.stack([tip_x - (self.target[0] + q[:, 2]), tip_y - (self.target[1] + q[:, 3])], axis=1)

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Apply actions (n, act_dim) for one environment step; observations, rewards, terminated (never)."""
        self.steps_taken += self.n
        control = np.repeat(np.asarray(actions, np.float64)[:, None, :], self.frame_skip, axis=1)
        states, _ = rollout.rollout(self.model, self.data, self.state, control)
        self.state[:] = states[:, -1]
        qpos = self.state[:, 1 : 1 + self.nq]
        qvel = self.state[:, 1 + self.nq : 1 + self.nq + self.nv]
        vec = self.fingertip_minus_target(qpos)
        obs = np.concatenate([np.cos(qpos[:, :2]), np.sin(qpos[:, :2]), qpos[:, 2:], qvel[:, :2], vec], axis=1)
        reward = -np.linalg.norm(vec, axis=1) * self.w_dist - np.square(actions).sum(axis=1) * self.ctrl_weight
        return obs, reward, np.zeros(self.n, bool)


class LockstepTask:
    """n copies of any gymnasium MuJoCo task for Monte Carlo rollouts, each stepped by the task's own
    `step`: its reward and its termination (Hopper and Walker2d end when they fall). A copy that has
    terminated is not stepped again and returns reward 0. Python-bound (one `step` per copy); Reacher
    has the C-batched LockstepReacher.
    """

    def __init__(self, env: Env, n: int):
        self.envs = [gym.make(env.env_id, disable_env_checker=True).unwrapped for _ in range(n)]
        self.n, self.obs_dim = n, env.obs_dim
        self.alive = np.ones(n, bool)
        self.steps_taken = 0  # copy-steps simulated so far (the cost: benchmarks/value_measurement.py)
        # The task's control cost per unit |a|^2 (NaN where the task has no such weight).
        self.ctrl_weight = float(getattr(env.env, "_ctrl_cost_weight", np.nan))

    def restore(self, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Put copy i into the state (qpos[i], qvel[i]) (`MujocoEnv.set_state`); every copy is alive again."""
        for e, p, v in zip(self.envs, qpos, qvel):
            e.set_state(p, v)
        self.alive[:] = True

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One step of every live copy; observations, rewards (0 once terminated), terminated (ever)."""
        obs, reward = np.zeros((self.n, self.obs_dim)), np.zeros(self.n)
        live = np.flatnonzero(self.alive)
        for i in live:
            obs[i], reward[i], terminated, _, _ = self.envs[i].step(np.asarray(actions[i], np.float64))
            self.alive[i] = not terminated
        self.steps_taken += len(live)
        return obs, reward, ~self.alive
