"""A straightforward TD3 update, as in the authors' TD3.py: two separate critic modules, autograd,
plain Adam, per-parameter soft-update loop. Kept here to check that the fast agent computes the
same function."""

import torch
import torch.nn.functional as F
from torch import nn


class QNet(nn.Module):
    def __init__(self, obs_dim, act_dim, hidden, action_layer):
        super().__init__()
        self.action_layer = action_layer
        sizes, width = [], obs_dim
        for i, h in enumerate(hidden):
            sizes.append((width + (act_dim if i == action_layer else 0), h))
            width = h
        sizes.append((width, 1))
        self.layers = nn.ModuleList(nn.Linear(i, o) for i, o in sizes)

    def forward(self, s, a):
        x = s
        for i, lin in enumerate(self.layers):
            if i == self.action_layer:
                x = torch.cat([x, a], 1)
            x = lin(x)
            if i < len(self.layers) - 1:
                x = F.relu(x)
        return x


class ReferenceTD3:
    def __init__(self, fast_agent, k=0):
        """Copy member k of the fast agent's weights into separate modules."""
        cfg = fast_agent.cfg
        c, c_target = fast_agent.member_critic(k), fast_agent.member_critic_target(k)
        self.cfg, self.max_action = cfg, fast_agent.max_action
        self.actor = fast_agent.member_actor(k)
        self.actor_target = fast_agent.member_actor_target(k)
        self.critics = [QNet(c.obs_dim, c.act_dim, cfg.hidden, c.action_layer) for _ in range(c.n_heads)]
        self.critic_targets = [QNet(c.obs_dim, c.act_dim, cfg.hidden, c.action_layer) for _ in range(c.n_heads)]
        with torch.no_grad():
            for src, nets in ((c, self.critics), (c_target, self.critic_targets)):
                for h, net in enumerate(nets):
                    for k, lin in enumerate(net.layers):
                        lin.weight.copy_(src.weights[k][h].t())
                        lin.bias.copy_(src.biases[k][h, 0])
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=cfg.actor_lr)
        self.critic_opt = torch.optim.Adam(
            [p for n in self.critics for p in n.parameters()], lr=cfg.critic_lr, weight_decay=cfg.critic_weight_decay
        )
        self.it = 0

    def train(self, b, noise):
        cfg = self.cfg
        self.it += 1
        with torch.no_grad():
            a = self.actor_target(b.next_obs)
            if cfg.target_policy_smoothing:
                n = (noise * cfg.policy_noise).clamp(-cfg.noise_clip, cfg.noise_clip)
                a = (a + n).clamp(-self.max_action, self.max_action)
            qs = [t(b.next_obs, a) for t in self.critic_targets]
            target_q = torch.min(qs[0], qs[1]) if cfg.clipped_double_q else qs[0]
            target_q = b.reward + b.not_done * cfg.discount * target_q
        loss = sum(F.mse_loss(c(b.obs, b.action), target_q) for c in self.critics)
        self.critic_opt.zero_grad()
        loss.backward()
        self.critic_opt.step()
        if self.it % cfg.policy_delay == 0:
            actor_loss = -self.critics[0](b.obs, self.actor(b.obs)).mean()
            self.actor_opt.zero_grad()
            actor_loss.backward()
            self.actor_opt.step()
            for net, tgt in [*zip(self.critics, self.critic_targets), (self.actor, self.actor_target)]:
                for p, tp in zip(net.parameters(), tgt.parameters()):
                    tp.data.copy_(cfg.tau * p.data + (1 - cfg.tau) * tp.data)
