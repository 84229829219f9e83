"""The actor and the critic: 256-256 ReLU MLPs, tanh on the actor's output.

One `Critic` module holds every Q head (two for clipped double Q, one otherwise) as stacked weight
tensors, so both heads run as one batched matrix product instead of two small ones.
"""

from __future__ import annotations

import math

import torch
from torch import nn


class Actor(nn.Module):
    """pi(s) = max_action * tanh(MLP(s))."""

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

    def __init__(self, obs_dim: int, act_dim: int, hidden: tuple[int, ...] = (256, 256),
                 n_heads: int = 2, action_layer: int = 0):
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
