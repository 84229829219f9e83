"""Adam with gradients handed in, on torch's fused kernel (same arithmetic as torch.optim.Adam).

`torch.optim.Adam(fused=True)` does one kernel pass over every tensor; its `step()` around that
kernel (grad lookup, grouping by device, profiler hooks) costs as much again as the kernel on a
256-256 network. `FusedAdam` keeps a torch Adam for its state and its checkpoint format and calls
the same two kernels directly with the gradients the hand-written backward produced.
tests/test_agent.py checks it against `torch.optim.Adam.step`.
"""

from __future__ import annotations

import torch


class FusedAdam:
    def __init__(self, params: list[torch.nn.Parameter], lr: float, weight_decay: float = 0.0):
        self.params = params
        self.opt = torch.optim.Adam(params, lr=lr, weight_decay=weight_decay, fused=True)
        self._state = None  # (params, exp_avgs, exp_avg_sqs, steps), gathered after the first step
        self._pads: dict[int, torch.Tensor] = {}  # zero-padded gradient buffers, per parameter

    def step(self, grads: list[torch.Tensor]) -> None:
        """One Adam step; a gradient with fewer elements than its parameter (a padded storage,
        td3core.networks.padded) is zero-padded, so the padding stays zero."""
        grads = [self._shaped(i, g) for i, g in enumerate(grads)]
        if self._state is None:
            # The first step goes through torch, which creates the state tensors we then reuse.
            for p, g in zip(self.params, grads):
                p.grad = g
            self.opt.step()
            for p in self.params:
                p.grad = None
            self._gather()
            return
        params, exp_avgs, exp_avg_sqs, steps = self._state
        group = self.opt.param_groups[0]
        beta1, beta2 = group["betas"]
        torch._foreach_add_(steps, 1)
        torch._fused_adam_(
            params,
            grads,
            exp_avgs,
            exp_avg_sqs,
            [],
            steps,
            amsgrad=False,
            lr=group["lr"],
            beta1=beta1,
            beta2=beta2,
            weight_decay=group["weight_decay"],
            eps=group["eps"],
            maximize=False,
        )

    def _shaped(self, i: int, g: torch.Tensor) -> torch.Tensor:
        p = self.params[i]
        if g.numel() == p.numel():
            return g.view(p.shape)
        buf = self._pads.get(i)
        if buf is None:
            buf = self._pads[i] = torch.zeros_like(p)
        buf[: g.numel()].copy_(g.reshape(-1))
        return buf

    def state_dict(self) -> dict:
        return self.opt.state_dict()

    def load_state_dict(self, s: dict) -> None:
        self.opt.load_state_dict(s)
        # Loading replaces the state tensors: gather them again (or let the next step create them).
        self._state = None
        if all(p in self.opt.state for p in self.params):
            self._gather()

    def _gather(self) -> None:
        st = [self.opt.state[p] for p in self.params]
        self._state = (
            [p.detach() for p in self.params],
            [x["exp_avg"] for x in st],
            [x["exp_avg_sq"] for x in st],
            [x["step"] for x in st],
        )
