"""Training a group of runs: which runs to train or resume, the schedule of a step (Trainer), run folders.

`train` decides what a command trains: finished members are kept, a checkpoint resumes its group,
precision auto is made concrete. The Trainer then drives the group (td3core.group: the state of K
runs of one configuration that differ only in seed, trained in one process; a single run is the
group of one) and writes each member's run folder exactly as a single run writes it
(docs/run-contract.md).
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
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import torch

from td3core import checkpoint as ckpt
from td3core.agent import TD3Agent
from td3core.config import SCHEDULE_FIELDS, TD3Config, measurement_due, seed_spec
from td3core.group import Group, History
from td3core.runtime import choose_precision, code_commit, cpu_kind, machine, resolve_device

# 3: the actor's parameters (and its optimiser's state) in networks.param_order, as the critic's.
CHECKPOINT_FORMAT = 3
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
    command: str | None = None
    """The command as a user types it (run.json's `command`); default: this process's own arguments."""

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


def save_checkpoint(path: Path, group: Group, opts: RunOptions, elapsed_s: float, trained_on: list[dict]) -> None:
    """Everything a killed group needs to go on as if uninterrupted (load_checkpoint reads it back)."""
    ckpt.save_torch(
        path,
        {
            "format": CHECKPOINT_FORMAT,
            "config": group.cfg.to_dict(),
            "group": group.state_dict(),
            "fixed_actor": str(opts.fixed_actor) if opts.fixed_actor else None,
            "elapsed_s": elapsed_s,
            "trained_on": trained_on,
        },
    )


def utc_now() -> str:
    """The time in UTC, to the second (run.json's started_at and finished_at)."""
    return datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")


def trained_on_so_far(state: dict | None, here: dict, step: int, log) -> list[dict]:
    """What has trained a group: each machine and td3core commit (`here`: {"machine", "commit",
    "started_at"}), with the step and the group's elapsed seconds at which it took over; `here` is
    appended when its machine or commit differs from the last. Numbers are reproducible per machine
    and code only, so a group resumed on another machine warns (its later steps match neither
    machine's uninterrupted run), and one resumed by another commit says so (they match only if
    that commit trains the same)."""
    if state is None:
        return [{**here, "from_step": 0, "from_seconds": 0.0}]
    # Checkpoints written before machines (or commits) were recorded, same format otherwise, say nothing.
    before = state.get("trained_on") or [{"machine": None, "from_step": 0, "from_seconds": 0.0}]
    last = before[-1]
    if last["machine"] == here["machine"] and last.get("commit") == here["commit"]:
        # The same machine and code go on: the entry keeps the time it first started at.
        return before
    commits = (
        f"td3core at {here['commit'] or 'no recorded commit'}; the checkpoint was written at"
        f" {last.get('commit') or 'a commit it does not record'}"
    )
    if last["machine"] != here["machine"]:
        wrote = last["machine"] or "a machine the checkpoint does not record"
        also = "" if last.get("commit") == here["commit"] else f" ({commits})"
        log(
            f"WARNING: resuming at step {step} on {here['machine']}; the checkpoint was written on {wrote}"
            f"{also}. From here on this run's numbers are not those an"
            " uninterrupted run on either machine gives (run.json records both: trained_on)"
        )
    else:
        log(f"resuming at step {step} with {commits} (run.json records both: trained_on)")
    return [*before, {**here, "from_step": step, "from_seconds": float(state["elapsed_s"])}]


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
    here = {"machine": machine(device), "commit": code_commit(), "started_at": utc_now()}
    provenance = {
        "precision_choice": precision_choice,
        "group_seeds": group_seeds,
        "resumed_from": resumed_from,
        "trained_on": trained_on_so_far(state, here, group.step, log),
    }
    return Trainer(group, opts, timer, log, checkpoint=path, **provenance).run()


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


class Trainer:
    """The schedule of one group's training: every step acts, stores and updates; what is due then runs.

    The things a step can make due (a divergence check, a value measurement, an evaluation, a
    progress line, a checkpoint) are methods of their own; `run` is the schedule.
    """

    def __init__(self, group: Group, opts: RunOptions, timer: Timer, log, *, checkpoint: Path, **provenance):
        self.group, self.cfg, self.opts, self.timer, self.log = group, group.cfg, opts, timer, log
        self.path = checkpoint
        # For run.json: why this precision, the seeds the command asked for, the step it resumed from.
        self.precision_choice, self.group_seeds = provenance["precision_choice"], provenance["group_seeds"]
        self.resumed_from, self.trained_on = provenance["resumed_from"], provenance["trained_on"]
        self.start_step = group.step
        self.infos: dict[int, dict] = {}
        self.meter = None
        if self.cfg.measure_every or self.cfg.measure_final:
            from td3core.values import ValueMeter

            self.meter = ValueMeter(group.envs[0], group.members, self.cfg.true_value_rollouts)
        self.live = None
        if opts.live_view:
            from td3core.live import LiveView

            self.live = LiveView([opts.member_out(s) for s in group.seeds], self.resumed_from)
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
        save_checkpoint(self.path, self.group, self.opts, self.timer.elapsed(), self.trained_on)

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
            # Each member's share of the group's measurement: what the workflow's cost model plans with.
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
        # UTC: when the run's first process started (null for a checkpoint from before the field) and
        # when its folder was written, so that a plan committed before a run can be seen to be.
        "started_at": trainer.trained_on[0].get("started_at"),
        "finished_at": utc_now(),
        "device": str(g.device),
        "threads": torch.get_num_threads(),
        "precision": cfg.precision,
        "precision_choice": trainer.precision_choice,
        "cpu": str(cpu_kind()),
        # Each machine that trained it and the step it took over from (one entry unless resumed elsewhere).
        "trained_on": trainer.trained_on,
        "fixed_actor": str(opts.member_fixed_actor(seed)) if opts.fixed_actor else None,
        # What the fixed actor held: a run whose actor file has changed since is stale.
        "fixed_actor_sha256": file_sha256(opts.member_fixed_actor(seed)) if opts.fixed_actor else None,
        # The process this run was trained in: its members (the seeds trained together), and the
        # group the command asked for (members already finished are not retrained).
        "group": {"seeds": g.seeds, "members": g.members, "requested_seeds": trainer.group_seeds},
        "command": opts.command or " ".join(sys.argv),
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
