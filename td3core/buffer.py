"""Replay storage of transitions, with the physics state (qpos, qvel) and episode time step of each.

One buffer per member, held as one set of arrays with a leading member axis: the members of a
group step their environments together, so they share the write position and the fill level.
The physics state lets value measurement put a simulator back into a buffered state s and roll
the current policy out from there.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch


class Batch(NamedTuple):
    """One minibatch per member: obs (K, B, obs_dim), action (K, B, act_dim), reward, not_done (K, B, 1)."""

    obs: torch.Tensor
    action: torch.Tensor
    reward: torch.Tensor
    next_obs: torch.Tensor
    not_done: torch.Tensor


class ReplayBuffer:
    """K ring buffers of (s, a, r, s', not_done, qpos, qvel, t) in preallocated arrays."""

    FIELDS = ("obs", "action", "reward", "next_obs", "not_done", "qpos", "qvel", "t")

    def __init__(self, members: int, obs_dim: int, act_dim: int, nq: int, nv: int, capacity: int):
        self.members = members
        self.capacity = capacity
        self.ptr = 0
        self.size = 0
        # The five fields a minibatch needs are columns of one table: sampling is one row gather.
        widths = (obs_dim, act_dim, 1, obs_dim, 1)
        self._table = np.zeros((members, capacity, sum(widths)), np.float32)
        cols = np.cumsum((0,) + widths)
        self.obs, self.action, self.reward, self.next_obs, self.not_done = (
            self._table[..., a:b] for a, b in zip(cols[:-1], cols[1:])
        )
        self._widths = list(widths)
        self._rows = torch.from_numpy(self._table).view(members * capacity, -1)
        self._member_offset = (np.arange(members) * capacity)[:, None]
        self.qpos = np.zeros((members, capacity, nq), np.float64)
        self.qvel = np.zeros((members, capacity, nv), np.float64)
        self.t = np.zeros((members, capacity), np.int32)  # time step of s within its episode

    def add(self, *, obs, action, reward, next_obs, terminated, qpos, qvel, t) -> None:
        """One transition per member (each argument has the member axis first), every field by name."""
        i = self.ptr
        self.obs[:, i] = obs
        self.action[:, i] = action
        self.reward[:, i, 0] = reward
        self.next_obs[:, i] = next_obs
        self.not_done[:, i, 0] = 1.0 - np.asarray(terminated, np.float32)
        self.qpos[:, i] = qpos
        self.qvel[:, i] = qvel
        self.t[:, i] = t
        self.ptr = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample_indices(self, rng: np.random.Generator, n: int) -> np.ndarray:
        return rng.integers(0, self.size, size=n)

    def batch(self, idx: np.ndarray, device: torch.device) -> Batch:
        """Rows idx[k] of member k's buffer, for every k: idx (K, B)."""
        flat = torch.from_numpy((idx + self._member_offset).reshape(-1))
        rows = self._rows.index_select(0, flat).view(self.members, idx.shape[1], -1).to(device, non_blocking=True)
        return Batch(*rows.split(self._widths, dim=2))

    def sample(self, rngs: list[np.random.Generator], n: int, device: torch.device) -> Batch:
        """A minibatch of n per member, member k's indices from its own stream rngs[k]."""
        return self.batch(np.stack([self.sample_indices(r, n) for r in rngs]), device)

    def member(self, k: int) -> dict[str, np.ndarray]:
        """Member k's filled rows of every field (views)."""
        return {f: getattr(self, f)[k, : self.size] for f in self.FIELDS}

    def state_dict(self) -> dict:
        n = self.size
        return {
            "ptr": self.ptr,
            "size": n,
            "table": torch.from_numpy(self._table[:, :n].copy()),
            "qpos": torch.from_numpy(self.qpos[:, :n].copy()),
            "qvel": torch.from_numpy(self.qvel[:, :n].copy()),
            "t": torch.from_numpy(self.t[:, :n].copy()),
        }

    def load_state_dict(self, s: dict) -> None:
        n = int(s["size"])
        if s["table"].shape[0] != self.members or n > self.capacity:
            raise ValueError(
                f"buffer: checkpoint holds {s['table'].shape[0]} members x {n} rows, "
                f"this buffer {self.members} x {self.capacity}"
            )
        self._table[:, :n] = s["table"].numpy()
        self.qpos[:, :n] = s["qpos"].numpy()
        self.qvel[:, :n] = s["qvel"].numpy()
        self.t[:, :n] = s["t"].numpy()
        self.ptr, self.size = int(s["ptr"]), n
