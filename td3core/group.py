"""The state of a group of runs, and what one step of it does: act, store, update, evaluate.

A group is K runs of one configuration that differ only in seed, trained in one process (a single
run is the group of one). `Group` holds their state: one agent with K members, one replay buffer
with a member axis, K environments and every random stream per member (td3core.train's Trainer
drives it and writes each member's run folder exactly as a single run writes it).

The authors' protocol for Reacher: `start_steps` uniform random actions, then pi(s) + N(0, 0.1)
clipped to the action bounds; one critic update per environment step once acting starts;
evaluation before training and every `eval_every` steps with the deterministic policy, 10 episodes
in a separate environment seeded with seed + 100 (re-seeded at every evaluation, so every
evaluation sees the same 10 episodes, as in the authors' `eval_policy`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from td3core.agent import TD3Agent
from td3core.buffer import ReplayBuffer
from td3core.config import TD3Config
from td3core.envs import Env


@dataclass
class History:
    """What one member has produced so far; saved in checkpoints so a resumed run writes it all."""

    evaluations: list[list] = field(default_factory=list)  # step, mean, std, returns
    values: list[list] = field(default_factory=list)  # step, kind, value
    timings: list[list] = field(default_factory=list)  # step, elapsed_s
    diverged_step: int | None = None
    measurement_s: float = 0.0  # this member's share of the group's value-measurement seconds
    measurement_copy_steps: int = 0  # and of the simulator copy-steps those measurements took
    finished: bool = False  # outputs written (diverged, or the group reached total_steps)


class Group:
    """The state of K runs trained together: agent, replay buffer, environments, random streams, history."""

    def __init__(self, cfg: TD3Config, seeds: list[int], device: torch.device, fixed_actors: list[Path] | None):
        self.cfg, self.seeds, self.device = cfg, list(seeds), device
        self.fixed = fixed_actors is not None
        self.envs = [Env(cfg.env_id) for _ in seeds]
        self.eval_envs = [Env(cfg.env_id) for _ in seeds]
        env = self.envs[0]
        self.agent = TD3Agent(cfg, seeds, env.obs_dim, env.act_dim, env.max_action, device, fixed_actor=self.fixed)
        for k, path in enumerate(fixed_actors or []):
            self.agent.load_fixed_actor(k, torch.load(path, map_location=device, weights_only=True))
        self.buffer = ReplayBuffer(
            len(seeds),
            env.obs_dim,
            env.act_dim,
            env.model.nq,
            env.model.nv,
            min(cfg.buffer_size, max(cfg.total_steps, 1)),
        )
        # Per member: exploration noise and minibatch indices (the agent holds the smoothing noise).
        self.rngs = [np.random.default_rng(s) for s in seeds]
        self.obs = np.stack([e.reset(seed=s) for e, s in zip(self.envs, seeds)])
        self.histories = [History() for _ in seeds]
        self.step = 0

    @property
    def members(self) -> int:
        return len(self.seeds)

    def active(self) -> list[int]:
        return [k for k, h in enumerate(self.histories) if not h.finished]

    def state_dict(self) -> dict:
        return {
            "seeds": self.seeds,
            "step": self.step,
            "agent": self.agent.state_dict(),
            "buffer": self.buffer.state_dict(),
            "rngs": [r.bit_generator.state for r in self.rngs],
            "envs": [e.get_state() for e in self.envs],
            "histories": [h.__dict__ for h in self.histories],
        }

    def load_state_dict(self, s: dict) -> None:
        self.agent.load_state_dict(s["agent"])
        self.buffer.load_state_dict(s["buffer"])
        for r, state in zip(self.rngs, s["rngs"]):
            r.bit_generator.state = state
        self.obs = np.stack([e.set_state(state) for e, state in zip(self.envs, s["envs"])])
        self.histories = [History(**h) for h in s["histories"]]
        self.step = int(s["step"])

    # --- one environment step of every member, and its update ------------------------------------
    def explore_actions(self) -> np.ndarray:
        env, cfg = self.envs[0], self.cfg
        # A fixed actor acts (with exploration noise) from the first step: its critics learn its
        # own value, so uniform random start actions would only fill the buffer with another policy.
        if self.step < cfg.start_steps and not self.fixed:
            return np.stack([r.uniform(-env.max_action, env.max_action, env.act_dim) for r in self.rngs])
        noise = np.stack([r.normal(0.0, env.max_action * cfg.expl_noise, env.act_dim) for r in self.rngs])
        actions = (self.agent.act(self.obs) + noise).clip(-env.max_action, env.max_action)
        for k, h in enumerate(self.histories):
            if h.finished:  # a finished (diverged) member idles: its weights may be non-finite
                actions[k] = 0.0
        return actions

    def env_step(self, actions: np.ndarray) -> None:
        physics = [e.physics_state() for e in self.envs]
        episode_t = [e.t for e in self.envs]
        results = [e.step(a) for e, a in zip(self.envs, actions)]
        next_obs = np.stack([r[0] for r in results])
        self.buffer.add(
            obs=self.obs,
            action=actions,
            reward=[r[1] for r in results],
            next_obs=next_obs,
            terminated=[r[2] for r in results],
            qpos=[p[0] for p in physics],
            qvel=[p[1] for p in physics],
            t=episode_t,
        )
        for k, (e, (_, _, terminated, truncated)) in enumerate(zip(self.envs, results)):
            if terminated or truncated:
                next_obs[k] = e.reset()
        self.obs = next_obs
        self.step += 1

    def update(self) -> None:
        self.agent.update(self.buffer.sample(self.rngs, self.cfg.batch_size, self.device))

    # --- measurements ---------------------------------------------------------------------------
    def evaluate(self) -> list[list[float]]:
        """Per member: undiscounted returns of eval_episodes deterministic episodes, the same every call.

        The members' episodes run in lock-step (one batched policy call per step); a member whose
        episode has ended waits for the others.
        """
        returns = [[] for _ in self.seeds]
        obs = np.stack([e.reset(seed=s + 100) for e, s in zip(self.eval_envs, self.seeds)])
        for ep in range(self.cfg.eval_episodes):
            if ep:
                obs = np.stack([e.reset() for e in self.eval_envs])
            totals, done = np.zeros(self.members), np.zeros(self.members, bool)
            while not done.all():
                actions = self.agent.act(obs)
                for k, e in enumerate(self.eval_envs):
                    if not done[k]:
                        obs[k], reward, terminated, truncated = e.step(actions[k])
                        totals[k] += reward
                        done[k] = terminated or truncated
            for k in range(self.members):
                returns[k].append(float(totals[k]))
        return returns
