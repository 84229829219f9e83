"""What a scale of the study costs, before running it.

    python workflow/tools/study_cost.py --scale paper [--cores 2] [--per-experiment]   # its command line

Prints the number of training runs after de-duplication (a run shared by several figures counts
once), the groups they train in (one job, one process, one core each: the seeds of one
configuration, at most scales.<scale>.group_seeds), the total environment steps and the estimated
core-hours. The cost is counted in learning steps: the steps after a run's start steps, each of
which updates the networks. The start steps (uniform random actions, no update: 25,000 of a
locomotion run, 1,000 of Reacher's) run some 20x faster and are counted as free. Throughput, in
learning member-steps per core-second: measured from finished runs under results/runs/ (their
run.json: a group's K members share its process, so each counts its learning steps over its wall
time / K; evaluation and value measurement included), else the documented default of
DEFAULT_STEPS_PER_SECOND (100 steps/s on one core: fp32 runs and groups measured 45 to 160 on the
CPU kinds met, docs/performance.md). study_cost.py measures this machine instead where no run has
finished (machine_rate.py). The wall time on N cores is the larger of core-hours / N and the
longest group. Critic-only runs of the fixed-policy experiment are counted at the full step
cost (an upper bound).
"""

from __future__ import annotations

import json
from pathlib import Path

from . import study_config, study_grid, study_paths

# Planning throughput (learning member-steps per second per core) where nothing on this machine has
# measured it: the workflow's start-up estimate. fp32 runs and groups measured 45 (AMD EPYC Zen 1)
# to 160 (Zen 3) on the CPU kinds met; the scheduler's runtime hints take the slowest.
DEFAULT_STEPS_PER_SECOND = 100.0
SLOWEST_STEPS_PER_SECOND = 45.0
# Planning cost of a value measurement, in microseconds per simulator copy-step (one rollout's
# environment step), {is Reacher: us}, where no finished run has measured it. Reacher's rollouts step
# in C in lock-step: 26 us measured on an AMD EPYC, 62 on an Intel Xeon Skylake-SP
# (benchmarks/value_measurement.py). Other tasks step through gymnasium one copy at a time: 100 us
# is the locomotion scale's ~10 s per member-measurement (200 rollouts x 500 steps) on the AMD EPYC.
DEFAULT_MEASUREMENT_US = {True: 30.0, False: 100.0}


def start_steps(config: dict, run: study_grid.Run, scale: str) -> int:
    """The run's start steps: the scale's setting, else its method's preset on its task."""
    given = config["scales"][scale].get("start_steps")
    method = run.method.removeprefix("fixed-")
    return int(given if given is not None else study_grid.load_presets(run.env)[method]["start_steps"])


def learning_steps(config: dict, run: study_grid.Run, scale: str) -> int:
    return max(0, run.steps - start_steps(config, run, scale))


def _finished_runs(results: Path):
    for path in results.glob("runs/**/run.json"):
        try:
            yield json.loads(path.read_text())
        except (OSError, ValueError):
            continue


def measured_throughput(results: Path):
    """(learning member-steps per core-second, number of runs) from finished runs' run.json, or (None, 0).

    A member's core-seconds are its group's wall time / K, less its share of the value measurements
    (counted apart, measured_measurement_cost), where its run.json records them."""
    steps = seconds = 0.0
    n = 0
    for info in _finished_runs(results):
        try:
            s = float(info["completed_steps"]) - float(info["config"].get("start_steps", 0))
            members = int((info.get("group") or {}).get("members", 1))  # runs sharing its process
            t = float(info["total_seconds"]) / members - float((info.get("measurements") or {}).get("seconds", 0))
        except (ValueError, KeyError, TypeError, ZeroDivisionError):
            continue
        if s > 0 and t > 0:
            steps, seconds, n = steps + s, seconds + t, n + 1
    return (steps / seconds, n) if n else (None, 0)


def measured_measurement_cost(results: Path) -> dict[bool, tuple[float, int]]:
    """{is Reacher: (seconds per simulator copy-step, number of runs)} from finished runs' run.json."""
    totals: dict[bool, list[float]] = {}
    for info in _finished_runs(results):
        m = info.get("measurements") or {}
        try:
            seconds, copy_steps = float(m["seconds"]), float(m["copy_steps"])
            reacher = study_paths.is_reacher(info["config"]["env_id"])
        except (KeyError, TypeError, ValueError):
            continue
        if seconds > 0 and copy_steps > 0:
            t = totals.setdefault(reacher, [0.0, 0.0, 0])
            t[0], t[1], t[2] = t[0] + seconds, t[1] + copy_steps, t[2] + 1
    return {k: (s / c, int(n)) for k, (s, c, n) in totals.items()}


def measurement_copy_steps(config: dict, run: study_grid.Run, periods, scale: str) -> int:
    """Simulator copy-steps of a run's value measurements: rollouts x horizon each, twice at the last step."""
    m = config["scales"][scale]["measurement"]  # the schema's defaults filled in (load_config, the Snakefile)
    per_set = int(m["true_value_rollouts"]) * int(m["true_value_horizon"])
    steps = study_grid.td3core.config.measurement_steps(periods, True, run.steps)
    return sum(per_set * (2 if s == run.steps else 1) for s in steps)


def measurement_rates(results: Path) -> dict[bool, tuple[float, str]]:
    """{is Reacher: (seconds per copy-step on a task of that kind, where that number comes from)}, from
    one pass over the finished runs."""
    measured = measured_measurement_cost(results)
    rates = {}
    for reacher in (True, False):
        if reacher in measured:
            rates[reacher] = (measured[reacher][0], f"measured in {measured[reacher][1]} finished run(s)")
        else:
            rates[reacher] = (DEFAULT_MEASUREMENT_US[reacher] * 1e-6, "the planning default")
    return rates


def measurement_rate(results: Path, reacher: bool) -> tuple[float, str]:
    """(seconds per copy-step on a task of this kind, where that number comes from)."""
    return measurement_rates(results)[reacher]


def cost(config: dict, presets: dict, scale: str) -> dict:
    train = study_grid.study_runs(config, presets, scale, kind="train")
    fixed = study_grid.study_runs(config, presets, scale, kind="fixed_policy")
    cells = {n: study_grid.experiment_members(config, n, presets, scale) for n in study_grid.experiment_names(config)}
    periods = study_grid.run_periods(config, presets, scale)
    measure_at = study_grid.td3core.config.measurement_steps
    return {
        "groups": len(study_grid.study_groups(config, presets, scale)),
        "measurements": sum(len(measure_at(periods[r], True, r.steps)) for r in train + fixed),
        # Simulator copy-steps of those measurements, by task kind (Reacher: batched in C).
        "measurement_copy_steps": {
            reacher: sum(
                measurement_copy_steps(config, r, periods[r], scale)
                for r in train + fixed
                if study_paths.is_reacher(r.env) == reacher
            )
            for reacher in (True, False)
        },
        "runs": len(train) + len(fixed),
        "train_runs": len(train),
        "fixed_policy_runs": len(fixed),
        "cells": sum(len(c) for c in cells.values()),
        "steps": sum(r.steps for r in train) + sum(r.steps for r in fixed),
        "learning_steps": sum(learning_steps(config, r, scale) for r in train + fixed),
        "per_experiment": {
            n: {"cells": len(c), "runs": len({m.run for m in c}), "steps": sum(r.steps for r in {m.run for m in c})}
            for n, c in cells.items()
        },
    }


def throughput(results: Path, steps_per_second: float | None = None) -> tuple[float, str]:
    """(steps per second per core, where that number comes from)."""
    if steps_per_second:
        return steps_per_second, "given with --steps-per-second"
    sps, n = measured_throughput(results)
    if sps is None:
        return DEFAULT_STEPS_PER_SECOND, f"the planning default (no finished runs under {results}/runs)"
    return sps, f"measured in {n} finished run(s) under {results}/runs"


def run_seconds(config: dict, run: study_grid.Run, periods, scale: str, sps: float, per_copy_step: dict) -> tuple:
    """(training, measurement) core-seconds of one run."""
    copy_steps = measurement_copy_steps(config, run, periods, scale)
    return learning_steps(config, run, scale) / sps, copy_steps * per_copy_step[study_paths.is_reacher(run.env)]


def announcement(
    config: dict,
    presets: dict,
    parallel: int,
    results: Path = Path("results"),
    planned: set | None = None,
    tables_from: str | None = None,
    shipped: dict[str, dict[str, str]] | None = None,
) -> str:
    """What the workflow prints before its first job: scale, runs, estimated wall time, and the
    finished runs that lack measurements an experiment now reads.

    Runs whose run.json exists are finished; the others are costed at their full step count and
    measurements, in their groups, on `parallel` jobs of one core each (the wall time is at least the
    longest group). planned: the training rules this invocation runs (Group.rule_name), so that
    naming one figure costs what it trains; None: every group of the scale. shipped: the runs the
    tables of tables_from hold (shipped_runs.shipped), counted as in, never as work.
    """
    from . import shipped_runs

    scale = config["scale"]
    shipped = shipped or {}
    held = set().union(*shipped.values())
    groups = study_grid.study_groups(config, presets, scale, finished=held)
    runs = [r for g in groups for r in g.runs]
    periods = study_grid.run_periods(config, presets, scale)
    in_tables = [r for r in periods if r.dir in held]
    finished, n_groups = sum(Path(r.dir, "run.json").exists() for r in runs), len(groups)
    subset = planned is not None and {g.rule_name for g in groups} - set(planned)
    if subset:
        groups = [g for g in groups if g.rule_name in planned]
    sps, source = throughput(results)
    rates = measurement_rates(results)
    per_copy_step = {k: v[0] for k, v in rates.items()}
    # Core-seconds left per group (training, measurement): a group's job trains its unfinished members.
    todo = [
        [
            run_seconds(config, r, g.measure_every, scale, sps, per_copy_step)
            for r in g.runs
            if not Path(r.dir, "run.json").exists()
        ]
        for g in groups
    ]
    per_group = [sum(a + b for a, b in t) for t in todo]
    train_s, measure_s = (sum(x[i] for t in todo for x in t) for i in (0, 1))
    n_todo = sum(len(t) for t in todo)
    parallel = max(1, int(parallel))
    wall_h = max(sum(per_group) / parallel, max(per_group, default=0)) / 3600
    wall = f"{wall_h:,.1f} h" if wall_h >= 1 else f"{wall_h * 60:.0f} min"
    reacher_us = 1e6 * per_copy_step[True]
    # What this invocation trains: the scale's groups, or those its targets need.
    todo_text = f"{n_todo} to train" + (f" for this invocation's targets ({len(groups)} group(s))" if subset else "")
    steps = f"{sum(r.steps for r in runs + in_tables):,} environment steps"
    if tables_from:  # the shipped runs are in; the others are grouped as the workflow trains them
        whole = (
            f"{len(runs) + len(in_tables)} training runs, {steps}; {len(in_tables)} in the shipped tables of"
            f" {tables_from}, the other {len(runs)} in {n_groups} groups:"
        )
    else:
        whole = f"{len(runs)} training runs in {n_groups} groups, {steps};"
    text = (
        f"td3-reacher: the study at scale {scale}: {whole} {finished} finished, {todo_text}: "
        f"about {wall} wall on {parallel} parallel job(s) ({(train_s + measure_s) / 3600:,.1f} core-hours: "
        f"{train_s / 3600:,.1f} training at {sps:.0f} learning member-steps/s per core, {source}; "
        f"{measure_s / 3600:,.1f} value measurements at {reacher_us:.0f} us per Reacher copy-step, {rates[True][1]}).\n"
        "td3-reacher: not the scale you meant? Stop now (Ctrl-C) and choose one with "
        f"--config scale={'|'.join(study_config.SCALES)}."
    )
    missing = study_grid.missing_measurements(config, presets, scale)
    if missing:
        text += (
            f"\ntd3-reacher: WARNING: {len(missing)} finished run(s) lack value measurements that an experiment now "
            f"reads, and are not retrained for them: {_lacking(missing)}. Their exhibits draw without those points; "
            "delete a run's folder to train it again with them."
        )
    lacking = shipped_runs.missing_measurements(tables_from, shipped, periods) if tables_from else {}
    if lacking:
        text += (
            f"\ntd3-reacher: WARNING: {len(lacking)} shipped run(s) in {tables_from} lack value measurements that an"
            f" experiment now reads: {_lacking(lacking)}. Their exhibits draw without those points; build without"
            " tables_from to train them again with them."
        )
    return text


def _lacking(missing: dict) -> str:
    """The first five runs with the steps each lacks, then how many more."""
    named = "; ".join(f"{r.dir} (steps {', '.join(map(str, s))})" for r, s in list(missing.items())[:5])
    return named + (f" and {len(missing) - 5} more" if len(missing) > 5 else "")
