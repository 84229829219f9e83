"""The TD3 update, with its three components as three visible switches.

    y = r + gamma * not_done * [min_i | Q_1] Q'_i(s', a~)       clipped double Q (or a single critic)
    a~ = clip(pi'(s') + clip(N(0, sigma), -c, c), -max, max)     target policy smoothing (or pi'(s'))
    every d critic updates: actor step on -Q_1(s, pi(s)), then  policy delay d
    theta' <- tau theta + (1 - tau) theta'  for critic and actor targets
"""

from __future__ import annotations

import copy
from typing import NamedTuple

import numpy as np
import torch

from td3core import backprop
from td3core.config import TD3Config
from td3core.networks import Actor, Critic
from td3core.optim import FusedAdam


class Batch(NamedTuple):
    obs: torch.Tensor
    action: torch.Tensor
    reward: torch.Tensor
    next_obs: torch.Tensor
    not_done: torch.Tensor


def soft_update(target: torch.nn.Module, source: torch.nn.Module, tau: float) -> None:
    """theta' <- tau * theta + (1 - tau) * theta'; tau = 1 copies exactly (no target network)."""
    _soft_update([p.detach() for p in target.parameters()], [p.detach() for p in source.parameters()], tau)


def _soft_update(targets: list[torch.Tensor], sources: list[torch.Tensor], tau: float) -> None:
    if tau == 1.0:
        torch._foreach_copy_(targets, sources)
    else:
        torch._foreach_lerp_(targets, sources, tau)


class TD3Agent:
    """Actor, critic, their targets and optimisers; `update` is one gradient step of the critic."""

    def __init__(self, cfg: TD3Config, obs_dim: int, act_dim: int, max_action: float,
                 device: torch.device | str = "cpu", fixed_actor: bool = False):
        self.cfg = cfg
        self.device = torch.device(device)
        self.max_action = max_action
        # Fixed-policy mode (the target-network experiment): the actor is never trained.
        self.fixed_actor = fixed_actor
        n_heads = 2 if cfg.clipped_double_q else 1
        self.actor = Actor(obs_dim, act_dim, cfg.hidden, max_action).to(self.device)
        self.critic = Critic(obs_dim, act_dim, cfg.hidden, n_heads, cfg.critic_action_layer).to(self.device)
        self.actor_target = copy.deepcopy(self.actor).requires_grad_(False)
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)
        # Parameter order matches the gradients backprop returns: critic weights then biases
        # (per layer), actor weight0, bias0, weight1, ...
        self.critic_params = [*self.critic.weights, *self.critic.biases]
        self.actor_params = list(self.actor.parameters())
        self.actor_opt = FusedAdam(self.actor_params, cfg.actor_lr)
        self.critic_opt = FusedAdam(self.critic_params, cfg.critic_lr, cfg.critic_weight_decay)
        # Tensor views the hot path reuses every step (they alias the parameters, so they follow
        # every in-place optimiser step and every load_state_dict).
        precision = cfg.precision
        self._critic = backprop.critic_tensors(self.critic, precision=precision)
        self._critic_q1 = backprop.critic_tensors(self.critic, slice(0, 1), precision)
        self._critic_target = backprop.critic_tensors(self.critic_target, precision=precision)
        self._actor = backprop.actor_tensors(self.actor, precision)
        self._actor_target = backprop.actor_tensors(self.actor_target, precision)
        if self.device.type == "cpu":
            self._actor_np = [(w.numpy(), b.numpy()) for w, b in zip(self._actor.weights, self._actor.biases)]
        # (targets, sources) of every target network, and of the critic's alone (fixed-policy mode).
        critic_pair = ([p.detach() for p in self.critic_target.parameters()], [p.detach() for p in self.critic_params])
        actor_pair = ([p.detach() for p in self.actor_target.parameters()], [p.detach() for p in self.actor_params])
        self._all_targets = (critic_pair[0] + actor_pair[0], critic_pair[1] + actor_pair[1])
        self._critic_targets = critic_pair
        self.noise_gen = torch.Generator(device=self.device).manual_seed(cfg.seed)
        self.critic_updates = 0
        self.actor_updates = 0
        self._last_q = torch.zeros(1, device=self.device)  # Q of the latest batch (divergence check)
        self._minus_mean: dict[tuple, torch.Tensor] = {}  # d(-mean Q1)/dQ1, one constant per batch shape

    @property
    def last_q_abs_max(self) -> float:
        """Largest |Q| of the latest batch; computed on demand, so the hot loop never syncs on it."""
        return float(self._last_q.abs().max())

    @torch.no_grad()
    def act(self, obs: np.ndarray) -> np.ndarray:
        """Deterministic action pi(s) for one observation."""
        if self.device.type != "cpu":
            o = torch.as_tensor(obs, dtype=torch.float32, device=self.device).unsqueeze(0)
            return self.actor(o)[0].cpu().numpy().astype(np.float64)
        # One observation on the CPU: three numpy matrix-vector products on views of the actor's
        # weights take a fifth of the time of a chain of torch calls (always in fp32).
        x = np.asarray(obs, dtype=np.float32)
        last = len(self._actor_np) - 1
        for i, (w, b) in enumerate(self._actor_np):
            x = w @ x + b
            if i < last:
                np.maximum(x, 0.0, out=x)
        return np.tanh(x).astype(np.float64) * self.max_action

    @torch.inference_mode()
    def target_action(self, next_obs: torch.Tensor) -> torch.Tensor:
        a, _ = backprop.actor_forward(self._actor_target, next_obs)
        if self.cfg.target_policy_smoothing:
            c, m = self.cfg.noise_clip * self.max_action, self.max_action
            noise = torch.randn(a.shape, generator=self.noise_gen, device=self.device)
            a = a.add_(noise.mul_(self.cfg.policy_noise * m).clamp_(-c, c)).clamp_(-m, m)
        return a

    @torch.inference_mode()
    def bellman_target(self, b: Batch) -> torch.Tensor:
        q_next, _ = backprop.critic_forward(self._critic_target, b.next_obs, self.target_action(b.next_obs))
        q_next = q_next.amin(dim=0) if self.cfg.clipped_double_q else q_next[0]  # heads (2 or 1), B, 1
        # not_done is 0 only at true terminations: a time-limit truncation still bootstraps.
        return torch.addcmul(b.reward, b.not_done, q_next, value=self.cfg.discount)

    @torch.inference_mode()
    def update(self, b: Batch) -> None:
        """One critic step; every d-th call also an actor step and the target updates.

        Gradients come from the closed-form backward passes in `backprop` (same function as
        autograd on the modules, checked in the tests, without building a graph per step).
        """
        y = self.bellman_target(b)
        q, inputs = backprop.critic_forward(self._critic, b.obs, b.action)
        # Loss = sum over heads of each head's mean squared error to y (every critic regresses to y).
        grad_q = torch.sub(q, y).mul_(2.0 / q.shape[1])
        w_grads, b_grads, _ = backprop.critic_backward(self._critic, inputs, grad_q)
        self.critic_opt.step([*w_grads, *b_grads])
        self.critic_updates += 1
        self._last_q = q

        if self.critic_updates % self.cfg.policy_delay == 0:
            if not self.fixed_actor:
                # Deterministic policy gradient through the first head: loss = -mean Q1(s, pi(s)).
                a, cache = backprop.actor_forward(self._actor, b.obs)
                q1, q1_inputs = backprop.critic_forward(self._critic_q1, b.obs, a)
                grad_q1 = self._minus_mean.get(q1.shape)
                if grad_q1 is None:
                    grad_q1 = self._minus_mean[q1.shape] = torch.full_like(q1, -1.0 / q1.shape[1])
                _, _, grad_a = backprop.critic_backward(self._critic_q1, q1_inputs, grad_q1,
                                                        need_weights=False, need_action=True)
                self.actor_opt.step(backprop.actor_backward(self._actor, cache, grad_a))
                self.actor_updates += 1
                _soft_update(*self._all_targets, self.cfg.tau)  # critic and actor targets
            else:
                _soft_update(*self._critic_targets, self.cfg.tau)

    # --- checkpointing -------------------------------------------------------------------------
    def state_dict(self) -> dict:
        return {
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "actor_target": self.actor_target.state_dict(),
            "critic_target": self.critic_target.state_dict(),
            "actor_opt": self.actor_opt.state_dict(),
            "critic_opt": self.critic_opt.state_dict(),
            "noise_gen": self.noise_gen.get_state(),
            "critic_updates": self.critic_updates,
            "actor_updates": self.actor_updates,
        }

    def load_state_dict(self, s: dict) -> None:
        self.actor.load_state_dict(s["actor"])
        self.critic.load_state_dict(s["critic"])
        self.actor_target.load_state_dict(s["actor_target"])
        self.critic_target.load_state_dict(s["critic_target"])
        self.actor_opt.load_state_dict(s["actor_opt"])
        self.critic_opt.load_state_dict(s["critic_opt"])
        self.noise_gen.set_state(s["noise_gen"])
        self.critic_updates = int(s["critic_updates"])
        self.actor_updates = int(s["actor_updates"])
