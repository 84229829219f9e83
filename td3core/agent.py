"""The TD3 update, with its three components as three visible switches.

    y = r + gamma * not_done * [min_i | Q_1] Q'_i(s', a~)       clipped double Q (or a single critic)
    a~ = clip(pi'(s') + clip(N(0, sigma), -c, c), -max, max)     target policy smoothing (or pi'(s'))
    every d critic updates: actor step on -Q_1(s, pi(s)), then  policy delay d
    theta' <- tau theta + (1 - tau) theta'  for critic and actor targets

One agent holds K members (runs that differ only in seed): every tensor has a leading member
dimension and one batched product serves all members. Members never mix: every operation is
either per member (the products) or elementwise (Adam, the soft updates, the losses), and each
member draws its own target smoothing noise. A single run is the group of one.
"""

from __future__ import annotations

import numpy as np
import torch

from td3core import backprop
from td3core.buffer import Batch
from td3core.config import TD3Config
from td3core.networks import (
    Actor,
    Critic,
    StackedActor,
    StackedCritic,
    load_stacked_state,
    param_order,
    stacked_state,
)


def member_networks(cfg: TD3Config, seed: int, obs_dim: int, act_dim: int, max_action: float):
    """A member's initial actor and critic, drawn from its own seed alone (whatever group it is in)."""
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        actor = Actor(obs_dim, act_dim, cfg.hidden, max_action)
        critic = Critic(obs_dim, act_dim, cfg.hidden, 2 if cfg.clipped_double_q else 1, cfg.critic_action_layer)
    return actor, critic


class TD3Agent:
    """Actors, critics, their targets and optimisers of K members; `update` is one critic step of each."""

    def __init__(
        self,
        cfg: TD3Config,
        seeds: list[int],
        obs_dim: int,
        act_dim: int,
        max_action: float,
        device: torch.device | str = "cpu",
        fixed_actor: bool = False,
    ):
        if cfg.precision == "auto":  # config.PRECISIONS' one name that is not a path
            raise ValueError(f"precision: {cfg.precision!r} must be resolved first (resume.resolve_precision)")
        self.cfg = cfg
        self.seeds = list(seeds)
        self.members = len(self.seeds)
        self.device = torch.device(device)
        self.obs_dim, self.act_dim, self.max_action = obs_dim, act_dim, max_action
        # Fixed-policy mode (the target-network experiment): the actor is never trained.
        self.fixed_actor = fixed_actor
        nets = [member_networks(cfg, s, obs_dim, act_dim, max_action) for s in self.seeds]
        actors = [a.to(self.device) for a, _ in nets]
        critics = [c.to(self.device) for _, c in nets]
        self.actor, self.actor_target = StackedActor(actors), StackedActor(actors)
        self.critic, self.critic_target = StackedCritic(critics), StackedCritic(critics)
        self.heads = self.critic.heads
        self.actor.params.optimize(cfg.actor_lr)
        self.critic.params.optimize(cfg.critic_lr, cfg.critic_weight_decay)
        # backprop.Layers: batched views of the networks' layers (and their bf16 copies) that the
        # update reuses every step; self.actor and self.critic own the parameters they view.
        p = cfg.precision
        self._critic_layers = backprop.critic_layers(self.critic, p)
        self._critic_q1_layers = backprop.first_head(self._critic_layers, self.members)
        self._critic_target_layers = backprop.critic_layers(self.critic_target, p)
        self._actor_layers = backprop.actor_layers(self.actor, p)
        self._actor_target_layers = backprop.actor_layers(self.actor_target, p)
        # Fp32 views for measurement (value estimates), whatever the training precision.
        self.critic_fp32 = backprop.critic_layers(self.critic)
        self.actor_fp32 = backprop.actor_layers(self.actor)
        if self.device.type == "cpu":
            self._actor_np = [(w.numpy(), b.numpy()) for w, b in zip(self.actor.weights, self.actor.biases)]
        self.noise_gens = [torch.Generator(device=self.device).manual_seed(s) for s in self.seeds]
        self.critic_updates = 0
        self.actor_updates = 0
        self._last_q = torch.zeros(self.heads * self.members, 1, 1, device=self.device)  # divergence check
        self._minus_mean: dict[tuple, torch.Tensor] = {}  # d(-mean Q1)/dQ1, one constant per batch shape

    def last_q_abs_max(self) -> np.ndarray:
        """Per member, the largest |Q| of the latest batch; computed on demand (no sync in the hot loop)."""
        q = self._last_q.reshape(self.heads, self.members, -1)
        return q.abs().amax(dim=(0, 2)).cpu().numpy()

    @torch.no_grad()
    def act(self, obs: np.ndarray) -> np.ndarray:
        """pi(s) of every member for one observation each: obs (K, obs_dim) -> actions (K, act_dim).

        A faster form of `networks.Actor.forward`, the reference it is checked against
        (tests/test_agent.py::test_act_equals_each_members_actor_forward).
        """
        if self.device.type != "cpu":
            o = torch.as_tensor(obs, dtype=torch.float32, device=self.device)[:, None]
            return backprop.forward(self.actor_fp32, o)[0][:, 0].cpu().numpy().astype(np.float64)
        # On the CPU, numpy matrix-vector products on views of the actor's weights take a fraction of
        # the time of a chain of torch calls (always fp32).
        x = np.asarray(obs, dtype=np.float32)[:, None, :]
        last = len(self._actor_np) - 1
        for i, (w, b) in enumerate(self._actor_np):
            x = np.matmul(x, w) + b
            if i < last:
                np.maximum(x, 0.0, out=x)
        return np.tanh(x[:, 0]).astype(np.float64) * self.max_action

    def _smoothing_noise(self, shape) -> torch.Tensor:
        noise = torch.empty(shape, device=self.device)
        for k, gen in enumerate(self.noise_gens):  # each member's own stream
            torch.randn(shape[1:], generator=gen, device=self.device, out=noise[k])
        return noise

    @torch.inference_mode()
    def target_action(self, next_obs: torch.Tensor) -> torch.Tensor:
        a, _ = backprop.forward(self._actor_target_layers, next_obs)
        if self.cfg.target_policy_smoothing:
            c, m = self.cfg.noise_clip * self.max_action, self.max_action
            noise = self._smoothing_noise(a.shape)
            a = a.add_(noise.mul_(self.cfg.policy_noise * m).clamp_(-c, c)).clamp_(-m, m)
        return a

    def _heads(self, q: torch.Tensor) -> torch.Tensor:
        """(H * K, B, 1) -> (H, K, B, 1)."""
        return q.view(self.heads, self.members, *q.shape[1:])

    @torch.inference_mode()
    def bellman_target(self, b: Batch) -> torch.Tensor:
        q_next, _ = backprop.forward(self._critic_target_layers, b.next_obs, self.target_action(b.next_obs))
        q_next = self._heads(q_next)
        q_next = q_next.amin(dim=0) if self.cfg.clipped_double_q else q_next[0]  # (K, B, 1)
        # not_done is 0 only at true terminations: a time-limit truncation still bootstraps.
        return torch.addcmul(b.reward, b.not_done, q_next, value=self.cfg.discount)

    @torch.inference_mode()
    def update(self, b: Batch) -> None:
        """One critic step of every member; every d-th call also an actor step and the target updates.

        Gradients come from the closed-form backward passes in `backprop` (same function as
        autograd on the modules, checked in the tests, without building a graph per step).
        """
        y = self.bellman_target(b)
        self.critic.params.step(self.critic_loss_gradient(b, y))
        self.critic_updates += 1
        if self.critic_updates % self.cfg.policy_delay == 0:  # policy delay d
            if not self.fixed_actor:
                self.actor.params.step(self.actor_loss_gradient(b))
                self.actor_updates += 1
                self.actor_target.params.track(self.actor.params, self.cfg.tau)
            self.critic_target.params.track(self.critic.params, self.cfg.tau)

    def critic_loss_gradient(self, b: Batch, y: torch.Tensor) -> list[torch.Tensor]:
        """d/d(critic) of the sum over heads of each head's mean squared error to y (every critic
        regresses to y), in networks.param_order."""
        q, inputs = backprop.forward(self._critic_layers, b.obs, b.action)
        self._last_q = q
        grad_q = torch.sub(self._heads(q), y).mul_(2.0 / q.shape[1]).view(q.shape)
        w_grads, b_grads, _ = backprop.critic_backward(self._critic_layers, inputs, grad_q)
        return param_order(w_grads, b_grads)

    def actor_loss_gradient(self, b: Batch) -> list[torch.Tensor]:
        """The deterministic policy gradient through the first head: d/d(actor) of -mean Q1(s, pi(s))."""
        a, cache = backprop.forward(self._actor_layers, b.obs)
        q1, q1_inputs = backprop.forward(self._critic_q1_layers, b.obs, a)
        grad_q1 = self._minus_mean.get(q1.shape)
        if grad_q1 is None:
            grad_q1 = self._minus_mean[q1.shape] = torch.full_like(q1, -1.0 / q1.shape[1])
        _, _, grad_a = backprop.critic_backward(
            self._critic_q1_layers, q1_inputs, grad_q1, need_weights=False, need_action=True
        )
        return backprop.actor_backward(self._actor_layers, cache, grad_a)

    # --- members as single runs ------------------------------------------------------------------
    def member_actor(self, k: int) -> Actor:
        """Member k's actor as an ordinary module (what actor.pt holds)."""
        return self._module(Actor, self.actor, k)

    def member_critic(self, k: int) -> Critic:
        return self._module(Critic, self.critic, k)

    def member_actor_target(self, k: int) -> Actor:
        return self._module(Actor, self.actor_target, k)

    def member_critic_target(self, k: int) -> Critic:
        return self._module(Critic, self.critic_target, k)

    def _module(self, cls, stacked, k: int):
        actor, critic = member_networks(self.cfg, self.seeds[k], self.obs_dim, self.act_dim, self.max_action)
        net = actor if cls is Actor else critic
        net.load_state_dict(stacked.member_state_dict(k))
        return net.to(self.device)

    def load_fixed_actor(self, k: int, state: dict) -> None:
        """Fixed-policy mode: member k's actor (and its target) become `state` (an actor.pt)."""
        self.actor.load_member_state_dict(k, state)
        self.actor_target.load_member_state_dict(k, state)

    # --- checkpointing -------------------------------------------------------------------------
    def state_dict(self) -> dict:
        return {
            "actor": stacked_state(self.actor),
            "critic": stacked_state(self.critic),
            "actor_target": stacked_state(self.actor_target),
            "critic_target": stacked_state(self.critic_target),
            "actor_opt": self.actor.params.optimizer.state_dict(),
            "critic_opt": self.critic.params.optimizer.state_dict(),
            "noise_gens": [g.get_state() for g in self.noise_gens],
            "critic_updates": self.critic_updates,
            "actor_updates": self.actor_updates,
        }

    def load_state_dict(self, s: dict) -> None:
        for name in ("actor", "critic", "actor_target", "critic_target"):
            load_stacked_state(getattr(self, name), s[name])
        self.actor.params.optimizer.load_state_dict(s["actor_opt"])
        self.critic.params.optimizer.load_state_dict(s["critic_opt"])
        for g, state in zip(self.noise_gens, s["noise_gens"]):
            g.set_state(state)
        self.critic_updates = int(s["critic_updates"])
        self.actor_updates = int(s["actor_updates"])
