"""The actor and the critic: 256-256 ReLU MLPs, tanh on the actor's output.

One `Critic` module holds every Q head (two for clipped double Q, one otherwise) as stacked weight
tensors, so both heads run as one batched matrix product instead of two small ones.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from td3core.optim import FusedAdam


class Actor(nn.Module):
    """pi(s) = max_action * tanh(MLP(s)); `forward` is the reference form of the actor's forward pass.

    Two faster forms, batched over a group's members, are checked against it: `backprop.forward`
    (the update's, and the policy of evaluation on CUDA and of value measurement;
    tests/test_backprop.py::test_actor_backward_matches_autograd) and `TD3Agent.act`'s numpy products
    (acting and evaluating on the CPU; tests/test_agent.py::test_act_equals_each_members_actor_forward).
    """

    def __init__(self, obs_dim: int, act_dim: int, hidden: tuple[int, ...] = (256, 256), max_action: float = 1.0):
        super().__init__()
        layers: list[nn.Module] = []
        width = obs_dim
        for h in hidden:
            layers += [nn.Linear(width, h), nn.ReLU()]
            width = h
        layers.append(nn.Linear(width, act_dim))
        self.net = nn.Sequential(*layers)
        self.max_action = max_action

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.max_action * torch.tanh(self.net(obs))


class Critic(nn.Module):
    """n_heads independent Q(s, a) MLPs evaluated together.

    Layer l of head i has weight `weights[l][i]` (in x out) and bias `biases[l][i]` (1 x out).
    The action joins the input of hidden layer `action_layer` (0: with the state, as in TD3;
    1: after the first layer, as in DDPG). Initialisation matches `nn.Linear`'s defaults.
    """

    def __init__(
        self, obs_dim: int, act_dim: int, hidden: tuple[int, ...] = (256, 256), n_heads: int = 2, action_layer: int = 0
    ):
        super().__init__()
        self.obs_dim, self.act_dim = obs_dim, act_dim
        self.n_heads = n_heads
        self.action_layer = action_layer
        sizes_in, width = [], obs_dim
        for i, h in enumerate(hidden):
            sizes_in.append(width + (act_dim if i == action_layer else 0))
            width = h
        sizes_in.append(width)
        sizes_out = list(hidden) + [1]
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for fan_in, fan_out in zip(sizes_in, sizes_out):
            bound = 1.0 / math.sqrt(fan_in)
            self.weights.append(nn.Parameter(torch.empty(n_heads, fan_in, fan_out).uniform_(-bound, bound)))
            self.biases.append(nn.Parameter(torch.empty(n_heads, 1, fan_out).uniform_(-bound, bound)))

    def forward(self, obs: torch.Tensor, action: torch.Tensor, heads: slice = slice(None)) -> torch.Tensor:
        """Q values of the selected heads, shape (heads, batch, 1)."""
        x = obs
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            w, b = w[heads], b[heads]
            if i == self.action_layer:
                a = action if x.dim() == 2 else action.expand(x.shape[0], *action.shape)
                x = torch.cat([x, a], dim=-1)
            x = torch.baddbmm(b, x.expand(w.shape[0], *x.shape) if x.dim() == 2 else x, w)
            if i < last:
                x = torch.relu(x)
        return x

    def q1(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """The first head alone (the actor maximises Q1, as in the paper), shape (batch, 1)."""
        return self.forward(obs, action, heads=slice(0, 1))[0]


# --- K members stacked: the form the update trains --------------------------------------------
# A group of runs that differ only in seed trains every member's network as one tensor per layer
# with a leading member dimension, so one batched product serves all members. The modules above
# stay the per-member form: initialisation, the files a run writes (actor.pt, critic.pt) and the
# reference the tests compare the batched passes against.


# Elementwise kernels (fused Adam, lerp) run a tensor's elements through a vector loop and its last
# numel % width through a scalar one, and the two round some results differently (fused Adam:
# 4 in 2000 elements). Which elements fall in the tail depends on how many members a tensor holds,
# so a member's numbers would depend on its group. Every stacked parameter therefore lives in a
# zero-padded storage of a multiple of PAD elements, and Adam and the soft updates run over the
# whole padded storage (`flat`): no element is ever in a tail.
PAD = 64


def padded(t: torch.Tensor) -> torch.Tensor:
    """A contiguous copy of t in a zero-padded storage of a multiple of PAD elements."""
    n = t.numel()
    storage = torch.zeros(-(-n // PAD) * PAD, dtype=t.dtype, device=t.device)
    storage[:n] = t.reshape(-1)
    return storage[:n].view(t.shape)


def flat(t: torch.Tensor) -> torch.Tensor:
    """The whole padded storage of a tensor made by `padded`, as one 1-D tensor."""
    return torch.empty(0, dtype=t.dtype, device=t.device).set_(t.untyped_storage())


def soft_update(targets: list[torch.Tensor], sources: list[torch.Tensor], tau: float) -> None:
    """theta' <- tau * theta + (1 - tau) * theta'; tau = 1 copies exactly (no target network)."""
    if tau == 1.0:
        torch._foreach_copy_(targets, sources)
    else:
        torch._foreach_lerp_(targets, sources, tau)


def param_order(weights: list, biases: list) -> list:
    """The one order of a network's parameters, and of the gradients `backprop` returns for them
    (actor and critic alike): every layer's weight, then every layer's bias."""
    return [*weights, *biases]


class StackedParams:
    """One network's parameters, every member stacked: the one owner of their storage.

    It holds the fp32 masters, each in a zero-padded storage (`padded`), the low-precision copies
    that the products read, and the ways the masters change: an Adam step, a soft update towards
    another network, a load. Each change refreshes the copies itself, so none can go stale.
    """

    def __init__(self, tensors: list[torch.Tensor]):
        self.masters = [padded(t) for t in tensors]
        self._flats = [flat(t) for t in self.masters]  # what Adam and the soft updates run over
        self._copies: list[tuple[torch.Tensor, torch.Tensor]] = []  # (copy, its master)
        self.optimizer: FusedAdam | None = None

    def low_precision(self, master: torch.Tensor, dtype: torch.dtype) -> torch.Tensor:
        """A copy of `master` (one of `masters`) in `dtype`, kept equal to it after every change."""
        copy = master.to(dtype)
        self._copies.append((copy, master))
        return copy

    def _refresh(self) -> None:
        for copy, master in self._copies:
            copy.copy_(master)

    def optimize(self, lr: float, weight_decay: float = 0.0) -> None:
        self.optimizer = FusedAdam(self._flats, lr, weight_decay)

    def step(self, grads: list[torch.Tensor]) -> None:
        """One Adam step with the gradients of `masters`, in their order."""
        self.optimizer.step(grads)
        self._refresh()

    def track(self, source: StackedParams, tau: float) -> None:
        """The target network's update: theta' <- tau * theta + (1 - tau) * theta'."""
        soft_update(self._flats, source._flats, tau)
        self._refresh()

    def load(self, tensors: list[torch.Tensor]) -> None:
        """In place (every view and the optimiser's aliases see the loaded values)."""
        with torch.no_grad():
            for m, t in zip(self.masters, tensors):
                m.copy_(t)
        self._refresh()

    def loaded(self) -> None:
        """After writing into `masters` directly (a member's state dict)."""
        self._refresh()


class StackedActor:
    """K actors. Layer l: weight `weights[l]` (K, in, out) (nn.Linear's, transposed), bias `biases[l]` (K, 1, out)."""

    def __init__(self, actors: list[Actor]):
        layers = [[m for m in a.net if isinstance(m, nn.Linear)] for a in actors]
        weights = [torch.stack([ls[i].weight.detach().t() for ls in layers]) for i in range(len(layers[0]))]
        biases = [torch.stack([ls[i].bias.detach()[None] for ls in layers]) for i in range(len(layers[0]))]
        self.params = StackedParams(param_order(weights, biases))
        n = len(weights)
        self.weights, self.biases = self.params.masters[:n], self.params.masters[n:]
        self.max_action = actors[0].max_action
        self.members = len(actors)
        # The Actor's own names of its Linear layers ("net.0", "net.2", ...): a member's state dict
        # (actor.pt) is the Actor's, whatever layout its nn.Sequential has.
        self.linear_names = [n for n, m in actors[0].named_modules() if isinstance(m, nn.Linear)]

    def member_state_dict(self, k: int) -> dict[str, torch.Tensor]:
        """Member k as an `Actor` state dict (the format of actor.pt)."""
        out = {}
        for name, w, b in zip(self.linear_names, self.weights, self.biases):
            out[f"{name}.weight"] = w[k].t().contiguous()
            out[f"{name}.bias"] = b[k, 0].clone()
        return out

    def load_member_state_dict(self, k: int, state: dict[str, torch.Tensor]) -> None:
        with torch.no_grad():
            for name, w, b in zip(self.linear_names, self.weights, self.biases):
                w[k].copy_(state[f"{name}.weight"].t())
                b[k, 0].copy_(state[f"{name}.bias"])
        self.params.loaded()


class StackedCritic:
    """K critics of H heads. Layer l: weight `weights[l]` (H, K, in, out), bias `biases[l]` (H, K, 1, out).

    Head-major, so that the first head of every member (the actor's Q1) is one contiguous block and
    `weights[l].view(H * K, in, out)` feeds one batched product for every head of every member.
    """

    def __init__(self, critics: list[Critic]):
        c0 = critics[0]
        self.heads, self.members = c0.n_heads, len(critics)
        self.action_layer, self.act_dim = c0.action_layer, c0.act_dim
        weights = [torch.stack([c.weights[i].detach() for c in critics], dim=1) for i in range(len(c0.weights))]
        biases = [torch.stack([c.biases[i].detach() for c in critics], dim=1) for i in range(len(c0.biases))]
        self.params = StackedParams(param_order(weights, biases))
        n = len(weights)
        self.weights, self.biases = self.params.masters[:n], self.params.masters[n:]

    def member_state_dict(self, k: int) -> dict[str, torch.Tensor]:
        """Member k as a `Critic` state dict (the format of critic.pt)."""
        out = {f"weights.{i}": w[:, k].clone() for i, w in enumerate(self.weights)}
        out.update({f"biases.{i}": b[:, k].clone() for i, b in enumerate(self.biases)})
        return out

    def load_member_state_dict(self, k: int, state: dict[str, torch.Tensor]) -> None:
        with torch.no_grad():
            for i, (w, b) in enumerate(zip(self.weights, self.biases)):
                w[:, k].copy_(state[f"weights.{i}"])
                b[:, k].copy_(state[f"biases.{i}"])
        self.params.loaded()


def stacked_state(net: StackedActor | StackedCritic) -> dict[str, list[torch.Tensor]]:
    """Every member's tensors (for group checkpoints)."""
    return {"weights": net.weights, "biases": net.biases}


def load_stacked_state(net: StackedActor | StackedCritic, state: dict[str, list[torch.Tensor]]) -> None:
    """In place, so that every alias of the tensors (optimiser, views, copies) sees the loaded values."""
    net.params.load(param_order(state["weights"], state["biases"]))
