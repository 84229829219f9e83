"""The hand-written backward passes and the fast update compute what autograd computes."""

import pytest
import torch

from td3core import backprop
from td3core.agent import Batch, TD3Agent
from td3core.config import resolve
from td3core.networks import Actor, Critic
from reference_td3 import ReferenceTD3

OBS, ACT = 10, 2


@pytest.mark.parametrize("heads, action_layer", [(2, 0), (1, 0), (1, 1), (2, 1)])
def test_critic_backward_matches_autograd(heads, action_layer):
    torch.manual_seed(0)
    c = Critic(OBS, ACT, (24, 16), heads, action_layer)
    obs, act, y = torch.randn(32, OBS), torch.randn(32, ACT, requires_grad=True), torch.randn(32, 1)
    loss = (c(obs, act) - y).pow(2).mean(dim=(1, 2)).sum()
    loss.backward()
    with torch.no_grad():
        ct = backprop.critic_tensors(c)
        q, inputs = backprop.critic_forward(ct, obs, act)
        w, b, ga = backprop.critic_backward(ct, inputs, (q - y) * 2 / 32, need_action=True)
    for p, g in zip([*c.weights, *c.biases], [*w, *b]):
        torch.testing.assert_close(g, p.grad, rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(ga, act.grad, rtol=1e-5, atol=1e-6)


def test_actor_backward_matches_autograd():
    torch.manual_seed(0)
    a = Actor(OBS, ACT, (24, 16), max_action=2.0)
    obs, ga = torch.randn(32, OBS), torch.randn(32, ACT)
    (a(obs) * ga).sum().backward()
    with torch.no_grad():
        out, cache = backprop.actor_forward(backprop.actor_tensors(a), obs)
        grads = backprop.actor_backward(backprop.actor_tensors(a), cache, ga)
    torch.testing.assert_close(out, a(obs).detach())
    for p, g in zip(a.parameters(), grads):
        torch.testing.assert_close(g, p.grad, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("action_layer", [0, 1])
def test_first_head_action_gradient_matches_autograd(action_layer):
    """The actor step's path: head 1 alone, dQ1/da only, through the tensors aliasing head 0."""
    torch.manual_seed(1)
    c = Critic(OBS, ACT, (24, 16), 2, action_layer)
    obs, act = torch.randn(32, OBS), torch.randn(32, ACT, requires_grad=True)
    c.q1(obs, act).mean().backward()
    with torch.no_grad():
        q1 = backprop.critic_tensors(c, slice(0, 1))
        q, inputs = backprop.critic_forward(q1, obs, act)
        _, _, ga = backprop.critic_backward(q1, inputs, torch.full_like(q, 1 / 32), need_weights=False,
                                            need_action=True)
    torch.testing.assert_close(q[0], c.q1(obs, act).detach())
    torch.testing.assert_close(ga, act.grad, rtol=1e-5, atol=1e-7)


def test_cached_tensors_follow_in_place_updates_and_loads():
    """The aliases gathered once see optimiser steps and load_state_dict (both write in place)."""
    c, other = Critic(OBS, ACT, (8, 8)), Critic(OBS, ACT, (8, 8))
    ct = backprop.critic_tensors(c)
    with torch.no_grad():
        c.weights[1].add_(1.0)
    torch.testing.assert_close(ct.weights[1], c.weights[1].detach())
    c.load_state_dict(other.state_dict())
    torch.testing.assert_close(ct.weights[1], other.weights[1].detach())
    torch.testing.assert_close(ct.weights_t[1], other.weights[1].detach().transpose(1, 2))


@pytest.mark.parametrize("method", ["td3", "td3-cdq", "td3-tps", "ourddpg", "ddpg"])
def test_fast_update_equals_straightforward_update(method):
    """Same weights, same batches, same smoothing noise: same new weights after several updates."""
    torch.manual_seed(0)
    cfg = resolve(method, {"hidden": "64,48"})
    fast = TD3Agent(cfg, OBS, ACT, 1.0)
    ref = ReferenceTD3(fast)
    g = torch.Generator().manual_seed(5)
    for step in range(4):
        n = 64
        b = Batch(torch.randn(n, OBS, generator=g), torch.rand(n, ACT, generator=g) * 2 - 1,
                  torch.randn(n, 1, generator=g), torch.randn(n, OBS, generator=g), torch.ones(n, 1))
        # The reference draws the same smoothing noise the fast agent is about to draw.
        noise = torch.randn((n, ACT), generator=fast.noise_gen.clone_state())
        fast.update(b)
        ref.train(b, noise)
    for h, net in enumerate(ref.critics):
        for l, lin in enumerate(net.layers):
            torch.testing.assert_close(fast.critic.weights[l][h].t(), lin.weight, rtol=1e-4, atol=1e-6)
            torch.testing.assert_close(fast.critic.biases[l][h, 0], lin.bias, rtol=1e-4, atol=1e-6)
    for p, rp in zip(fast.actor.parameters(), ref.actor.parameters()):
        torch.testing.assert_close(p, rp, rtol=1e-4, atol=1e-6)
    for h, net in enumerate(ref.critic_targets):
        for l, lin in enumerate(net.layers):
            torch.testing.assert_close(fast.critic_target.weights[l][h].t(), lin.weight, rtol=1e-4, atol=1e-6)


def test_bf16_applies_to_hidden_layers_only_and_stays_close_to_fp32():
    """bf16 runs the 256x256 products with bf16 inputs: same gradients to bf16 accuracy, and the
    thin first and last layers stay exact fp32 (their products are not switched)."""
    torch.manual_seed(0)
    c = Critic(OBS, ACT, (256, 256), 2, 0)
    fp32, bf16 = backprop.critic_tensors(c), backprop.critic_tensors(c, precision="bf16")
    assert bf16.bf16 == [False, True, False] and not any(fp32.bf16)
    assert backprop.actor_tensors(Actor(OBS, ACT), "bf16").bf16 == [False, True, False]
    obs, act = torch.randn(256, OBS), torch.rand(256, ACT) * 2 - 1
    with torch.no_grad():
        grads = []
        for ct in (fp32, bf16):
            q, inputs = backprop.critic_forward(ct, obs, act)
            grads.append(backprop.critic_backward(ct, inputs, q / 256)[0])
    for g32, g16 in zip(*grads):
        rel = (g16 - g32).norm() / g32.norm()
        assert rel < 2e-2, rel  # bf16 keeps 8 bits of mantissa: ~0.4% per product
        if torch.ops.mkldnn._is_mkldnn_bf16_supported():
            assert rel > 0  # the hidden products really ran in bf16
    assert torch.backends.mkldnn.matmul.fp32_precision == "none"  # the switch is restored
