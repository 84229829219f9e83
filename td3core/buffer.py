"""Replay storage of transitions, with the physics state (qpos, qvel) and episode time step of each.

The physics state lets value measurement put a simulator back into a buffered state s and roll
the current policy out from there.
"""

from __future__ import annotations

import numpy as np
import torch

from td3core.agent import Batch


class ReplayBuffer:
    """Ring buffer of (s, a, r, s', not_done, qpos, qvel, t) in preallocated arrays."""

    FIELDS = ("obs", "action", "reward", "next_obs", "not_done", "qpos", "qvel", "t")

    def __init__(self, obs_dim: int, act_dim: int, nq: int, nv: int, capacity: int):
        self.capacity = capacity
        self.ptr = 0
        self.size = 0
        # The five fields a minibatch needs are columns of one table: sampling is one row gather.
        widths = (obs_dim, act_dim, 1, obs_dim, 1)
        self._table = np.zeros((capacity, sum(widths)), np.float32)
        cols = np.cumsum((0,) + widths)
        self.obs, self.action, self.reward, self.next_obs, self.not_done = (
            self._table[:, a:b] for a, b in zip(cols[:-1], cols[1:]))
        self._widths = list(widths)
        self._table_t = torch.from_numpy(self._table)
        self.qpos = np.zeros((capacity, nq), np.float64)
        self.qvel = np.zeros((capacity, nv), np.float64)
        self.t = np.zeros(capacity, np.int32)  # time step of s within its episode

    def add(self, obs, action, reward, next_obs, terminated: bool, qpos, qvel, t: int) -> None:
        i = self.ptr
        self.obs[i] = obs
        self.action[i] = action
        self.reward[i] = reward
        self.next_obs[i] = next_obs
        self.not_done[i] = 0.0 if terminated else 1.0
        self.qpos[i] = qpos
        self.qvel[i] = qvel
        self.t[i] = t
        self.ptr = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample_indices(self, rng: np.random.Generator, n: int) -> np.ndarray:
        return rng.integers(0, self.size, size=n)

    def batch(self, idx: np.ndarray, device: torch.device) -> Batch:
        rows = self._table_t.index_select(0, torch.from_numpy(idx)).to(device, non_blocking=True)
        return Batch(*rows.split(self._widths, dim=1))

    def sample(self, rng: np.random.Generator, n: int, device: torch.device) -> Batch:
        return self.batch(self.sample_indices(rng, n), device)

    # --- checkpointing: only the filled part is saved ------------------------------------------
    def state_dict(self) -> dict:
        n = self.size
        return {"ptr": self.ptr, "size": n, **{f: torch.from_numpy(getattr(self, f)[:n].copy()) for f in self.FIELDS}}

    def load_state_dict(self, s: dict) -> None:
        n = int(s["size"])
        for f in self.FIELDS:
            getattr(self, f)[:n] = s[f].numpy()
        self.size, self.ptr = n, int(s["ptr"])
