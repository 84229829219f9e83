"""The training loop of a group of runs: act, store, update, evaluate, measure, checkpoint, write outputs.

A group is K runs of one configuration that differ only in seed, trained in one process (a single
run is the group of one). `Group` holds their state: one agent with K members, one replay buffer
with a member axis, K environments and every random stream per member. `train` drives it and
writes each member's run folder exactly as a single run writes it (docs/run-contract.md).

The authors' protocol for Reacher: `start_steps` uniform random actions, then pi(s) + N(0, 0.1)
clipped to the action bounds; one critic update per environment step once acting starts;
evaluation before training and every `eval_every` steps with the deterministic policy, 10 episodes
in a separate environment seeded with seed + 100 (re-seeded at every evaluation, so every
evaluation sees the same 10 episodes, as in the authors' `eval_policy`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import platform
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from td3core import checkpoint as ckpt
from td3core.agent import TD3Agent
from td3core.buffer import ReplayBuffer
from td3core.config import SCHEDULE_FIELDS, TD3Config, measurement_due, seed_spec
from td3core.envs import Env
from td3core.runtime import choose_precision, cpu_kind, resolve_device

CHECKPOINT_FORMAT = 2
# Hyper-parameters that may differ between a checkpoint and the command that resumes it: they
# change when the run ends or how often it saves, not what it computed so far.
RESUMABLE_CHANGES = {"total_steps", "checkpoint_every", *SCHEDULE_FIELDS}
SEED = "{seed}"  # the placeholder of a group's --out (and --fixed-actor) path


@dataclass
class RunOptions:
    """How to run, as opposed to what to compute (never part of a run's identity)."""

    out: Path
    """Folder of the final outputs; for a group, a path with {seed} (one folder per member)."""
    checkpoint: Path | None = None
    """Checkpoint file; default out/checkpoint.pt, for a group checkpoint-seeds<seeds>.pt beside the member folders."""
    threads: int = 1
    """torch intra-op threads (1 lets two jobs share two cores)."""
    device: str = "auto"
    """auto (CUDA when present), cpu or cuda."""
    fixed_actor: Path | None = None
    """Fixed-policy mode: this actor.pt ({seed} per member) is loaded and never trained; only critics learn."""
    log_every: int = 2500
    """Progress line period in steps."""
    restart: bool = False
    """Discard an incompatible checkpoint instead of refusing to run."""
    live_view: bool = True
    """Write TensorBoard scalars into each run folder's tensorboard/ while it trains (td3core/live.py)."""

    def member_out(self, seed: int) -> Path:
        return Path(str(self.out).replace(SEED, str(seed)))

    def member_fixed_actor(self, seed: int) -> Path | None:
        return Path(str(self.fixed_actor).replace(SEED, str(seed))) if self.fixed_actor else None

    def checkpoint_path(self, seeds: list[int]) -> Path:
        if self.checkpoint:
            return Path(self.checkpoint)
        if SEED not in str(self.out):
            return Path(self.out) / "checkpoint.pt"
        # The deepest folder above every member folder: where the group's one checkpoint lives.
        parts = Path(self.out).parts
        base = Path(*parts[: next(i for i, p in enumerate(parts) if SEED in p)] or ["."])
        return base / f"checkpoint-seeds{seed_spec(seeds)}.pt"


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


@dataclass
class History:
    """What one member has produced so far; saved in checkpoints so a resumed run writes it all."""

    evaluations: list[list] = field(default_factory=list)  # step, mean, std, returns
    values: list[list] = field(default_factory=list)  # step, kind, value
    timings: list[list] = field(default_factory=list)  # step, elapsed_s
    diverged_step: int | None = None
    measurement_s: float = 0.0  # this member's share of the group's value-measurement seconds
    measurement_copy_steps: int = 0  # and of the simulator copy-steps those measurements took
    finished: bool = False  # outputs written (diverged, or the group reached total_steps)


class Group:
    """The state of K runs trained together: agent, replay buffer, environments, random streams, history."""

    def __init__(self, cfg: TD3Config, seeds: list[int], device: torch.device, fixed_actors: list[Path] | None):
        self.cfg, self.seeds, self.device = cfg, list(seeds), device
        self.fixed = fixed_actors is not None
        self.envs = [Env(cfg.env_id) for _ in seeds]
        self.eval_envs = [Env(cfg.env_id) for _ in seeds]
        env = self.envs[0]
        self.agent = TD3Agent(cfg, seeds, env.obs_dim, env.act_dim, env.max_action, device, fixed_actor=self.fixed)
        for k, path in enumerate(fixed_actors or []):
            self.agent.load_fixed_actor(k, torch.load(path, map_location=device, weights_only=True))
        self.buffer = ReplayBuffer(
            len(seeds),
            env.obs_dim,
            env.act_dim,
            env.model.nq,
            env.model.nv,
            min(cfg.buffer_size, max(cfg.total_steps, 1)),
        )
        # Per member: exploration noise and minibatch indices (the agent holds the smoothing noise).
        self.rngs = [np.random.default_rng(s) for s in seeds]
        self.obs = np.stack([e.reset(seed=s) for e, s in zip(self.envs, seeds)])
        self.histories = [History() for _ in seeds]
        self.step = 0

    @property
    def members(self) -> int:
        return len(self.seeds)

    def active(self) -> list[int]:
        return [k for k, h in enumerate(self.histories) if not h.finished]

    def state_dict(self) -> dict:
        return {
            "seeds": self.seeds,
            "step": self.step,
            "agent": self.agent.state_dict(),
            "buffer": self.buffer.state_dict(),
            "rngs": [r.bit_generator.state for r in self.rngs],
            "envs": [e.get_state() for e in self.envs],
            "histories": [h.__dict__ for h in self.histories],
        }

    def load_state_dict(self, s: dict) -> None:
        self.agent.load_state_dict(s["agent"])
        self.buffer.load_state_dict(s["buffer"])
        for r, state in zip(self.rngs, s["rngs"]):
            r.bit_generator.state = state
        self.obs = np.stack([e.set_state(state) for e, state in zip(self.envs, s["envs"])])
        self.histories = [History(**h) for h in s["histories"]]
        self.step = int(s["step"])

    # --- one environment step of every member, and its update ------------------------------------
    def explore_actions(self) -> np.ndarray:
        env, cfg = self.envs[0], self.cfg
        # A fixed actor acts (with exploration noise) from the first step: its critics learn its
        # own value, so uniform random start actions would only fill the buffer with another policy.
        if self.step < cfg.start_steps and not self.fixed:
            return np.stack([r.uniform(-env.max_action, env.max_action, env.act_dim) for r in self.rngs])
        noise = np.stack([r.normal(0.0, env.max_action * cfg.expl_noise, env.act_dim) for r in self.rngs])
        actions = (self.agent.act(self.obs) + noise).clip(-env.max_action, env.max_action)
        for k, h in enumerate(self.histories):
            if h.finished:  # a finished (diverged) member idles: its weights may be non-finite
                actions[k] = 0.0
        return actions

    def env_step(self, actions: np.ndarray) -> None:
        physics = [e.physics_state() for e in self.envs]
        episode_t = [e.t for e in self.envs]
        results = [e.step(a) for e, a in zip(self.envs, actions)]
        next_obs = np.stack([r[0] for r in results])
        self.buffer.add(
            self.obs,
            actions,
            [r[1] for r in results],
            next_obs,
            [r[2] for r in results],
            [p[0] for p in physics],
            [p[1] for p in physics],
            episode_t,
        )
        for k, (e, (_, _, terminated, truncated)) in enumerate(zip(self.envs, results)):
            if terminated or truncated:
                next_obs[k] = e.reset()
        self.obs = next_obs
        self.step += 1

    def update(self) -> None:
        self.agent.update(self.buffer.sample(self.rngs, self.cfg.batch_size, self.device))

    # --- measurements ---------------------------------------------------------------------------
    def evaluate(self) -> list[list[float]]:
        """Per member: undiscounted returns of eval_episodes deterministic episodes, the same every call.

        The members' episodes run in lock-step (one batched policy call per step); a member whose
        episode has ended waits for the others.
        """
        returns = [[] for _ in self.seeds]
        obs = np.stack([e.reset(seed=s + 100) for e, s in zip(self.eval_envs, self.seeds)])
        for ep in range(self.cfg.eval_episodes):
            if ep:
                obs = np.stack([e.reset() for e in self.eval_envs])
            totals, done = np.zeros(self.members), np.zeros(self.members, bool)
            while not done.all():
                actions = self.agent.act(obs)
                for k, e in enumerate(self.eval_envs):
                    if not done[k]:
                        obs[k], reward, terminated, truncated = e.step(actions[k])
                        totals[k] += reward
                        done[k] = terminated or truncated
            for k in range(self.members):
                returns[k].append(float(totals[k]))
        return returns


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


def file_sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def config_differences(saved: dict, cfg: TD3Config, ignore=RESUMABLE_CHANGES) -> list[str]:
    now = cfg.to_dict()
    return [f"{k} (saved {saved.get(k)!r}, now {now[k]!r})" for k in now if k not in ignore and saved.get(k) != now[k]]


def save_checkpoint(path: Path, group: Group, opts: RunOptions, elapsed_s: float) -> None:
    """Everything a killed group needs to go on as if uninterrupted (load_checkpoint reads it back)."""
    ckpt.save_torch(
        path,
        {
            "format": CHECKPOINT_FORMAT,
            "config": group.cfg.to_dict(),
            "group": group.state_dict(),
            "fixed_actor": str(opts.fixed_actor) if opts.fixed_actor else None,
            "elapsed_s": elapsed_s,
        },
    )


def load_checkpoint(path: Path, cfg: TD3Config, seeds: list[int], opts: RunOptions, log) -> dict | None:
    """The checkpoint's state when it can resume this command; None when there is none (or --restart)."""
    if not path.exists():
        return None
    try:
        state = ckpt.load_checkpoint(path)
        if state.get("format") != CHECKPOINT_FORMAT:
            raise ckpt.CheckpointError(
                f"checkpoint {str(path)!r} has format {state.get('format')!r}, this td3core writes {CHECKPOINT_FORMAT}"
            )
        diffs = config_differences(state["config"], cfg, RESUMABLE_CHANGES | {"seed", *_unchecked(cfg)})
        if state["fixed_actor"] != (str(opts.fixed_actor) if opts.fixed_actor else None):
            diffs.append(f"fixed_actor (checkpoint {state['fixed_actor']!r}, now {str(opts.fixed_actor)!r})")
        extra = sorted(set(state["group"]["seeds"]) - set(seeds))
        if extra:
            diffs.append(f"seeds (checkpoint holds {seed_spec(extra)}, not asked for now)")
        if diffs:
            raise ckpt.CheckpointError(
                f"checkpoint {str(path)!r} was made with other hyper-parameters: " + "; ".join(diffs)
            )
    except ckpt.CheckpointError as e:
        if not opts.restart:
            raise ckpt.CheckpointError(
                f"{e}. Nothing was changed; delete it or pass --restart to start over."
            ) from None
        log(f"WARNING: {e}; starting over (--restart)")
        path.rename(path.with_name(path.name + ".discarded"))
        return None
    return state


def _unchecked(cfg: TD3Config) -> set[str]:
    """Saved settings that the command does not fix: with precision auto, a run keeps the one it chose."""
    return {"precision"} if cfg.precision == "auto" else set()


def resolve_precision(cfg: TD3Config, device: torch.device, state: dict | None) -> tuple[TD3Config, str]:
    """precision auto made concrete, and why: a resumed group keeps its checkpoint's (so that it computes
    what it would have uninterrupted, on any machine), a new one takes the device's faster path."""
    if cfg.precision != "auto":
        return cfg, "asked for"
    if state is not None:
        precision, why = state["config"]["precision"], "auto: the checkpoint's"
    else:
        precision, why = choose_precision(device)
        why = f"auto: {why}"
    return dataclasses.replace(cfg, precision=precision), why


def finished_members(cfg: TD3Config, seeds: list[int], opts: RunOptions) -> list[int]:
    """The seeds whose run folder already holds a finished run of this configuration (run.json).

    A finished run made with other hyper-parameters is an error naming them: it is never overwritten.
    """
    done = []
    for s in seeds:
        run_json = opts.member_out(s) / "run.json"
        if not run_json.exists():
            continue
        try:
            info = json.loads(run_json.read_text())
            saved, fixed = info["config"], info.get("fixed_actor")
        except (OSError, ValueError, KeyError, TypeError) as e:
            raise ValueError(f"out: {str(run_json)!r} cannot be read ({e}); remove it to train again") from None
        ignore = {"checkpoint_every", *SCHEDULE_FIELDS, *_unchecked(cfg)}  # a schedule never changes training
        diffs = config_differences(saved, dataclasses.replace(cfg, seed=s), ignore)
        member_fixed = str(opts.member_fixed_actor(s)) if opts.fixed_actor else None
        if fixed != member_fixed:
            diffs.append(f"fixed_actor (saved {fixed!r}, now {member_fixed!r})")
        elif fixed and info.get("fixed_actor_sha256") != file_sha256(opts.member_fixed_actor(s)):
            continue  # the fixed actor has changed since: that run is stale and is trained again
        if diffs:
            raise ValueError(
                f"out: {str(run_json.parent)!r} already holds a finished run made with other "
                f"hyper-parameters: {'; '.join(diffs)}; remove it to train again"
            )
        done.append(s)
    return done


def train(cfg: TD3Config, seeds: list[int], opts: RunOptions, log: Callable[[str], None] = print) -> list[dict]:
    """Train (or resume) the runs of `seeds` as one group and write each one's outputs; returns their run.json.

    Members whose run folder already holds this configuration's finished run are not retrained (so
    a group rerun after one run's files were deleted trains that run alone); a checkpoint of the
    group, when there is one, decides the members instead.
    """
    group_seeds = list(seeds)
    device = resolve_device(opts.device)
    path = opts.checkpoint_path(group_seeds)
    state = load_checkpoint(path, cfg, group_seeds, opts, log)
    requested = cfg  # precision auto: finished runs keep the precision they chose
    cfg, precision_choice = resolve_precision(cfg, device, state)
    log(
        f"seeds {seed_spec(group_seeds)}: {cfg.method} on {cfg.env_id}, {device}"
        f"{f' ({cpu_kind()})' if device.type == 'cpu' else ''}, precision {cfg.precision} ({precision_choice})"
    )
    if state is not None:
        seeds = list(state["group"]["seeds"])
    else:
        done = finished_members(requested, group_seeds, opts)
        if done:
            log(f"seeds {seed_spec(done)}: finished runs of this configuration found; not retrained")
        seeds = [s for s in group_seeds if s not in done]
    if not seeds:
        log("every run of the group has finished: nothing to do")
        return []
    fixed = [opts.member_fixed_actor(s) for s in seeds] if opts.fixed_actor else None
    group = Group(cfg, seeds, device, fixed)
    timer, resumed_from = Timer(), None
    if state is not None:
        group.load_state_dict(state["group"])
        timer, resumed_from = Timer(float(state["elapsed_s"])), group.step
        log(f"resumed from {path} at step {group.step}")
    run = {"path": path, "precision_choice": precision_choice, "group_seeds": group_seeds, "resumed_from": resumed_from}
    return Trainer(group, opts, timer, log, **run).run()


class Timer:
    """Wall time of a group across resumes, and how it splits: learning steps, their updates, measurements."""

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


class Trainer:
    """The schedule of one group's training: every step acts, stores and updates; what is due then runs.

    The things a step can make due (a divergence check, a value measurement, an evaluation, a
    progress line, a checkpoint) are methods of their own; `run` is the schedule.
    """

    def __init__(
        self, group: Group, opts: RunOptions, timer: Timer, log, *, path, precision_choice, group_seeds, resumed_from
    ):
        self.group, self.cfg, self.opts, self.timer, self.log = group, group.cfg, opts, timer, log
        self.path, self.precision_choice = path, precision_choice
        self.group_seeds, self.resumed_from = group_seeds, resumed_from
        self.start_step = group.step
        self.infos: dict[int, dict] = {}
        self.meter = None
        if self.cfg.measure_every or self.cfg.measure_final:
            from td3core.values import ValueMeter

            self.meter = ValueMeter(group.envs[0], group.members, self.cfg.true_value_rollouts)
        self.live = None
        if opts.live_view:
            from td3core.live import LiveView

            self.live = LiveView([opts.member_out(s) for s in group.seeds], resumed_from)
        self.last_log = (time.perf_counter(), group.step)

    def run(self) -> list[dict]:
        g, cfg = self.group, self.cfg
        if g.step == 0:
            self.evaluate(g.active())
        while g.step < cfg.total_steps and g.active():
            self.act_store_update()
            step, last = g.step, g.step == cfg.total_steps
            diverged = self.diverged() if step % 1000 == 0 or last else []
            if self.meter and measurement_due(cfg.measure_every, cfg.measure_final, step, cfg.total_steps):
                self.measure([k for k in g.active() if k not in diverged])
            if step % cfg.eval_every == 0 or last:
                self.evaluate(g.active())
            elif diverged:  # a diverged run ends with an evaluation, as every run does
                self.evaluate(diverged)
            for k in diverged:
                self.finish(k)
            if step % self.opts.log_every == 0 or last:
                self.progress()
            if cfg.checkpoint_every and step % cfg.checkpoint_every == 0 and not last and g.active():
                self.save_checkpoint()
        for k in g.active():
            self.finish(k)
        self.path.unlink(missing_ok=True)
        self.done()
        return [self.infos[k] for k in range(g.members)]

    def save_checkpoint(self) -> None:
        if self.live:  # what the view shows up to the checkpoint survives a kill, as the checkpoint does
            self.live.flush()
        save_checkpoint(self.path, self.group, self.opts, self.timer.elapsed())

    def act_store_update(self) -> None:
        """One environment step of every member, and the update when it was a learning step."""
        g = self.group
        tick = time.perf_counter()
        g.env_step(g.explore_actions())
        if g.step > self.cfg.start_steps:
            tock = time.perf_counter()
            g.update()
            self.timer.learning_step(tick, tock, time.perf_counter())

    def diverged(self) -> list[int]:
        """Active members whose latest |Q| is non-finite or past the bound: recorded, to be finished."""
        g, out = self.group, []
        q = g.agent.last_q_abs_max()
        for k in g.active():
            if not math.isfinite(q[k]) or q[k] > self.cfg.divergence_bound:
                g.histories[k].diverged_step = g.step
                out.append(k)
                self.log(
                    f"seed {g.seeds[k]}: step {g.step}: diverged (max |Q| of the latest batch = "
                    f"{q[k]:.3g} > {self.cfg.divergence_bound:g})"
                )
        return out

    def evaluate(self, members: list[int]) -> None:
        g = self.group
        returns = g.evaluate()
        for k in members:
            rs = returns[k]
            g.histories[k].evaluations.append([g.step, float(np.mean(rs)), float(np.std(rs)), rs])
            g.histories[k].timings.append([g.step, self.timer.elapsed()])
            if self.live:
                self.live.evaluation(k, g.step, float(np.mean(rs)))

    def measure(self, members: list[int]) -> None:
        if not members:
            return
        g, final = self.group, self.group.step == self.cfg.total_steps
        # Their own random streams, so measuring never changes what training does.
        rngs = [np.random.default_rng([s, g.step, 0x7D3]) for s in g.seeds]
        tick, copy_steps = time.perf_counter(), self.meter.sim.steps_taken
        kinds = self.meter.measure(g.agent, g.buffer, self.cfg, rngs, final)
        seconds, copy_steps = time.perf_counter() - tick, self.meter.sim.steps_taken - copy_steps
        for k in members:
            h = g.histories[k]
            h.values += [[g.step, kind, v] for kind, v in kinds[k].items()]
            # Each member's share of the group's measurement: what study_cost.py plans with.
            h.measurement_s += seconds / g.members
            h.measurement_copy_steps += copy_steps // g.members
            if self.live:
                self.live.measurement(k, g.step, kinds[k])
        # Its cost shows in the log: on tasks without a batched simulator it is minutes per group.
        self.log(f"step {g.step}: value measurement{' (final)' if final else ''} in {seconds:.1f} s")

    def finish(self, k: int) -> None:
        """Write member k's run folder."""
        g = self.group
        info = run_info(self, k)
        write_outputs(self.opts.member_out(g.seeds[k]), g.agent, k, g.histories[k], info)
        g.histories[k].finished = True
        self.infos[k] = info
        if self.live:
            self.live.close(k)

    def progress(self) -> None:
        now, (then, then_step) = time.perf_counter(), self.last_log
        sps = (self.group.step - then_step) / max(now - then, 1e-9)
        self.last_log = (now, self.group.step)
        self.log(_progress(self.group, self.group.step, sps))
        if self.live:
            self.live.speed(self.group.active(), self.group.step, sps * self.group.members)

    def done(self) -> None:
        g = self.group
        finals = [g.histories[k].evaluations[-1][1] for k in range(g.members)]
        self.log(
            f"done: {g.step} steps of {g.members} member(s) in {self.timer.elapsed() / 60:.1f} min, "
            f"final eval mean {np.mean(finals):.2f} (per seed: {', '.join(f'{f:.2f}' for f in finals)})"
        )


def run_info(trainer: Trainer, k: int) -> dict:
    """Member k's run.json (docs/run-contract.md): what it is, what it cost, where and how it ran."""
    g, cfg, opts, t = trainer.group, trainer.cfg, trainer.opts, trainer.timer
    seed, hist = g.seeds[k], g.histories[k]
    return {
        "method": cfg.method,
        "seed": seed,
        "config": dataclasses.replace(cfg, seed=seed).to_dict(),
        "versions": versions(),
        "completed_steps": g.step,
        "total_seconds": round(t.elapsed(), 3),
        "steps_per_second": round((g.step - trainer.start_step) / max(t.this_process(), 1e-9), 2),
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
        "resumed_from": trainer.resumed_from,
        "device": str(g.device),
        "threads": torch.get_num_threads(),
        "precision": cfg.precision,
        "precision_choice": trainer.precision_choice,
        "cpu": str(cpu_kind()),
        "fixed_actor": str(opts.member_fixed_actor(seed)) if opts.fixed_actor else None,
        # What the fixed actor held: a run whose actor file has changed since is stale.
        "fixed_actor_sha256": file_sha256(opts.member_fixed_actor(seed)) if opts.fixed_actor else None,
        # The process this run was trained in: its members (the seeds trained together), and the
        # group the command asked for (members already finished are not retrained).
        "group": {"seeds": g.seeds, "members": g.members, "requested_seeds": trainer.group_seeds},
        "command": " ".join(sys.argv),
    }


def _progress(group: Group, step: int, sps: float) -> str:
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
