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


class Batch(NamedTuple):
    obs: torch.Tensor
    action: torch.Tensor
    reward: torch.Tensor
    next_obs: torch.Tensor
    not_done: torch.Tensor


def soft_update(target: torch.nn.Module, source: torch.nn.Module, tau: float) -> None:
    """theta' <- tau * theta + (1 - tau) * theta'; tau = 1 copies exactly (no target network)."""
    t_params = [p.data for p in target.parameters()]
    s_params = [p.data for p in source.parameters()]
    if tau == 1.0:
        torch._foreach_copy_(t_params, s_params)
    else:
        torch._foreach_lerp_(t_params, s_params, tau)


def _set_grads(params: list[torch.nn.Parameter], grads: list[torch.Tensor]) -> None:
    for p, g in zip(params, grads):
        p.grad = g


def _adam(params, lr: float, weight_decay: float) -> torch.optim.Adam:
    # The fused kernel updates every tensor in one pass: ~10% of a step on CPU (same arithmetic).
    return torch.optim.Adam(params, lr=lr, weight_decay=weight_decay, fused=True)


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
        self.actor_opt = _adam(self.actor_params, cfg.actor_lr, 0.0)
        self.critic_opt = _adam(self.critic_params, cfg.critic_lr, cfg.critic_weight_decay)
        self.noise_gen = torch.Generator(device=self.device).manual_seed(cfg.seed)
        self.critic_updates = 0
        self.actor_updates = 0
        # Largest |Q| of the latest batch, kept as a tensor so the hot loop never syncs on it.
        self.last_q_abs_max = torch.zeros((), device=self.device)

    @torch.no_grad()
    def act(self, obs: np.ndarray) -> np.ndarray:
        """Deterministic action pi(s) for one observation."""
        o = torch.as_tensor(obs, dtype=torch.float32, device=self.device).unsqueeze(0)
        return self.actor(o)[0].cpu().numpy().astype(np.float64)

    @torch.no_grad()
    def target_action(self, next_obs: torch.Tensor) -> torch.Tensor:
        a = self.actor_target(next_obs)
        if self.cfg.target_policy_smoothing:
            noise = torch.randn(a.shape, generator=self.noise_gen, device=self.device)
            noise = (noise * self.cfg.policy_noise * self.max_action).clamp(
                -self.cfg.noise_clip * self.max_action, self.cfg.noise_clip * self.max_action)
            a = (a + noise).clamp(-self.max_action, self.max_action)
        return a

    @torch.no_grad()
    def bellman_target(self, b: Batch) -> torch.Tensor:
        q_next = self.critic_target(b.next_obs, self.target_action(b.next_obs))  # (heads, B, 1)
        q_next = q_next.min(dim=0).values if self.cfg.clipped_double_q else q_next[0]
        # not_done is 0 only at true terminations: a time-limit truncation still bootstraps.
        return b.reward + b.not_done * self.cfg.discount * q_next

    @torch.no_grad()
    def update(self, b: Batch) -> None:
        """One critic step; every d-th call also an actor step and the target updates.

        Gradients come from the closed-form backward passes in `backprop` (same function as
        autograd on the modules, checked in the tests, without building a graph per step).
        """
        y = self.bellman_target(b)
        q, inputs = backprop.critic_forward(self.critic, b.obs, b.action)
        # Loss = sum over heads of each head's mean squared error to y (every critic regresses to y).
        grad_q = (q - y).mul_(2.0 / q.shape[1])
        w_grads, b_grads, _ = backprop.critic_backward(self.critic, inputs, grad_q)
        _set_grads(self.critic_params, [*w_grads, *b_grads])
        self.critic_opt.step()
        self.critic_updates += 1
        self.last_q_abs_max = q.abs().max()

        if self.critic_updates % self.cfg.policy_delay == 0:
            if not self.fixed_actor:
                # Deterministic policy gradient through the first head: loss = -mean Q1(s, pi(s)).
                a, cache = backprop.actor_forward(self.actor, b.obs)
                q1, q1_inputs = backprop.critic_forward(self.critic, b.obs, a, heads=slice(0, 1))
                grad_q1 = torch.full_like(q1, -1.0 / q1.shape[1])
                _, _, grad_a = backprop.critic_backward(self.critic, q1_inputs, grad_q1, heads=slice(0, 1),
                                                        need_weights=False, need_action=True)
                _set_grads(self.actor_params, backprop.actor_backward(self.actor, cache, grad_a))
                self.actor_opt.step()
                self.actor_updates += 1
                soft_update(self.actor_target, self.actor, self.cfg.tau)
            soft_update(self.critic_target, self.critic, self.cfg.tau)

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
