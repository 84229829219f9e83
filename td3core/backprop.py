"""Hand-written backward passes for the two MLPs of the update (a speed path, checked against autograd).

The update needs three gradients: the critic's weights under the squared TD error, the first
critic head with respect to its action input, and the actor's weights given dQ1/da. Autograd
builds a graph and allocates a tensor per node on every step; these closed forms do the same
matrix products directly (about a quarter of the update's time on one CPU thread). They compute
the same function as autograd (tests/test_backprop.py), and the modules' ordinary `forward`
stays the reference everywhere else.
"""

from __future__ import annotations

import torch

from td3core.networks import Actor, Critic


def critic_forward(critic: Critic, obs: torch.Tensor, action: torch.Tensor, heads: slice = slice(None)):
    """Q of the selected heads (heads, B, 1), with each layer's input kept for the backward pass."""
    inputs = []
    x = obs
    last = len(critic.weights) - 1
    for i, (w, b) in enumerate(zip(critic.weights, critic.biases)):
        w, b = w[heads], b[heads]
        if i == critic.action_layer:
            x = torch.cat([x, action if x.dim() == 2 else action.expand(x.shape[0], *action.shape)], dim=-1)
        inputs.append(x)
        x = torch.baddbmm(b, x.expand(w.shape[0], *x.shape) if x.dim() == 2 else x, w)
        if i < last:
            x = x.relu_()
    return x, inputs


def critic_backward(critic: Critic, inputs: list[torch.Tensor], grad_q: torch.Tensor, heads: slice = slice(None),
                    need_weights: bool = True, need_action: bool = False):
    """Gradients given dLoss/dQ (heads, B, 1): weight and bias grads per layer, and dLoss/da.

    ReLU's derivative is read off the stored layer inputs (a ReLU output is > 0 exactly where its
    derivative is 1). dLoss/da is summed over the selected heads.
    """
    g = grad_q
    w_grads, b_grads, grad_action = [], [], None
    for i in range(len(critic.weights) - 1, -1, -1):
        x = inputs[i]
        if need_weights:
            w_grads.append(torch.matmul(x.transpose(-1, -2), g))  # (heads, in, out); a 2-D x broadcasts
            b_grads.append(g.sum(dim=1, keepdim=True))
        if i == 0 and not (need_action and critic.action_layer == 0):
            break
        gx = torch.bmm(g, critic.weights[i][heads].transpose(1, 2))  # dLoss/d(input of layer i)
        if i == critic.action_layer:
            if need_action:
                grad_action = gx[..., -critic.act_dim:].sum(dim=0)
            gx = gx[..., :-critic.act_dim]
            if i == 0:
                break
        # Through the ReLU that produced layer i's input (one fused kernel, ~8x a mask multiply).
        g = torch.ops.aten.threshold_backward(gx, x[..., : gx.shape[-1]], 0)
    return w_grads[::-1], b_grads[::-1], grad_action


def actor_forward(actor: Actor, obs: torch.Tensor):
    """pi(s) with each Linear's input and the tanh output kept for the backward pass."""
    layers = [m for m in actor.net if isinstance(m, torch.nn.Linear)]
    inputs = []
    x = obs
    for i, lin in enumerate(layers):
        inputs.append(x)
        x = torch.addmm(lin.bias, x, lin.weight.t())
        if i < len(layers) - 1:
            x = x.relu_()
    t = torch.tanh(x)
    return actor.max_action * t, (inputs, t)


def actor_backward(actor: Actor, cache, grad_action: torch.Tensor):
    """Weight and bias grads of the actor's Linear layers, in parameter order, given dLoss/da."""
    inputs, t = cache
    layers = [m for m in actor.net if isinstance(m, torch.nn.Linear)]
    g = grad_action * actor.max_action * (1 - t * t)
    grads = []
    for i in range(len(layers) - 1, -1, -1):
        x = inputs[i]
        grads.append(g.sum(dim=0))  # bias
        grads.append(g.t().mm(x))  # weight (out, in)
        if i:
            g = torch.ops.aten.threshold_backward(g.mm(layers[i].weight), x, 0)
    return grads[::-1]  # weight0, bias0, weight1, bias1, ...
