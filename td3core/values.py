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

from td3core.buffer import ReplayBuffer
from td3core.envs import Env, LockstepReacher

KINDS = ("estimate_q1", "estimate_min", "estimate_q1_paired", "estimate_min_paired",
         "true_value", "true_value_episode")


@torch.no_grad()
def critic_estimates(critic, obs: np.ndarray, action: np.ndarray, device) -> tuple[float, float]:
    """Mean Q1 and mean min over heads on the given pairs."""
    q = critic(torch.as_tensor(obs, device=device), torch.as_tensor(action, device=device)).float()
    return float(q[0].mean()), float(q.min(dim=0).values.mean())


@torch.no_grad()
def discounted_returns(sim: LockstepReacher, actor, qpos, qvel, first_action, t0, discount: float,
                       horizon: int, episode_steps: int, device) -> tuple[np.ndarray, np.ndarray]:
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
    return full, episode


class ValueMeter:
    """Measures estimate and true value; the lock-step simulators are made once and reused."""

    def __init__(self, env: Env, n_rollouts: int):
        self.env = env
        self.sim = LockstepReacher(env, n_rollouts)

    def measure(self, agent, buffer: ReplayBuffer, cfg, rng: np.random.Generator) -> dict[str, float]:
        dev = agent.device
        idx = buffer.sample_indices(rng, cfg.value_states)
        q1, qmin = critic_estimates(agent.critic, buffer.obs[idx], buffer.action[idx], dev)
        idx = buffer.sample_indices(rng, cfg.true_value_rollouts)
        q1_p, qmin_p = critic_estimates(agent.critic, buffer.obs[idx], buffer.action[idx], dev)
        full, episode = discounted_returns(
            self.sim, agent.actor, buffer.qpos[idx], buffer.qvel[idx], buffer.action[idx], buffer.t[idx],
            cfg.discount, cfg.true_value_horizon, self.env.max_episode_steps, dev)
        return {"estimate_q1": q1, "estimate_min": qmin, "estimate_q1_paired": q1_p,
                "estimate_min_paired": qmin_p, "true_value": float(full.mean()),
                "true_value_episode": float(episode.mean())}
