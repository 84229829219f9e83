"""Value estimates against the true value (the TD3 paper's overestimation measurement).

- estimate: the critic's Q(s, a) averaged over `value_states` replay pairs (Q1, and min(Q1, Q2)).
- true value: for `true_value_rollouts` replay pairs, restore the simulator to s, take the buffered
  a, then follow the current deterministic policy for `true_value_horizon` steps, all rollouts in
  lock-step (one batched policy forward per time step), and average the discounted return.

Truncation is not terminal in the Bellman target, so the critic estimates an infinite-horizon value;
the rollout ignores the 50-step time limit and runs until gamma**H is negligible (0.99**500 =
0.0066). The same rollouts cut at the episode's own time limit give `true_value_episode`.

At a run's final measurement two more rollout sets test why target policy smoothing lowers the
estimate: the smoothed Bellman target, r + gamma * Q(s', clip(pi(s') + clip(eps))), has as its fixed
point the value of the policy that acts with that noise. So from the same pairs:
- `true_value_smoothed`: the return when every action after the buffered one is
  clip(pi(s) + clip(N(0, policy_noise), +-noise_clip), +-max_action), the target's own action;
- `true_value_ctrl`, `true_value_smoothed_ctrl`: the control-cost part (-|a|^2 terms) of each return,
  so the gap between the two values splits into what the noise costs in torque and in distance.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch

from td3core import backprop
from td3core.buffer import ReplayBuffer
from td3core.envs import Env, LockstepReacher, LockstepTask

KINDS = ("estimate_q1", "estimate_min", "estimate_q1_paired", "estimate_min_paired", "true_value", "true_value_episode")
# Measured at a run's final measurement only (each is another set of rollouts).
FINAL_KINDS = ("true_value_ctrl", "true_value_smoothed", "true_value_smoothed_ctrl")


class Returns(NamedTuple):
    """Per rollout: discounted return over the horizon, the same cut at the time limit, its control-cost part."""

    full: np.ndarray
    episode: np.ndarray
    control: np.ndarray


@torch.no_grad()
def critic_estimates(agent, obs: np.ndarray, action: np.ndarray, chunk: int = 2500) -> tuple[np.ndarray, np.ndarray]:
    """Per member, mean Q1 and mean min over heads on its pairs: obs (K, N, obs_dim), action (K, N, act_dim)."""
    q1, qmin = np.zeros(obs.shape[0]), np.zeros(obs.shape[0])
    for i in range(0, obs.shape[1], chunk):  # bounded activations: (H * K, chunk, 256)
        o = torch.as_tensor(obs[:, i : i + chunk], device=agent.device)
        a = torch.as_tensor(action[:, i : i + chunk], device=agent.device)
        q = backprop.forward(agent.critic_fp32, o, a)[0].view(agent.heads, agent.members, -1).double()
        q1 += q[0].sum(dim=1).cpu().numpy()
        qmin += q.amin(dim=0).sum(dim=1).cpu().numpy()
    return q1 / obs.shape[1], qmin / obs.shape[1]


def stacked_policy(agent):
    """The members' deterministic policies as one callable on (K * n, obs_dim), member-major rows."""

    def policy(obs: torch.Tensor) -> torch.Tensor:
        x = obs.view(agent.members, -1, obs.shape[-1])
        return backprop.forward(agent.actor_fp32, x)[0].reshape(obs.shape[0], -1)

    return policy


@torch.no_grad()
def discounted_returns(
    sim: LockstepReacher | LockstepTask,
    actor,
    qpos,
    qvel,
    first_action,
    t0,
    discount: float,
    horizon: int,
    episode_steps: int,
    device,
    noise: np.ndarray | None = None,
    max_action: float = 1.0,
) -> Returns:
    """Rollout i starts in (qpos[i], qvel[i]) at episode step t0[i], takes first_action[i], then follows `actor`.

    The time-limit cut keeps the episode's remaining episode_steps - t0[i] rewards; a true
    termination ends the rollout (the reward of its last step counts). With `noise` (horizon, n,
    act_dim), the policy's action at step k is clip(actor(s) + noise[k], +-max_action).
    """
    sim.restore(qpos, qvel)
    remaining = episode_steps - np.asarray(t0)
    full, episode, control = np.zeros(sim.n), np.zeros(sim.n), np.zeros(sim.n)
    action = np.asarray(first_action, dtype=np.float64)
    weight, alive = 1.0, np.ones(sim.n, bool)
    for k in range(horizon):
        obs, reward, terminated = sim.step(action)
        full += weight * reward
        episode += np.where(k < remaining, weight * reward, 0.0)
        control -= np.where(alive, weight * sim.ctrl_weight * np.square(action).sum(axis=1), 0.0)
        alive &= ~terminated
        weight *= discount
        if not alive.any():
            break
        if k + 1 < horizon:
            action = actor(torch.as_tensor(obs, dtype=torch.float32, device=device)).double().cpu().numpy()
            np.nan_to_num(action, copy=False)  # a diverged member's rollouts must not break the simulator
            if noise is not None:
                action = np.clip(action + noise[k + 1], -max_action, max_action)
    return Returns(full, episode, control)


def smoothing_noise(rngs: list[np.random.Generator], n: int, horizon: int, act_dim: int, cfg, max_action: float):
    """Target smoothing's clipped Gaussian noise for n rollouts of each member: (horizon, K * n, act_dim)."""
    c = cfg.noise_clip * max_action
    draws = [np.clip(r.normal(0.0, cfg.policy_noise * max_action, (horizon, n, act_dim)), -c, c) for r in rngs]
    return np.concatenate(draws, axis=1)


class ValueMeter:
    """Measures estimate and true value of every member; the lock-step simulators are made once and reused.

    On Reacher all members' rollouts run as one lock-step batch (K * n simulator copies in C, one
    batched policy forward per time step), so a group pays the Python and dispatch cost of one
    measurement. Any other task steps n copies of its gymnasium environment (its own reward and
    termination), member after member, each with its own actor.
    """

    def __init__(self, env: Env, members: int, n_rollouts: int):
        self.env = env
        self.members, self.n = members, n_rollouts
        self.lockstep = env.is_reacher
        self.sim = LockstepReacher(env, members * n_rollouts) if self.lockstep else LockstepTask(env, n_rollouts)

    def measure(
        self, agent, buffer: ReplayBuffer, cfg, rngs: list[np.random.Generator], final: bool = False
    ) -> list[dict[str, float]]:
        """One dict of KINDS per member (and FINAL_KINDS if final); member k's pairs are drawn with rngs[k]."""
        est = np.stack([buffer.sample_indices(r, cfg.value_states) for r in rngs])
        pairs = np.stack([buffer.sample_indices(r, cfg.true_value_rollouts) for r in rngs])
        rows = np.arange(self.members)[:, None]
        q1, qmin = critic_estimates(agent, buffer.obs[rows, est], buffer.action[rows, est])
        q1_p, qmin_p = critic_estimates(agent, buffer.obs[rows, pairs], buffer.action[rows, pairs])
        flat = lambda x: x[rows, pairs].reshape(self.members * self.n, *x.shape[2:])  # noqa: E731
        per_member = lambda x: x.reshape(self.members, -1).mean(axis=1)  # noqa: E731

        def run(policy, starts, noise) -> Returns:
            return discounted_returns(
                self.sim,
                policy,
                *starts,
                cfg.discount,
                cfg.true_value_horizon,
                self.env.max_episode_steps,
                agent.device,
                noise,
                self.env.max_action,
            )

        def rollouts(noise=None) -> Returns:
            starts = [flat(buffer.qpos), flat(buffer.qvel), flat(buffer.action), flat(buffer.t)]
            if self.lockstep:
                r = run(stacked_policy(agent), starts, noise)
            else:
                parts = []
                for k in range(self.members):
                    mine = slice(k * self.n, (k + 1) * self.n)
                    actor = agent.member_actor(k)
                    parts.append(run(actor, [s[mine] for s in starts], None if noise is None else noise[:, mine]))
                r = Returns(*(np.concatenate(x) for x in zip(*parts)))
            return Returns(*(per_member(x) for x in r))

        plain = rollouts()
        out = [
            {
                "estimate_q1": float(q1[k]),
                "estimate_min": float(qmin[k]),
                "estimate_q1_paired": float(q1_p[k]),
                "estimate_min_paired": float(qmin_p[k]),
                "true_value": float(plain.full[k]),
                "true_value_episode": float(plain.episode[k]),
            }
            for k in range(self.members)
        ]
        if final:
            act_dim = buffer.action.shape[-1]
            noise = smoothing_noise(rngs, self.n, cfg.true_value_horizon, act_dim, cfg, self.env.max_action)
            smoothed = rollouts(noise)
            for k, d in enumerate(out):
                d["true_value_ctrl"] = float(plain.control[k])
                d["true_value_smoothed"] = float(smoothed.full[k])
                d["true_value_smoothed_ctrl"] = float(smoothed.control[k])
        return out
