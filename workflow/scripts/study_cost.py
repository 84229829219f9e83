"""What a scale of the study costs, before running it.

    python workflow/scripts/study_cost.py --scale paper [--cores 2] [--per-experiment]

Prints the number of training runs after de-duplication (a run shared by several figures counts
once), the groups they train in (one job, one process, one core each: the seeds of one
configuration, at most scales.<scale>.group_seeds), the total environment steps and the estimated
core-hours. The cost is counted in learning steps: the steps after a run's start steps, each of
which updates the networks. The start steps (uniform random actions, no update: 25,000 of a
locomotion run, 1,000 of Reacher's) run some 20x faster and are counted as free. Throughput, in
learning member-steps per core-second: measured from finished runs under results/runs/ (their
run.json: a group's K members share its process, so each counts its learning steps over its wall
time / K; evaluation and value measurement included), else the documented default of
study_grid.DEFAULT_STEPS_PER_SECOND (180 steps/s on one core, a single run's rate: groups are at
least as fast per member). The wall time on N cores is the larger of core-hours / N and the
longest group. Critic-only runs of the fixed-policy experiment are counted at the full step
cost (an upper bound).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import study_grid  # noqa: E402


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
            reacher = study_grid.is_reacher(info["config"]["env_id"])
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
            rates[reacher] = (study_grid.DEFAULT_MEASUREMENT_US[reacher] * 1e-6, "the planning default")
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
                if study_grid.is_reacher(r.env) == reacher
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
        return study_grid.DEFAULT_STEPS_PER_SECOND, f"the planning default (no finished runs under {results}/runs)"
    return sps, f"measured in {n} finished run(s) under {results}/runs"


def run_seconds(config: dict, run: study_grid.Run, periods, scale: str, sps: float, per_copy_step: dict) -> tuple:
    """(training, measurement) core-seconds of one run."""
    copy_steps = measurement_copy_steps(config, run, periods, scale)
    return learning_steps(config, run, scale) / sps, copy_steps * per_copy_step[study_grid.is_reacher(run.env)]


def announcement(
    config: dict, presets: dict, parallel: int, results: Path = Path("results"), planned: set | None = None
) -> str:
    """What the workflow prints before its first job: scale, runs, estimated wall time, and the
    finished runs that lack measurements an experiment now reads.

    Runs whose run.json exists are finished; the others are costed at their full step count and
    measurements, in their groups, on `parallel` jobs of one core each (the wall time is at least the
    longest group). planned: the training rules this invocation runs (Group.rule_name), so that
    naming one figure costs what it trains; None: every group of the scale.
    """
    scale = config["scale"]
    groups = study_grid.study_groups(config, presets, scale)
    runs = [r for g in groups for r in g.runs]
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
    text = (
        f"td3-reacher: the study at scale {scale}: {len(runs)} training runs in {n_groups} groups, "
        f"{sum(r.steps for r in runs):,} environment steps; {finished} finished, {todo_text}: "
        f"about {wall} wall on {parallel} parallel job(s) ({(train_s + measure_s) / 3600:,.1f} core-hours: "
        f"{train_s / 3600:,.1f} training at {sps:.0f} learning member-steps/s per core, {source}; "
        f"{measure_s / 3600:,.1f} value measurements at {reacher_us:.0f} us per Reacher copy-step, {rates[True][1]}).\n"
        "td3-reacher: not the scale you meant? Stop now (Ctrl-C) and choose one with "
        f"--config scale={'|'.join(study_grid.SCALES)}."
    )
    missing = study_grid.missing_measurements(config, presets, scale)
    if missing:
        named = "; ".join(f"{r.dir} (steps {', '.join(map(str, s))})" for r, s in list(missing.items())[:5])
        more = f" and {len(missing) - 5} more" if len(missing) > 5 else ""
        text += (
            f"\ntd3-reacher: WARNING: {len(missing)} finished run(s) lack value measurements that an experiment now "
            f"reads, and are not retrained for them: {named}{more}. Their exhibits draw without those points; "
            "delete a run's folder to train it again with them."
        )
    return text


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scale", choices=study_grid.SCALES, help="default: config.yaml's scale")
    p.add_argument("--config", type=Path, default=study_grid.CONFIG, help="default: config.yaml")
    p.add_argument(
        "--results",
        type=Path,
        default=Path("results"),
        help="folder with finished runs to measure throughput from (default results/)",
    )
    p.add_argument("--steps-per-second", type=float, help="override the throughput per core")
    p.add_argument("--measurement-us", type=float, help="override the cost of a Reacher copy-step (microseconds)")
    p.add_argument("--cores", type=int, default=2, help="cores for the wall-time estimate (default 2)")
    p.add_argument("--per-experiment", action="store_true", help="also list each experiment")
    args = p.parse_args(argv)

    try:
        config = study_grid.load_config(args.config, scale=args.scale)
    except study_grid.ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    scale = config["scale"]
    c = cost(config, study_grid.load_presets(), scale)
    sps, source = throughput(args.results, args.steps_per_second)
    train_h = c["learning_steps"] / sps / 3600
    rates = measurement_rates(args.results)
    if args.measurement_us:
        rates[True] = (args.measurement_us * 1e-6, "given with --measurement-us")
    measure_h = sum(c["measurement_copy_steps"][k] * rates[k][0] for k in (True, False)) / 3600
    print(
        f"scale {scale}: {c['runs']} runs after de-duplication "
        f"({c['cells']} experiment cells; {c['train_runs']} training runs"
        + (f" + {c['fixed_policy_runs']} fixed-policy critic runs" if c["fixed_policy_runs"] else "")
        + f"), trained in {c['groups']} groups (jobs)"
    )
    print(f"  environment steps: {c['steps']:,} ({c['learning_steps']:,} learning steps, after the start steps)")
    print(f"  training: {train_h:,.1f} core-hours at {sps:.0f} learning member-steps/s per core, {source}")
    kinds = [(True, "Reacher"), (False, "other tasks")]
    per_kind = ", ".join(
        f"{name} {c['measurement_copy_steps'][k]:,} copy-steps at {1e6 * rates[k][0]:.0f} us ({rates[k][1]})"
        for k, name in kinds
        if c["measurement_copy_steps"][k]
    )
    print(f"  value measurements: {c['measurements']:,}, {measure_h:,.1f} core-hours ({per_kind or 'none'})")
    total_h = train_h + measure_h
    print(
        f"  estimated cost: {total_h:,.1f} core-hours; about {total_h / args.cores:,.1f} h wall on {args.cores} cores"
    )
    if args.per_experiment:
        print("  per experiment (runs shared between experiments are listed under each):")
        for name, e in c["per_experiment"].items():
            print(f"    {name:24s} {e['cells']:4d} cells {e['runs']:4d} runs {e['steps']:>13,} steps")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
