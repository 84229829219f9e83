"""The hand-written, member-batched backward passes and the fast update compute what autograd computes."""

import pytest
import torch
from reference_td3 import ReferenceTD3

from td3core import backprop
from td3core.agent import TD3Agent
from td3core.buffer import Batch
from td3core.config import resolve

OBS, ACT, B = 10, 2, 32
SEEDS = [0, 5]


def agent_with(method="td3", hidden="24,16", precision="fp32", **over):
    return TD3Agent(resolve(method, {"hidden": hidden, "precision": precision, **over}), SEEDS, OBS, ACT, 1.0)


def inputs(seed=0):
    g = torch.Generator().manual_seed(seed)
    k = len(SEEDS)
    return (
        torch.randn(k, B, OBS, generator=g),
        torch.rand(k, B, ACT, generator=g) * 2 - 1,
        torch.randn(k, B, 1, generator=g),
    )


@pytest.mark.parametrize("method", ["td3", "td3-cdq", "ddpg", "ourddpg"])
def test_critic_backward_matches_autograd(method):
    """Every head of every member: weight, bias and action gradients of the summed squared TD error."""
    agent = agent_with(method, "24,16")
    obs, act, y = inputs()
    with torch.no_grad():
        q, ins = backprop.forward(agent._critic_layers, obs, act)
        grad_q = (agent._heads(q) - y).mul(2 / B).view(q.shape)
        w, b, ga = backprop.critic_backward(agent._critic_layers, ins, grad_q, need_action=True)
    h = agent.heads
    for k in range(len(SEEDS)):
        c = agent.member_critic(k)
        a = act[k].clone().requires_grad_(True)
        (c(obs[k], a) - y[k]).pow(2).mean(dim=(1, 2)).sum().backward()
        for p, g in zip([*c.weights, *c.biases], [*w, *b]):
            torch.testing.assert_close(g.view(h, len(SEEDS), *g.shape[1:])[:, k], p.grad, rtol=1e-5, atol=1e-6)
        torch.testing.assert_close(ga[k], a.grad, rtol=1e-5, atol=1e-6)


def test_actor_backward_matches_autograd():
    agent = TD3Agent(resolve("td3", {"hidden": "24,16"}), SEEDS, OBS, ACT, max_action=2.0)
    obs, _, _ = inputs()
    ga = torch.randn(len(SEEDS), B, ACT)
    with torch.no_grad():
        out, cache = backprop.forward(agent._actor_layers, obs)
        grads = backprop.actor_backward(agent._actor_layers, cache, ga)
    # One declared order (networks.param_order) for the parameters and the gradients of both networks.
    assert [g.shape for g in grads] == [m.shape for m in agent.actor.params.masters]
    n = len(grads) // 2
    for k in range(len(SEEDS)):
        actor = agent.member_actor(k)
        (actor(obs[k]) * ga[k]).sum().backward()
        torch.testing.assert_close(out[k], actor(obs[k]).detach())
        layers = [m for m in actor.net if isinstance(m, torch.nn.Linear)]
        for lin, gw, gb in zip(layers, grads[:n], grads[n:]):
            torch.testing.assert_close(gw[k].t(), lin.weight.grad, rtol=1e-5, atol=1e-6)
            torch.testing.assert_close(gb[k, 0], lin.bias.grad, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("method", ["td3", "ddpg"])
def test_first_head_action_gradient_matches_autograd(method):
    """The actor step's path: head 1 alone, dQ1/da only, through the views of the first head."""
    agent = agent_with(method)
    obs, act, _ = inputs(1)
    with torch.no_grad():
        q, ins = backprop.forward(agent._critic_q1_layers, obs, act)
        _, _, ga = backprop.critic_backward(
            agent._critic_q1_layers, ins, torch.full_like(q, 1 / B), need_weights=False, need_action=True
        )
    for k in range(len(SEEDS)):
        c = agent.member_critic(k)
        a = act[k].clone().requires_grad_(True)
        c.q1(obs[k], a).mean().backward()
        torch.testing.assert_close(q[k], c.q1(obs[k], act[k]).detach())
        torch.testing.assert_close(ga[k], a.grad, rtol=1e-5, atol=1e-7)


def test_every_change_of_the_weights_refreshes_their_bf16_copies():
    """networks.StackedParams owns the bf16 copies the products read: after an Adam step, a soft
    update, a checkpoint load and a fixed actor's load, each copy is its master in bf16, through
    every view the update reads (the critic's heads-major view and its first head included)."""
    agent = agent_with(hidden="64,64", precision="bf16")
    views = (
        agent._critic_layers,
        agent._critic_q1_layers,
        agent._critic_target_layers,
        agent._actor_layers,
        agent._actor_target_layers,
    )

    def copies_are_current():
        low = 0
        for layers in views:
            for w, mm in zip(layers.weights + layers.biases, layers.mm_weights + layers.mm_biases):
                assert torch.equal(mm, w.to(mm.dtype))
                low += mm.dtype == torch.bfloat16
        assert low == 2 * len(views)  # the one wide (64 x 64) layer of each network: weight and bias

    copies_are_current()
    before = agent._critic_layers.mm_weights[1].clone()
    agent.critic.params.step([torch.ones_like(p) for p in agent.critic.params.masters])
    assert not torch.equal(before, agent._critic_layers.mm_weights[1])
    copies_are_current()
    agent.critic_target.params.track(agent.critic.params, 0.5)
    agent.actor_target.params.track(agent.actor.params, 1.0)
    copies_are_current()
    other = TD3Agent(resolve("td3", {"hidden": "64,64", "precision": "bf16"}), [7, 8], OBS, ACT, 1.0)
    agent.load_state_dict(other.state_dict())
    copies_are_current()
    assert torch.equal(agent._critic_target_layers.mm_weights[1], other._critic_target_layers.mm_weights[1])
    agent.load_fixed_actor(0, other.member_actor(1).state_dict())
    copies_are_current()


@pytest.mark.parametrize("method", ["td3", "td3-cdq", "td3-tps", "ourddpg", "ddpg"])
def test_fast_update_equals_straightforward_update(method):
    """Same weights, same batches, same smoothing noise: every member's new weights after several updates
    equal the straightforward (autograd, two critic modules) update of that member alone."""
    fast = agent_with(method, "64,48")
    refs = [ReferenceTD3(fast, k) for k in range(len(SEEDS))]
    g = torch.Generator().manual_seed(5)
    for _ in range(4):
        n, k = 64, len(SEEDS)
        b = Batch(
            torch.randn(k, n, OBS, generator=g),
            torch.rand(k, n, ACT, generator=g) * 2 - 1,
            torch.randn(k, n, 1, generator=g),
            torch.randn(k, n, OBS, generator=g),
            torch.ones(k, n, 1),
        )
        # The references draw the smoothing noise each member is about to draw.
        noise = [torch.randn((n, ACT), generator=gen.clone_state()) for gen in fast.noise_gens]
        fast.update(b)
        for i, ref in enumerate(refs):
            ref.train(Batch(*(t[i] for t in b)), noise[i])
    tol = {"rtol": 1e-4, "atol": 1e-6}
    for k, ref in enumerate(refs):
        critic, critic_t, actor = fast.member_critic(k), fast.member_critic_target(k), fast.member_actor(k)
        for mine, theirs in ((critic, ref.critics), (critic_t, ref.critic_targets)):
            for h, net in enumerate(theirs):
                for layer, lin in enumerate(net.layers):
                    torch.testing.assert_close(mine.weights[layer][h].t(), lin.weight, **tol)
                    torch.testing.assert_close(mine.biases[layer][h, 0], lin.bias, **tol)
        for p, rp in zip(actor.parameters(), ref.actor.parameters()):
            torch.testing.assert_close(p, rp, **tol)


def test_bf16_applies_to_hidden_layers_only_and_stays_close_to_fp32():
    """bf16 runs the 256x256 products on bf16 operands: the same gradients to bf16 accuracy, while the
    thin first and last layers and Q itself stay fp32."""
    fp32, bf16 = agent_with(hidden="256,256"), agent_with(hidden="256,256", precision="bf16")
    bf16.load_state_dict(fp32.state_dict())
    dtypes = [w.dtype for w in bf16._critic_layers.mm_weights]
    assert dtypes == [torch.float32, torch.bfloat16, torch.float32]
    assert [w.dtype for w in bf16._actor_layers.mm_weights] == dtypes
    assert all(w.dtype == torch.float32 for w in fp32._critic_layers.mm_weights + bf16.critic_fp32.mm_weights)
    obs, act, _ = inputs()
    grads, qs = [], []
    with torch.no_grad():
        for agent in (fp32, bf16):
            q, ins = backprop.forward(agent._critic_layers, obs, act)
            qs.append(q)
            grads.append(backprop.critic_backward(agent._critic_layers, ins, q / B)[0])
    assert qs[1].dtype == torch.float32
    assert 0 < (qs[1] - qs[0]).abs().max() < 2e-2 * qs[0].abs().max()
    for g32, g16 in zip(*grads):
        assert g16.dtype == torch.float32
        rel = (g16 - g32).norm() / g32.norm()
        # bf16 keeps 8 bits of mantissa (~0.4% per value); the first layer's gradient comes back
        # through a bf16 layer and sums rounded terms over the batch, so it carries the most (~3%).
        assert 0 < rel < 5e-2, rel
