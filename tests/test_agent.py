"""The TD3 update: clipped double Q, target smoothing, policy delay, soft updates (on a group of members)."""

import numpy as np
import pytest
import torch

from td3core.agent import TD3Agent
from td3core.buffer import Batch
from td3core.config import resolve
from td3core.networks import Critic, soft_update

OBS, ACT = 10, 2
SEEDS = [0, 1]


def make_agent(method="td3", seeds=SEEDS, **over):
    return TD3Agent(resolve(method, {"hidden": "32,32", **over}), seeds, OBS, ACT, max_action=1.0)


def batch(n=64, seed=1, members=None):
    g = torch.Generator().manual_seed(seed)
    k = members or len(SEEDS)
    return Batch(
        torch.randn(k, n, OBS, generator=g),
        torch.rand(k, n, ACT, generator=g) * 2 - 1,
        torch.randn(k, n, 1, generator=g),
        torch.randn(k, n, OBS, generator=g),
        (torch.rand(k, n, 1, generator=g) > 0.2).float(),
    )


def params(agent, what):
    """Every tensor of one stacked network (actor, critic, actor_target, critic_target)."""
    return [t.clone() for t in getattr(agent, what).params.masters]


def test_clipped_double_q_target_is_min_of_both_target_critics():
    agent = make_agent("td3", target_policy_smoothing=False)
    b = batch()
    y = agent.bellman_target(b)
    for k in range(len(SEEDS)):
        a_next = agent.member_actor_target(k)(b.next_obs[k])
        q = agent.member_critic_target(k)(b.next_obs[k], a_next)
        assert q.shape[0] == 2 and not torch.allclose(q[0], q[1])
        expected = b.reward[k] + b.not_done[k] * 0.99 * torch.minimum(q[0], q[1])
        torch.testing.assert_close(y[k], expected.detach())


def test_without_clipped_double_q_there_is_one_critic_and_its_target():
    agent = make_agent("td3-cdq", target_policy_smoothing=False)
    assert agent.heads == 1 and agent.member_critic(0).n_heads == 1
    b = batch()
    y = agent.bellman_target(b)
    for k in range(len(SEEDS)):
        q1 = agent.member_critic_target(k)(b.next_obs[k], agent.member_actor_target(k)(b.next_obs[k]))[0]
        torch.testing.assert_close(y[k], (b.reward[k] + b.not_done[k] * 0.99 * q1).detach())


def test_terminal_transitions_do_not_bootstrap():
    agent = make_agent()
    b = batch()
    b = b._replace(not_done=torch.zeros_like(b.not_done))
    torch.testing.assert_close(agent.bellman_target(b), b.reward)


def test_target_smoothing_noise_is_clipped_and_action_stays_in_bounds():
    agent = make_agent(policy_noise=10.0, noise_clip=0.5)
    obs = torch.randn(len(SEEDS), 4096, OBS)
    clean = torch.stack([agent.member_actor_target(k)(obs[k]) for k in range(len(SEEDS))]).detach()
    noisy = agent.target_action(obs)
    diff = noisy - clean
    assert noisy.abs().max() <= 1.0
    # Far inside the bounds the noise shows unclipped by the action bound: at most noise_clip.
    inside = clean.abs() < 0.4
    assert diff[inside].abs().max() <= 0.5 + 1e-6
    assert diff[inside].abs().max() > 0.45  # the huge std really hits the clip
    off = make_agent(target_policy_smoothing=False)
    torch.testing.assert_close(
        off.target_action(obs), torch.stack([off.member_actor_target(k)(obs[k]) for k in range(2)]).detach()
    )


def test_each_member_draws_its_own_smoothing_noise():
    """Member 3's noise is the same in the groups {3, 4} and {3, 5}, and differs from member 4's."""
    a, b = make_agent(seeds=[3, 4], policy_noise=0.3), make_agent(seeds=[3, 5], policy_noise=0.3)
    na, nb = a._smoothing_noise((2, 64, ACT)), b._smoothing_noise((2, 64, ACT))
    assert torch.equal(na[0], nb[0]) and not torch.equal(na[0], na[1]) and not torch.equal(na[1], nb[1])


def test_actor_and_targets_update_exactly_every_d_critic_updates():
    for d in (1, 2, 3):
        agent = make_agent(policy_delay=d)
        changes = []
        for i in range(1, 7):
            before = params(agent, "actor") + params(agent, "actor_target") + params(agent, "critic_target")
            agent.update(batch(seed=i))
            after = params(agent, "actor") + params(agent, "actor_target") + params(agent, "critic_target")
            changed = [not torch.equal(a, b) for a, b in zip(before, after)]
            assert all(changed) or not any(changed)
            changes.append(all(changed))
        assert changes == [i % d == 0 for i in range(1, 7)], d
        assert agent.actor_updates == 6 // d and agent.critic_updates == 6


def test_critic_updates_every_step():
    agent = make_agent(policy_delay=4)
    before = params(agent, "critic")
    agent.update(batch())
    assert all(not torch.equal(a, b) for a, b in zip(before, params(agent, "critic")))


def test_soft_update_arithmetic_and_tau_one_copies():
    src, dst = [torch.randn(3, 4), torch.randn(5)], [torch.randn(3, 4), torch.randn(5)]
    old = [t.clone() for t in dst]
    soft_update(dst, src, 0.1)
    for o, s, d in zip(old, src, dst):
        torch.testing.assert_close(d, 0.1 * s + 0.9 * o)
    soft_update(dst, src, 1.0)
    assert all(torch.equal(s, d) for s, d in zip(src, dst))


def test_fixed_actor_mode_never_changes_the_actor():
    agent = TD3Agent(resolve("td3", {"hidden": "32,32", "policy_delay": 1}), SEEDS, OBS, ACT, 1.0, fixed_actor=True)
    actor = params(agent, "actor")
    critic_t = params(agent, "critic_target")
    for i in range(5):
        agent.update(batch(seed=i))
    assert all(torch.equal(a, b) for a, b in zip(actor, params(agent, "actor")))
    assert all(torch.equal(a, b) for a, b in zip(actor, params(agent, "actor_target")))
    assert not all(torch.equal(a, b) for a, b in zip(critic_t, params(agent, "critic_target")))


def test_act_equals_each_members_actor_forward():
    """act's numpy matrix-vector products on the stacked weights are every member's Actor.forward."""
    agent = make_agent(seeds=[2, 7, 9])
    for i in range(3):
        agent.update(batch(seed=i, members=3))  # trained weights, not the initial ones
    obs = np.random.default_rng(0).normal(size=(3, OBS))
    got = agent.act(obs)
    assert got.shape == (3, ACT) and got.dtype == np.float64
    for k in range(3):
        want = agent.member_actor(k)(torch.as_tensor(obs[k], dtype=torch.float32)).detach().double().numpy()
        np.testing.assert_allclose(got[k], want, rtol=1e-5, atol=1e-6)


def test_members_start_from_their_own_seed_alone():
    """A member's initial networks depend on its seed, not on the group or the global RNG."""
    torch.manual_seed(123)
    a = make_agent(seeds=[3, 4])
    torch.manual_seed(456)
    b = make_agent(seeds=[5, 3])
    for name in ("actor", "critic"):
        sa, sb = getattr(a, name).member_state_dict(0), getattr(b, name).member_state_dict(1)
        assert all(torch.equal(sa[key], sb[key]) for key in sa)
        s4 = getattr(a, name).member_state_dict(1)
        assert not all(torch.equal(sa[key], s4[key]) for key in sa)


def test_critic_heads_match_independent_linear_layers():
    """The stacked critic is two ordinary MLPs: head i equals nn.Linear layers holding its weights."""
    c = Critic(OBS, ACT, (16, 12), n_heads=2, action_layer=0)
    obs, act = torch.randn(5, OBS), torch.randn(5, ACT)
    q = c(obs, act)
    for i in range(2):
        x = torch.cat([obs, act], 1)
        for layer, (w, b) in enumerate(zip(c.weights, c.biases)):
            x = x @ w[i] + b[i]
            if layer < 2:
                x = torch.relu(x)
        torch.testing.assert_close(q[i], x)
    torch.testing.assert_close(c.q1(obs, act), q[0])


def test_ddpg_critic_takes_the_action_at_the_second_layer():
    c = Critic(OBS, ACT, (40, 30), n_heads=1, action_layer=1)
    assert c.weights[0].shape == (1, OBS, 40) and c.weights[1].shape == (1, 40 + ACT, 30)
    assert c(torch.randn(3, OBS), torch.randn(3, ACT)).shape == (1, 3, 1)


def test_method_presets_differ_from_td3_only_in_their_component():
    td3 = resolve("td3").to_dict()
    for method, field, value in [
        ("td3-cdq", "clipped_double_q", False),
        ("td3-dp", "policy_delay", 1),
        ("td3-tps", "target_policy_smoothing", False),
    ]:
        cfg = resolve(method).to_dict()
        assert {k for k in td3 if td3[k] != cfg[k]} == {"method", field} and cfg[field] == value
    ddpg = resolve("ddpg")
    assert (ddpg.hidden, ddpg.actor_lr, ddpg.critic_lr, ddpg.critic_weight_decay, ddpg.tau, ddpg.batch_size) == (
        (400, 300),
        1e-4,
        1e-3,
        1e-2,
        1e-3,
        64,
    )
    ours = resolve("ourddpg")
    assert (ours.hidden, ours.batch_size, ours.clipped_double_q, ours.policy_delay, ours.target_policy_smoothing) == (
        (256, 256),
        256,
        False,
        1,
        False,
    )


@pytest.mark.parametrize("weight_decay", [0.0, 1e-2])
def test_fused_adam_equals_torch_adam_and_round_trips(weight_decay):
    """FusedAdam's direct kernel calls take the steps torch.optim.Adam takes, also after a reload."""
    from td3core.optim import FusedAdam

    torch.manual_seed(0)
    ours = [torch.nn.Parameter(torch.randn(3, 5)), torch.nn.Parameter(torch.randn(7))]
    theirs = [torch.nn.Parameter(p.detach().clone()) for p in ours]
    opt, ref = FusedAdam(ours, 1e-2, weight_decay), torch.optim.Adam(theirs, lr=1e-2, weight_decay=weight_decay)
    grads = [[torch.randn_like(p) for p in ours] for _ in range(6)]
    for k, gs in enumerate(grads):
        if k == 3:  # a checkpoint round trip in the middle
            state = opt.state_dict()
            opt = FusedAdam(ours, 1e-2, weight_decay)
            opt.load_state_dict(state)
        opt.step(gs)
        for p, g in zip(theirs, gs):
            p.grad = g
        ref.step()
    for a, b in zip(ours, theirs):
        torch.testing.assert_close(a, b, rtol=1e-6, atol=1e-7)
    assert int(opt.state_dict()["state"][0]["step"]) == 6
