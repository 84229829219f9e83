"""The training loop: act, store, update, evaluate, measure, checkpoint, write outputs.

The authors' protocol for Reacher: `start_steps` uniform random actions, then pi(s) + N(0, 0.1)
clipped to the action bounds; one critic update per environment step once acting starts;
evaluation before training and every `eval_every` steps with the deterministic policy, 10 episodes
in a separate environment seeded with seed + 100 (re-seeded at every evaluation, so every
evaluation sees the same 10 episodes, as in the authors' `eval_policy`).
"""

from __future__ import annotations

import json
import math
import platform
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import torch

from td3core import allocator
from td3core import checkpoint as ckpt
from td3core.agent import TD3Agent
from td3core.buffer import ReplayBuffer
from td3core.config import TD3Config
from td3core.envs import Env

CHECKPOINT_FORMAT = 1
# Hyper-parameters that may differ between a checkpoint and the command that resumes it: they
# change when the run ends or how often it saves, not what it computed so far.
RESUMABLE_CHANGES = {"total_steps", "checkpoint_every"}


@dataclass
class RunOptions:
    """How to run, as opposed to what to compute (never part of a run's identity)."""

    out: Path
    """Folder of the final outputs."""
    checkpoint: Path | None = None
    """Checkpoint file; default out/checkpoint.pt."""
    threads: int = 1
    """torch intra-op threads (1 lets two jobs share two cores)."""
    device: str = "auto"
    """auto (CUDA when present), cpu or cuda."""
    fixed_actor: Path | None = None
    """Fixed-policy mode: this actor.pt is loaded and never trained; only critics learn."""
    log_every: int = 2500
    """Progress line period in steps."""
    restart: bool = False
    """Discard an incompatible checkpoint instead of refusing to run."""

    def __post_init__(self):
        self.out = Path(self.out)
        self.checkpoint = Path(self.checkpoint) if self.checkpoint else self.out / "checkpoint.pt"


def resolve_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise ValueError("device: cuda was asked for but torch sees no CUDA device")
    return torch.device(name)


def evaluate(agent: TD3Agent, env: Env, seed: int, episodes: int) -> list[float]:
    """Undiscounted returns of `episodes` deterministic-policy episodes, the same ones every call."""
    returns = []
    obs = env.reset(seed=seed)
    for ep in range(episodes):
        if ep:
            obs = env.reset()
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated = env.step(agent.act(obs))
            total += reward
            done = terminated or truncated
        returns.append(total)
    return returns


def versions() -> dict[str, str]:
    import gymnasium
    import mujoco

    return {"python": platform.python_version(), "torch": torch.__version__, "gymnasium": gymnasium.__version__,
            "mujoco": mujoco.__version__, "numpy": np.__version__}


@dataclass
class History:
    """What the run has produced so far; saved in checkpoints so a resumed run writes it all."""

    evaluations: list[list] = field(default_factory=list)  # step, mean, std, returns
    values: list[list] = field(default_factory=list)  # step, kind, value
    timings: list[list] = field(default_factory=list)  # step, elapsed_s
    diverged_step: int | None = None


def _csv(header: str, rows: list[str]) -> str:
    return header + "\n" + "".join(r + "\n" for r in rows)


def write_outputs(opts: RunOptions, cfg: TD3Config, agent: TD3Agent, hist: History, info: dict) -> None:
    out = opts.out
    ckpt.atomic_write_text(out / "evaluations.csv", _csv(
        "step,mean_return,std_return,episode_returns",
        [f"{s},{m!r},{sd!r},{';'.join(repr(r) for r in rs)}" for s, m, sd, rs in hist.evaluations]))
    ckpt.atomic_write_text(out / "values.csv", _csv("step,kind,value", [f"{s},{k},{v!r}" for s, k, v in hist.values]))
    # Wall-clock times live apart from the results so that evaluations.csv is byte-for-byte reproducible.
    ckpt.atomic_write_text(out / "timings.csv", _csv("step,elapsed_s", [f"{s},{e:.3f}" for s, e in hist.timings]))
    ckpt.save_torch(out / "actor.pt", agent.actor.state_dict())
    ckpt.save_torch(out / "critic.pt", agent.critic.state_dict())
    # run.json last: its presence means the run finished.
    ckpt.atomic_write_text(out / "run.json", json.dumps(info, indent=2) + "\n")


def _config_differences(saved: dict, cfg: TD3Config) -> list[str]:
    now = cfg.to_dict()
    return [f"{k} (checkpoint {saved.get(k)!r}, now {now[k]!r})" for k in now
            if k not in RESUMABLE_CHANGES and saved.get(k) != now[k]]


def train(cfg: TD3Config, opts: RunOptions, log: Callable[[str], None] = print) -> dict:
    """Run (or resume) one training run and write its outputs; returns the run.json content."""
    # Flush denormals to zero: Adam's moments of dead ReLU units decay geometrically into the
    # denormal range, where every CPU operation on them is ~100x slower (measured: 10% of a step).
    # Set before torch starts its worker threads, which inherit it.
    torch.set_flush_denormal(True)
    torch.set_num_threads(opts.threads)
    allocator.keep_freed_memory()
    # bf16 (opt-in) is applied by the agent to the hidden layers' products of the update alone
    # (td3core/backprop.py); everything else runs fp32.
    torch.backends.mkldnn.matmul.fp32_precision = "none"
    device = resolve_device(opts.device)
    torch.manual_seed(cfg.seed)
    env, eval_env = Env(cfg.env_id), Env(cfg.env_id)
    agent = TD3Agent(cfg, env.obs_dim, env.act_dim, env.max_action, device, fixed_actor=opts.fixed_actor is not None)
    if opts.fixed_actor is not None:
        weights = torch.load(opts.fixed_actor, map_location=device, weights_only=True)
        agent.actor.load_state_dict(weights)
        agent.actor_target.load_state_dict(weights)
    buffer = ReplayBuffer(env.obs_dim, env.act_dim, env.model.nq, env.model.nv, min(cfg.buffer_size, max(cfg.total_steps, 1)))
    rng = np.random.default_rng(cfg.seed)
    meter = None
    if cfg.measure_every:
        from td3core.values import ValueMeter

        meter = ValueMeter(env, cfg.true_value_rollouts)

    hist = History()
    start_step, elapsed_before, resumed_from = 0, 0.0, None
    obs = env.reset(seed=cfg.seed)
    if opts.checkpoint.exists():
        try:
            state = ckpt.load_checkpoint(opts.checkpoint)
            diffs = _config_differences(state["config"], cfg)
            fixed = state.get("fixed_actor")
            if fixed != (str(opts.fixed_actor) if opts.fixed_actor else None):
                diffs.append(f"fixed_actor (checkpoint {fixed!r}, now {str(opts.fixed_actor) if opts.fixed_actor else None!r})")
            if diffs:
                raise ckpt.CheckpointError(f"checkpoint {str(opts.checkpoint)!r} was made with other hyper-parameters: "
                                           + "; ".join(diffs))
        except ckpt.CheckpointError as e:
            if not opts.restart:
                raise ckpt.CheckpointError(f"{e}. Nothing was changed; delete it or pass --restart to start over.") from None
            log(f"WARNING: {e}; starting over (--restart)")
            opts.checkpoint.rename(opts.checkpoint.with_name(opts.checkpoint.name + ".discarded"))
        else:
            agent.load_state_dict(state["agent"])
            buffer.load_state_dict(state["buffer"])
            rng.bit_generator.state = state["rng"]
            torch.set_rng_state(state["torch_rng"])
            obs = env.set_state(state["env"])
            hist = History(**state["history"])
            start_step = resumed_from = int(state["step"])
            elapsed_before = float(state["elapsed_s"])
            log(f"resumed from {opts.checkpoint} at step {start_step}")

    def save_checkpoint(step: int) -> None:
        ckpt.save_torch(opts.checkpoint, {
            "format": CHECKPOINT_FORMAT, "config": cfg.to_dict(), "step": step,
            "fixed_actor": str(opts.fixed_actor) if opts.fixed_actor else None,
            "agent": agent.state_dict(), "buffer": buffer.state_dict(), "rng": rng.bit_generator.state,
            "torch_rng": torch.get_rng_state(), "env": env.get_state(), "history": hist.__dict__,
            "elapsed_s": elapsed(),
        })

    t0 = time.perf_counter()
    elapsed = lambda: elapsed_before + time.perf_counter() - t0  # noqa: E731

    def do_evaluation(step: int) -> None:
        rs = evaluate(agent, eval_env, cfg.seed + 100, cfg.eval_episodes)
        hist.evaluations.append([step, float(np.mean(rs)), float(np.std(rs)), rs])
        hist.timings.append([step, elapsed()])

    def do_measurement(step: int) -> None:
        # Its own random stream, so measuring never changes what training does.
        m_rng = np.random.default_rng([cfg.seed, step, 0x7D3])
        for kind, value in meter.measure(agent, buffer, cfg, m_rng).items():
            hist.values.append([step, kind, value])

    if start_step == 0:
        do_evaluation(0)
    learn_t, update_t, learn_steps = 0.0, 0.0, 0
    last_log_t, last_log_step = time.perf_counter(), start_step
    act_low, act_high = -env.max_action, env.max_action
    step = start_step
    while step < cfg.total_steps and hist.diverged_step is None:
        tick = time.perf_counter()
        if step < cfg.start_steps and opts.fixed_actor is None:
            action = rng.uniform(act_low, act_high, env.act_dim)
        else:
            action = agent.act(obs) + rng.normal(0.0, env.max_action * cfg.expl_noise, env.act_dim)
            action = action.clip(act_low, act_high)
        qpos, qvel = env.physics_state()
        episode_t = env.t
        next_obs, reward, terminated, truncated = env.step(action)
        buffer.add(obs, action, reward, next_obs, terminated, qpos, qvel, episode_t)
        obs = env.reset() if (terminated or truncated) else next_obs
        if step >= cfg.start_steps:
            tock = time.perf_counter()
            agent.update(buffer.sample(rng, cfg.batch_size, device))
            done = time.perf_counter()
            update_t += done - tock
            learn_t += done - tick
            learn_steps += 1
        step += 1

        if step % 1000 == 0 or step == cfg.total_steps:
            q = agent.last_q_abs_max
            if not math.isfinite(q) or q > cfg.divergence_bound:
                hist.diverged_step = step
                log(f"step {step}: diverged (max |Q| of the latest batch = {q:.3g} > {cfg.divergence_bound:g})")
        if meter is not None and step % cfg.measure_every == 0 and hist.diverged_step is None:
            do_measurement(step)
        if step % cfg.eval_every == 0 or step == cfg.total_steps or hist.diverged_step is not None:
            do_evaluation(step)
        if step % opts.log_every == 0 or step == cfg.total_steps:
            now = time.perf_counter()
            sps = (step - last_log_step) / max(now - last_log_t, 1e-9)
            last_log_t, last_log_step = now, step
            e = hist.evaluations[-1]
            log(f"step {step}/{cfg.total_steps}  {sps:.0f} steps/s  eta {(cfg.total_steps - step) / max(sps, 1e-9) / 60:.1f} min"
                f"  last eval (step {e[0]}) {e[1]:.2f}")
        if cfg.checkpoint_every and step % cfg.checkpoint_every == 0 and step < cfg.total_steps:
            save_checkpoint(step)

    total = elapsed()
    info = {
        "method": cfg.method, "seed": cfg.seed, "config": cfg.to_dict(), "versions": versions(),
        "completed_steps": step, "total_seconds": round(total, 3),
        "steps_per_second": round((step - start_step) / max(time.perf_counter() - t0, 1e-9), 2),
        "learning_steps_per_second": round(learn_steps / learn_t, 2) if learn_t else None,
        # Share of a learning step spent sampling the minibatch and updating the networks.
        "update_share": round(update_t / learn_t, 4) if learn_t else None,
        "diverged": hist.diverged_step is not None, "diverged_step": hist.diverged_step,
        "resumed_from": resumed_from, "device": str(device), "threads": opts.threads,
        "fixed_actor": str(opts.fixed_actor) if opts.fixed_actor else None,
        "command": " ".join(sys.argv),
    }
    write_outputs(opts, cfg, agent, hist, info)
    opts.checkpoint.unlink(missing_ok=True)
    log(f"done: {step} steps in {total / 60:.1f} min, final eval {hist.evaluations[-1][1]:.2f}")
    return info
