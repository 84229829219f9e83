"""What a training command writes and says: each member's run folder, its run.json, the log's progress lines.

A member's run folder is the same whether it trained alone or in a group (docs/run-contract.md).
evaluations.csv and values.csv are reproducible byte for byte, and so are the tensors of actor.pt
and critic.pt; the wall-clock times (Timer's) live apart, in timings.csv and run.json.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import platform
import sys
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import torch

from td3core import checkpoint as ckpt
from td3core import products
from td3core.agent import TD3Agent
from td3core.group import Group, History
from td3core.options import RunOptions
from td3core.runtime import cpu_kind


@dataclass(frozen=True)
class Provenance:
    """How a group came to be trained, as each member's run.json records it beside what it computed."""

    precision_choice: str
    """Why this precision: "asked for", or what auto saw (td3core.resume.resolve_precision)."""
    group_seeds: list[int]
    """The seeds the command asked for (members already finished are not retrained)."""
    resumed_from: int | None
    """The step this process resumed the group's checkpoint at; None when it started at step 0."""
    trained_on: list[dict]
    """Each process that trained the group: machine, td3core commit, start time and the step it took over at
    (td3core.resume.trained_on_so_far)."""


class Timer:
    """Wall time of a group across resumes, and the share of it in learning steps and their updates."""

    def __init__(self, before: float = 0.0):
        self.before, self.t0 = before, time.perf_counter()
        self.learning_s = self.update_s = 0.0
        self.learning_steps = 0

    def elapsed(self) -> float:
        """Seconds since the group started, earlier processes included (a resumed run counts them)."""
        return self.before + time.perf_counter() - self.t0

    def learning_step(self, start: float, update_start: float, end: float) -> None:
        self.learning_s += end - start
        self.update_s += end - update_start
        self.learning_steps += 1

    def this_process(self) -> float:
        return time.perf_counter() - self.t0


def utc_now() -> str:
    """The time in UTC, to the second (run.json's started_at and finished_at, each trained_on entry's start)."""
    return datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")


def versions() -> dict[str, str]:
    import gymnasium
    import mujoco

    return {
        "python": platform.python_version(),
        "torch": torch.__version__,
        "gymnasium": gymnasium.__version__,
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
    }


def file_sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _csv(header: str, rows: list[str]) -> str:
    return header + "\n" + "".join(r + "\n" for r in rows)


def write_outputs(out: Path, agent: TD3Agent, k: int, hist: History, info: dict) -> None:
    """Member k's run folder (docs/run-contract.md), each file atomically, run.json last."""
    ckpt.atomic_write_text(
        out / "evaluations.csv",
        _csv(
            "step,mean_return,std_return,episode_returns",
            [f"{s},{m!r},{sd!r},{';'.join(repr(r) for r in rs)}" for s, m, sd, rs in hist.evaluations],
        ),
    )
    ckpt.atomic_write_text(out / "values.csv", _csv("step,kind,value", [f"{s},{kd},{v!r}" for s, kd, v in hist.values]))
    # Wall-clock times live apart from the results so that evaluations.csv is byte-for-byte reproducible.
    ckpt.atomic_write_text(out / "timings.csv", _csv("step,elapsed_s", [f"{s},{e:.3f}" for s, e in hist.timings]))
    ckpt.save_torch(out / "actor.pt", agent.actor.member_state_dict(k))
    ckpt.save_torch(out / "critic.pt", agent.critic.member_state_dict(k))
    # run.json last: its presence means the run finished.
    ckpt.atomic_write_text(out / "run.json", json.dumps(info, indent=2) + "\n")


def run_info(group: Group, k: int, opts: RunOptions, timer: Timer, start_step: int, provenance: Provenance) -> dict:
    """Member k's run.json (docs/run-contract.md): what it is, what it cost, where and how it ran.

    `start_step`: the step this process started at (its own steps give steps_per_second).
    """
    g, cfg, t = group, group.cfg, timer
    seed, hist = g.seeds[k], g.histories[k]
    return {
        "method": cfg.method,
        "seed": seed,
        "config": dataclasses.replace(cfg, seed=seed).to_dict(),
        "versions": versions(),
        "completed_steps": g.step,
        "total_seconds": round(t.elapsed(), 3),
        "steps_per_second": round((g.step - start_step) / max(t.this_process(), 1e-9), 2),
        "learning_steps_per_second": round(t.learning_steps / t.learning_s, 2) if t.learning_s else None,
        # Share of a learning step spent sampling the minibatch and updating the networks.
        "update_share": round(t.update_s / t.learning_s, 4) if t.learning_s else None,
        # Value measurements: how many, and this member's share of their seconds and simulator copy-steps.
        "measurements": {
            "count": len({row[0] for row in hist.values}),
            "seconds": round(hist.measurement_s, 3),
            "copy_steps": hist.measurement_copy_steps,
        },
        "diverged": hist.diverged_step is not None,
        "diverged_step": hist.diverged_step,
        "resumed_from": provenance.resumed_from,
        # UTC: when the run's first process started (null when its checkpoint does not record it) and
        # when its folder was written, so that a plan committed before a run can be seen to be.
        "started_at": provenance.trained_on[0].get("started_at"),
        "finished_at": utc_now(),
        "device": str(g.device),
        "threads": torch.get_num_threads(),
        "precision": cfg.precision,
        "precision_choice": provenance.precision_choice,
        "cpu": str(cpu_kind()),
        # The kernels that multiplied its matrices (td3core.products), why, and MKL's code branch then.
        "products": products.active(),
        "products_choice": opts.products_choice,
        "mkl_branch": products.mkl_branch(),
        # Each process that trained it: its machine, commit, start and the step it took over from.
        "trained_on": provenance.trained_on,
        "fixed_actor": str(opts.member_fixed_actor(seed)) if opts.fixed_actor else None,
        # What the fixed actor held: a run whose actor file has changed since is stale.
        "fixed_actor_sha256": file_sha256(opts.member_fixed_actor(seed)) if opts.fixed_actor else None,
        # The process this run was trained in: its members (the seeds trained together), and the
        # group the command asked for (members already finished are not retrained).
        "group": {"seeds": g.seeds, "members": g.members, "requested_seeds": provenance.group_seeds},
        "command": opts.command or " ".join(sys.argv),
    }


def progress_line(group: Group, step: int, sps: float) -> str:
    """The log's progress line: speed, time left and the last evaluation (the group's spread and divergences)."""
    cfg = group.cfg
    last = [h.evaluations[-1] for h in group.histories]
    evals = np.array([e[1] for e in last])
    line = (
        f"step {step}/{cfg.total_steps}  {sps:.0f} steps/s"
        + (f" x {group.members} members = {sps * group.members:.0f} member-steps/s" if group.members > 1 else "")
        + f"  eta {(cfg.total_steps - step) / max(sps, 1e-9) / 60:.1f} min  last eval (step {last[0][0]})"
    )
    if group.members == 1:
        return line + f" {evals[0]:.2f}"
    n_div = sum(h.diverged_step is not None for h in group.histories)
    return (
        line
        + f" mean {evals.mean():.2f} [{evals.min():.2f}, {evals.max():.2f}]"
        + (f"  {n_div} diverged" if n_div else "")
    )
