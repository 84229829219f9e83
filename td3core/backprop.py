"""Hand-written forward and backward passes of the update, batched over members (and critic heads).

The update needs three gradients: the critics' weights under the squared TD error, the first
critic head with respect to its action input, and the actor's weights given dQ1/da. Autograd
builds a graph and allocates a tensor per node on every step; these closed forms do the same
matrix products directly, each one `bmm` over every member (and head) of a group. They compute
the same function as autograd on the per-member modules (tests/test_backprop.py).

Shapes: a network's layer is a batch of G matrices, G = K members for the actor, H * K (heads
major) for the critic. Activations are (G, B, width).

Precision: with bf16, the wide hidden products (both sides >= WIDE) take bf16 operands: copies of
the fp32 weights that their owner (`networks.StackedParams`) refreshes after every change. The thin
first and last layers, the Q values, the losses and every optimiser state stay fp32.
"""

from __future__ import annotations

from typing import NamedTuple

import torch

from td3core.networks import StackedActor, StackedCritic, StackedParams, param_order

# Layers at least this wide on both sides are "hidden" layers: the bf16 option runs their products
# in bf16. The thin first and last layers (12 -> 256, 256 -> 1) are memory-bound and stay fp32.
WIDE = 64


class Layers(NamedTuple):
    """One network's layers as batched matrices (aliases: they follow in-place optimiser steps)."""

    weights: list[torch.Tensor]  # (G, in, out) fp32 views of the parameters
    biases: list[torch.Tensor]  # (G, 1, out)
    mm_weights: list[torch.Tensor]  # what the products take: the fp32 view, or its bf16 copy
    mm_biases: list[torch.Tensor]
    groups: int  # G
    heads: int  # critic heads (1 for the actor); G = heads * members
    action_layer: int  # the layer whose input gets the action (critic), -1 for the actor
    act_dim: int
    max_action: float


def _layers(net: StackedActor | StackedCritic, shape, heads, action_layer, act_dim, max_action, precision) -> Layers:
    """Views of `net`'s weights and biases as `shape(tensor)`, and what each product reads: the fp32
    view, or for a wide layer in bf16 a bf16 copy that the parameters' owner keeps equal to it."""
    owner: StackedParams = net.params
    views, operands = ([], []), ([], [])
    for w, b in zip(net.weights, net.biases):
        low = precision == "bf16" and min(w.shape[-2:]) >= WIDE
        for i, t in enumerate((w, b)):
            views[i].append(t.view(shape(t)))
            operands[i].append((owner.low_precision(t, torch.bfloat16) if low else t).view(shape(t)))
    groups = views[0][0].shape[0]
    return Layers(*views, *operands, groups, heads, action_layer, act_dim, max_action)


def critic_layers(c: StackedCritic, precision: str = "fp32") -> Layers:
    """The critic's layers over every head of every member."""
    shape = lambda t: (c.heads * c.members, *t.shape[2:])  # noqa: E731 - (H, K, ...) -> (H * K, ...)
    return _layers(c, shape, c.heads, c.action_layer, c.act_dim, 1.0, precision)


def first_head(layers: Layers, members: int) -> Layers:
    """The first head of every member (the actor's Q1): views of `layers` (heads major), bf16 copies included."""
    cut = lambda ts: [t[:members] for t in ts]  # noqa: E731
    return Layers(
        cut(layers.weights),
        cut(layers.biases),
        cut(layers.mm_weights),
        cut(layers.mm_biases),
        members,
        1,
        layers.action_layer,
        layers.act_dim,
        layers.max_action,
    )


def actor_layers(a: StackedActor, precision: str = "fp32") -> Layers:
    return _layers(a, lambda t: t.shape, 1, -1, 0, a.max_action, precision)


def _per_group(x: torch.Tensor, heads: int) -> torch.Tensor:
    """(K, B, n) shared by the heads -> (H * K, B, n); a view when there is one head."""
    if heads == 1:
        return x
    return x.expand(heads, *x.shape).reshape(heads * x.shape[0], *x.shape[1:])


def _linear(layers: Layers, i: int, x: torch.Tensor) -> torch.Tensor:
    """x @ W_i + b_i for every group, in layer i's precision."""
    w, b = layers.mm_weights[i], layers.mm_biases[i]
    if w.shape[-1] == 1:
        # Q: a dot product per row, in fp32 whatever x's precision (~5x faster than a one-column bmm).
        return torch.mul(x, w.transpose(1, 2)).sum(dim=-1, keepdim=True).add_(b)
    if w.shape[-1] < WIDE:
        # A thin output (Q, or the action): computed transposed, (G, out, in) @ (G, in, B), which
        # runs ~4x faster than (G, B, in) @ (G, in, out) with out = 1 or 2.
        return torch.baddbmm(b.transpose(1, 2), w.transpose(1, 2), x.transpose(1, 2)).transpose(1, 2)
    return torch.baddbmm(b, x, w)


def forward(layers: Layers, x: torch.Tensor, action: torch.Tensor | None = None):
    """Output (G, B, out) of the network, with each layer's input kept for the backward pass.

    Critic: x = obs (K, B, obs_dim), action (K, B, act_dim); output Q (H * K, B, 1).
    Actor: x = obs (K, B, obs_dim); output max_action * tanh(...) (K, B, act_dim).
    The modules' `forward` (networks.Actor, networks.Critic) is the reference this is checked against
    (tests/test_backprop.py).
    """
    inputs = []
    last = len(layers.weights) - 1
    for i in range(last + 1):
        if i == layers.action_layer:
            if x.shape[0] != action.shape[0]:
                action = _per_group(action, layers.heads)
            x = torch.cat((x, action), dim=-1)
        if x.shape[0] != layers.groups:
            x = _per_group(x, layers.heads)
        if layers.mm_weights[i].shape[-1] > 1:  # the one-column layer takes x as it is
            x = x.to(layers.mm_weights[i].dtype)
        inputs.append(x)
        x = _linear(layers, i, x)
        if i < last:
            x.relu_()
    if layers.action_layer >= 0:
        return x, inputs
    t = x.tanh_()
    return (t * layers.max_action if layers.max_action != 1.0 else t), (inputs, t)


def _backward(layers: Layers, inputs, g: torch.Tensor, need_weights: bool, need_action: bool):
    """Walk back from dLoss/d(output) g: weight and bias grads per layer (fp32) and dLoss/da.

    ReLU's derivative is read off the stored layer inputs (a ReLU output is > 0 exactly where its
    derivative is 1). Without weight grads the walk stops at the action's layer.
    """
    w_grads, b_grads, grad_action = [], [], None
    for i in range(len(layers.weights) - 1, -1, -1):
        x, w = inputs[i], layers.mm_weights[i]
        if w.shape[-1] > 1:
            g = g.to(x.dtype)  # the precision of layer i's product (Q's layer has none: fp32)
        if need_weights:
            if w.shape[-1] == 1:
                # Q's weights: a weighted sum of the inputs over the batch, elementwise in fp32. As a
                # product it has a unit dimension, which MKL computes with another kernel for a batch
                # of one (sgemm) than for G >= 2 (sgemm_batch), rounding differently: a member's
                # numbers would depend on whether it trains alone.
                w_grads.append(torch.mul(x, g).sum(dim=1)[..., None])
            elif w.shape[-1] < WIDE:  # thin output: (G, out, B) @ (G, B, in), transposed back
                w_grads.append(torch.bmm(g.transpose(1, 2), x).transpose(1, 2).float().contiguous())
            else:
                w_grads.append(torch.bmm(x.transpose(1, 2), g).float())
            b_grads.append(g.sum(dim=1, keepdim=True, dtype=torch.float32))
        if i == 0 and not (need_action and layers.action_layer == 0):
            break
        # dLoss/d(input of layer i); a one-wide output makes it an outer product.
        gx = (g * w.transpose(1, 2)).to(x.dtype) if w.shape[-1] == 1 else torch.bmm(g, w.transpose(1, 2))
        if i == layers.action_layer:
            if need_action:
                grad_action = gx[..., -layers.act_dim :]
            if i == 0 or not need_weights:
                break
            gx, x = gx[..., : -layers.act_dim], x[..., : -layers.act_dim]
        # Through the ReLU that produced layer i's input (one fused kernel, ~8x a mask multiply).
        g = torch.ops.aten.threshold_backward(gx, x, 0)
    return w_grads[::-1], b_grads[::-1], grad_action


def critic_backward(layers: Layers, inputs, grad_q: torch.Tensor, need_weights: bool = True, need_action: bool = False):
    """Gradients given dLoss/dQ (H * K, B, 1): weight and bias grads per layer, and dLoss/da (K, B, act)
    summed over the heads."""
    w_grads, b_grads, ga = _backward(layers, inputs, grad_q, need_weights, need_action)
    if ga is not None:
        ga = ga.float()
        ga = ga.view(layers.heads, -1, *ga.shape[1:]).sum(dim=0) if layers.heads > 1 else ga
    return w_grads, b_grads, ga


def actor_backward(layers: Layers, cache, grad_action: torch.Tensor) -> list[torch.Tensor]:
    """The actor's gradients given dLoss/da, in networks.param_order (every weight, then every bias)."""
    inputs, t = cache
    g = grad_action * (1 - t * t)  # d tanh = 1 - tanh^2
    if layers.max_action != 1.0:
        g.mul_(layers.max_action)
    w_grads, b_grads, _ = _backward(layers, inputs, g, True, False)
    return param_order(w_grads, b_grads)
