"""Value estimates against the true value (the TD3 paper's overestimation measurement).

- estimate: the critic's Q(s, a) averaged over `value_states` replay pairs (Q1, and min(Q1, Q2)).
- true value: for `true_value_rollouts` replay pairs, restore the simulator to s, take the buffered
  a, then follow the current deterministic policy for `true_value_horizon` steps, all rollouts in
  lock-step (one batched policy forward per time step), and average the discounted return.

Truncation is not terminal in the Bellman target, so the critic estimates an infinite-horizon value;
the rollout ignores the 50-step time limit and runs until gamma**H is negligible (0.99**500 =
0.0066). The same rollouts cut at the episode's own time limit give `true_value_episode`.
"""

from __future__ import annotations

import numpy as np
import torch

from td3core import backprop
from td3core.buffer import ReplayBuffer
from td3core.envs import Env, LockstepReacher

KINDS = ("estimate_q1", "estimate_min", "estimate_q1_paired", "estimate_min_paired", "true_value", "true_value_episode")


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
    sim: LockstepReacher, actor, qpos, qvel, first_action, t0, discount: float, horizon: int, episode_steps: int, device
) -> tuple[np.ndarray, np.ndarray]:
    """Per rollout: the discounted return over `horizon` steps, and the same cut at the time limit.

    Rollout i starts in (qpos[i], qvel[i]) at episode step t0[i], takes first_action[i], then
    follows `actor`. The time-limit cut keeps the episode's remaining episode_steps - t0[i] rewards.
    """
    sim.restore(qpos, qvel)
    remaining = episode_steps - np.asarray(t0)
    full = np.zeros(sim.n)
    episode = np.zeros(sim.n)
    action = np.asarray(first_action, dtype=np.float64)
    weight = 1.0
    for k in range(horizon):
        obs, reward = sim.step(action)
        full += weight * reward
        episode += np.where(k < remaining, weight * reward, 0.0)
        weight *= discount
        if k + 1 < horizon:
            action = actor(torch.as_tensor(obs, dtype=torch.float32, device=device)).double().cpu().numpy()
            np.nan_to_num(action, copy=False)  # a diverged member's rollouts must not break the simulator
    return full, episode


class ValueMeter:
    """Measures estimate and true value of every member; the lock-step simulators are made once and reused.

    All members' rollouts run as one lock-step batch (K * n simulator copies, one batched policy
    forward per time step), so a group pays the Python and dispatch cost of one measurement.
    """

    def __init__(self, env: Env, members: int, n_rollouts: int):
        self.env = env
        self.members, self.n = members, n_rollouts
        self.sim = LockstepReacher(env, members * n_rollouts)

    def measure(self, agent, buffer: ReplayBuffer, cfg, rngs: list[np.random.Generator]) -> list[dict[str, float]]:
        """One dict of KINDS per member; member k's replay pairs are drawn with rngs[k]."""
        est = np.stack([buffer.sample_indices(r, cfg.value_states) for r in rngs])
        pairs = np.stack([buffer.sample_indices(r, cfg.true_value_rollouts) for r in rngs])
        rows = np.arange(self.members)[:, None]
        q1, qmin = critic_estimates(agent, buffer.obs[rows, est], buffer.action[rows, est])
        q1_p, qmin_p = critic_estimates(agent, buffer.obs[rows, pairs], buffer.action[rows, pairs])
        flat = lambda x: x[rows, pairs].reshape(self.members * self.n, *x.shape[2:])  # noqa: E731
        full, episode = discounted_returns(
            self.sim,
            stacked_policy(agent),
            flat(buffer.qpos),
            flat(buffer.qvel),
            flat(buffer.action),
            flat(buffer.t),
            cfg.discount,
            cfg.true_value_horizon,
            self.env.max_episode_steps,
            agent.device,
        )
        full, episode = full.reshape(self.members, -1).mean(axis=1), episode.reshape(self.members, -1).mean(axis=1)
        return [
            {
                "estimate_q1": float(q1[k]),
                "estimate_min": float(qmin[k]),
                "estimate_q1_paired": float(q1_p[k]),
                "estimate_min_paired": float(qmin_p[k]),
                "true_value": float(full[k]),
                "true_value_episode": float(episode[k]),
            }
            for k in range(self.members)
        ]
