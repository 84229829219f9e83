"""Hand-written backward passes for the two MLPs of the update (a speed path, checked against autograd).

The update needs three gradients: the critic's weights under the squared TD error, the first
critic head with respect to its action input, and the actor's weights given dQ1/da. Autograd
builds a graph and allocates a tensor per node on every step; these closed forms do the same
matrix products directly. They compute the same function as autograd (tests/test_backprop.py),
and the modules' ordinary `forward` stays the reference everywhere else.

On one CPU thread the update is a few dozen 256-wide matrix products plus Python and dispatch
overhead per torch call, so the passes below work on tensor lists gathered once (`CriticTensors`,
`ActorTensors`: detached aliases of the parameters, which see every in-place optimiser step), keep
the op count low and work in place where a buffer is dead.
"""

from __future__ import annotations

from typing import NamedTuple

import torch

from td3core.networks import Actor, Critic

_MATMUL = torch.backends.mkldnn.matmul
# Layers at least this wide on both sides are "hidden" layers: the bf16 option runs their products
# in bf16. The thin first and last layers (12 -> 256, 256 -> 1) stay fp32: they are memory-bound,
# and oneDNN's per-call cost makes them slower in bf16 than on MKL's fp32 path.
WIDE = 64


def _mm(bf16: bool, op, *args):
    """op(*args); with bf16, oneDNN computes its fp32 matrix products from bf16 inputs (fp32 accumulation)."""
    if not bf16:
        return op(*args)
    _MATMUL.fp32_precision = "bf16"
    try:
        return op(*args)
    finally:
        _MATMUL.fp32_precision = "none"


def _bf16_layers(precision: str, shapes) -> list[bool]:
    """Per layer: run its products in bf16 (bf16 requested and the layer is wide on both sides)."""
    return [precision == "bf16" and min(shape) >= WIDE for shape in shapes]


class CriticTensors(NamedTuple):
    """Aliases of some of a Critic's heads: weights[l] (heads, in, out), biases[l] (heads, 1, out)."""

    weights: list[torch.Tensor]
    biases: list[torch.Tensor]
    weights_t: list[torch.Tensor]  # weights[l].transpose(1, 2), for the input gradients
    action_layer: int
    act_dim: int
    bf16: list[bool]  # per layer: run its products in bf16


class ActorTensors(NamedTuple):
    """Aliases of an Actor's Linear layers: weights_t[l] (in, out), weights[l] (out, in), biases[l] (out)."""

    weights: list[torch.Tensor]
    weights_t: list[torch.Tensor]
    biases: list[torch.Tensor]
    max_action: float
    bf16: list[bool]


def critic_tensors(critic: Critic, heads: slice = slice(None), precision: str = "fp32") -> CriticTensors:
    ws = [w.detach()[heads] for w in critic.weights]
    return CriticTensors(ws, [b.detach()[heads] for b in critic.biases], [w.transpose(1, 2) for w in ws],
                         critic.action_layer, critic.act_dim, _bf16_layers(precision, [w.shape[1:] for w in ws]))


def actor_tensors(actor: Actor, precision: str = "fp32") -> ActorTensors:
    layers = [m for m in actor.net if isinstance(m, torch.nn.Linear)]
    ws = [lin.weight.detach() for lin in layers]
    return ActorTensors(ws, [w.t() for w in ws], [lin.bias.detach() for lin in layers], actor.max_action,
                        _bf16_layers(precision, [w.shape for w in ws]))


def critic_forward(c: CriticTensors, obs: torch.Tensor, action: torch.Tensor):
    """Q of the heads in `c` (heads, B, 1), with each layer's input kept for the backward pass."""
    inputs = []
    x = obs
    heads = c.weights[0].shape[0]
    last = len(c.weights) - 1
    for i, (w, b) in enumerate(zip(c.weights, c.biases)):
        if i == c.action_layer:
            x = torch.cat((x, action if x.dim() == 2 else action.expand(heads, *action.shape)), dim=-1)
        inputs.append(x)
        x = _mm(c.bf16[i], torch.baddbmm, b, x if x.dim() == 3 else x.expand(heads, *x.shape), w)
        if i < last:
            x.relu_()
    return x, inputs


def critic_backward(c: CriticTensors, inputs: list[torch.Tensor], grad_q: torch.Tensor,
                    need_weights: bool = True, need_action: bool = False):
    """Gradients given dLoss/dQ (heads, B, 1): weight and bias grads per layer, and dLoss/da.

    ReLU's derivative is read off the stored layer inputs (a ReLU output is > 0 exactly where its
    derivative is 1). dLoss/da is summed over the heads.
    """
    g = grad_q
    w_grads, b_grads, grad_action = [], [], None
    for i in range(len(c.weights) - 1, -1, -1):
        x = inputs[i]
        if need_weights:
            # (heads, in, out); layer 0's input is (B, in), shared by the heads.
            w_grads.append(_mm(c.bf16[i], torch.bmm, x.transpose(1, 2), g) if x.dim() == 3
                           else torch.matmul(x.t(), g))
            b_grads.append(g.sum(dim=1, keepdim=True))
        if i == 0 and not (need_action and c.action_layer == 0):
            break
        # dLoss/d(input of layer i); the last layer has one output, so this is an outer product.
        gx = g * c.weights_t[i] if g.shape[-1] == 1 else _mm(c.bf16[i], torch.bmm, g, c.weights_t[i])
        if i == c.action_layer:
            if need_action:
                grad_action = gx[..., -c.act_dim:].sum(dim=0)
            if i == 0:
                break
            gx, x = gx[..., :-c.act_dim], x[..., :-c.act_dim]
        # Through the ReLU that produced layer i's input (one fused kernel, ~8x a mask multiply).
        g = torch.ops.aten.threshold_backward(gx, x, 0)
    return w_grads[::-1], b_grads[::-1], grad_action


def actor_forward(a: ActorTensors, obs: torch.Tensor):
    """pi(s) with each Linear's input and the tanh output kept for the backward pass."""
    inputs = []
    x = obs
    last = len(a.weights) - 1
    for i, (wt, b) in enumerate(zip(a.weights_t, a.biases)):
        inputs.append(x)
        x = _mm(a.bf16[i], torch.addmm, b, x, wt)
        if i < last:
            x.relu_()
    t = x.tanh_()
    return (t * a.max_action if a.max_action != 1.0 else t), (inputs, t)


def actor_backward(a: ActorTensors, cache, grad_action: torch.Tensor):
    """Weight and bias grads of the actor's Linear layers, in parameter order, given dLoss/da."""
    inputs, t = cache
    # d tanh = 1 - t^2
    g = grad_action * (1 - t * t)
    if a.max_action != 1.0:
        g.mul_(a.max_action)
    grads = []
    for i in range(len(a.weights) - 1, -1, -1):
        x = inputs[i]
        grads.append(g.sum(dim=0))  # bias
        grads.append(_mm(a.bf16[i], torch.mm, g.t(), x))  # weight (out, in)
        if i:
            g = torch.ops.aten.threshold_backward(_mm(a.bf16[i], torch.mm, g, a.weights[i]), x, 0)
    return grads[::-1]  # weight0, bias0, weight1, bias1, ...
