"""Training a group of runs: which runs to train or resume (`train`), and the schedule of a step (`Trainer`).

`train` decides what a command trains: finished members are kept, a checkpoint resumes its group,
precision auto is made concrete (td3core.resume). The Trainer then drives the group (td3core.group:
the state of K runs of one configuration that differ only in seed, trained in one process; a single
run is the group of one) and writes each member's run folder exactly as a single run writes it
(td3core.outputs, docs/run-contract.md).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from td3core import products
from td3core.config import TD3Config, measurement_due, seed_spec
from td3core.group import Group
from td3core.options import RunOptions
from td3core.outputs import Provenance, Timer, progress_line, run_info, utc_now, write_outputs
from td3core.progress import ProgressFiles
from td3core.resume import finished_members, resolve_precision, resumable_state, save_checkpoint, trained_on_so_far
from td3core.runtime import code_commit, cpu_kind, machine, resolve_device


def train(cfg: TD3Config, seeds: list[int], opts: RunOptions, log: Callable[[str], None] = print) -> list[dict]:
    """Train (or resume) the runs of `seeds` as one group and write each one's outputs; returns their run.json.

    Members whose run folder already holds this configuration's finished run are not retrained (so
    a group rerun after one run's files were deleted trains that run alone); a checkpoint of the
    group, when there is one, decides the members instead.
    """
    group_seeds = list(seeds)
    device = resolve_device(opts.device)
    path = opts.checkpoint_path(group_seeds)
    state = resumable_state(path, cfg, group_seeds, opts, log)
    requested = cfg  # precision auto: finished runs keep the precision they chose
    cfg, precision_choice = resolve_precision(cfg, device, state)
    log(
        f"seeds {seed_spec(group_seeds)}: {cfg.method} on {cfg.env_id}, {device}"
        f"{f' ({cpu_kind()})' if device.type == 'cpu' else ''}, precision {cfg.precision} ({precision_choice})"
        f"{f', products {products.active()} ({opts.products_choice})' if device.type == 'cpu' else ''}"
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
    # products: the path this process multiplies on, which a resumed run keeps (td3core.products.choose).
    here = {"machine": machine(device), "products": products.active(), "commit": code_commit(), "started_at": utc_now()}
    provenance = Provenance(
        precision_choice=precision_choice,
        group_seeds=group_seeds,
        resumed_from=resumed_from,
        trained_on=trained_on_so_far(state, here, group.step, log),
    )
    return Trainer(group, opts, timer, log, checkpoint=path, provenance=provenance).run()


class Trainer:
    """The schedule of one group's training: every step acts, stores and updates; what is due then runs.

    The things a step can make due (a divergence check, a value measurement, an evaluation, a
    progress line, a checkpoint) are methods of their own; `run` is the schedule.
    """

    def __init__(self, group: Group, opts: RunOptions, timer: Timer, log, *, checkpoint: Path, provenance: Provenance):
        self.group, self.cfg, self.opts, self.timer, self.log = group, group.cfg, opts, timer, log
        self.path = checkpoint
        self.provenance = provenance  # what run.json and the checkpoints record of how the group was trained
        self.start_step = group.step
        self.infos: dict[int, dict] = {}
        self.meter = None
        if self.cfg.measure_every or self.cfg.measure_final:
            from td3core.values import ValueMeter

            self.meter = ValueMeter(group.envs[0], group.members, self.cfg.true_value_rollouts)
        self.live = None
        if opts.live_view:
            from td3core.live import LiveView

            self.live = LiveView([opts.member_out(s) for s in group.seeds], provenance.resumed_from)
        self.last_log = (time.perf_counter(), group.step)
        # progress.json in each member's folder while it trains (td3core.progress): never read back.
        folders = [opts.member_out(s) for s in group.seeds]
        resumed = provenance.resumed_from
        self.progress_files = ProgressFiles(folders, group.active(), self.cfg.total_steps, group.step, resumed)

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
            self.progress_files.update(step)
        for k in g.active():
            self.finish(k)
        self.path.unlink(missing_ok=True)
        self.done()
        return [self.infos[k] for k in range(g.members)]

    def save_checkpoint(self) -> None:
        if self.live:  # what the view shows up to the checkpoint survives a kill, as the checkpoint does
            self.live.flush()
        save_checkpoint(self.path, self.group, self.opts, self.timer.elapsed(), self.provenance.trained_on)
        self.progress_files.checkpoint(self.group.step)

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
        info = run_info(g, k, self.opts, self.timer, self.start_step, self.provenance)
        write_outputs(self.opts.member_out(g.seeds[k]), g.agent, k, g.histories[k], info)
        g.histories[k].finished = True
        self.progress_files.close(k)
        self.infos[k] = info
        if self.live:
            self.live.close(k)

    def progress(self) -> None:
        now, (then, then_step) = time.perf_counter(), self.last_log
        sps = (self.group.step - then_step) / max(now - then, 1e-9)
        self.last_log = (now, self.group.step)
        self.log(progress_line(self.group, self.group.step, sps))
        if self.live:
            self.live.speed(self.group.active(), self.group.step, sps * self.group.members)

    def done(self) -> None:
        g = self.group
        finals = [g.histories[k].evaluations[-1][1] for k in range(g.members)]
        self.log(
            f"done: {g.step} steps of {g.members} member(s) in {self.timer.elapsed() / 60:.1f} min, "
            f"final eval mean {np.mean(finals):.2f} (per seed: {', '.join(f'{f:.2f}' for f in finals)})"
        )
