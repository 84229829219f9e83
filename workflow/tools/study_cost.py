"""What a scale of the study costs, before running it, and which part of it to train next (the model:
workflow/lib/cost.py; parts: workflow/lib/parts.py).

    python workflow/tools/study_cost.py --scale paper [--cores 2] [--per-experiment]
    python workflow/tools/study_cost.py --scale paper --configfile docs/results/paper/table3.yaml \
        --next-part --hours 2 --tables-from docs/results/paper/tables

Prints the runs after de-duplication, the groups (jobs) they train in, the environment steps and
the estimated core-hours of training and of value measurements, and the wall time on N cores. The
rate is, in this order: --steps-per-second; the finished runs under results/runs; a probe of each
method on this machine (machine_rate.py: under a minute, both cores busy as a part's jobs keep
them); with --no-probe, the planning default. It says which.

--next-part plans the groups to train next so that they finish within --hours on --cores (whole
runs only, in the --order of their methods), writes the config of the tables of the runs then in
(--part-config), and prints the commands that train the part, build its tables and ship it.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import yaml

from td3workflow import machine_rate, parts, shipped_runs, study_config, study_grid
from td3workflow.cost import cost, learning_steps, measured_throughput, measurement_rates, throughput


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scale", choices=study_config.SCALES, help="default: config.yaml's scale")
    p.add_argument("--config", type=Path, default=study_config.CONFIG, help="default: config.yaml")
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
    p.add_argument(
        "--configfile",
        nargs="+",
        default=[],
        metavar="FILE",
        help="config files on top of --config, as snakemake's --configfile (e.g. docs/results/paper/table3.yaml)",
    )
    p.add_argument("--no-probe", action="store_true", help="without finished runs, use the planning default rate")
    p.add_argument(
        "--rates",
        type=Path,
        help="a probe's rates: read from FILE if it exists, else measured and written there (one probe, many plans)",
    )
    p.add_argument("--next-part", action="store_true", help="plan the groups to train next (--hours, --tables-from)")
    p.add_argument("--hours", type=float, default=2.0, help="--next-part: hours the part may take (default 2)")
    p.add_argument("--tables-from", help="--next-part: the shipped tables the part extends (none: the first part)")
    p.add_argument(
        "--order",
        help="--next-part: methods in the order their runs are planned, comma-separated (default: the registry's)",
    )
    p.add_argument(
        "--part-config",
        type=Path,
        default=Path("results/part.yaml"),
        help="--next-part: where to write the config of the tables of the runs then in (default results/part.yaml)",
    )
    args = p.parse_args(argv)

    try:
        config = load(args.config, args.configfile, args.scale)
    except (study_config.ConfigError, OSError, yaml.YAMLError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    scale = config["scale"]
    presets = study_grid.load_presets()
    if args.next_part:
        return next_part(args, config, presets, scale)
    c = cost(config, presets, scale)
    rates = measurement_rates(args.results)
    if args.steps_per_second or measured_throughput(args.results)[0] or args.no_probe:
        sps, source = throughput(args.results, args.steps_per_second)
        train_h = c["learning_steps"] / sps / 3600
    else:  # each method's rate measured here, each run at its method's
        probed = probe(config, presets, scale, study_grid.study_groups(config, presets, scale), args.cores, args.rates)
        labels = parts.run_labels(config, presets, scale)
        runs = study_grid.study_runs(config, presets, scale, "train") + study_grid.study_runs(
            config, presets, scale, "fixed_policy"
        )
        per_run = [
            (learning_steps(config, r, scale), probed[parts.label_of(study_grid.Group((r,)), labels, list(probed))])
            for r in runs
        ]
        train_h = sum(n / rate.learning_steps_per_second for n, rate in per_run) / 3600
        sps = sum(n for n, _ in per_run) / (train_h * 3600) if train_h else 0.0
        source = (
            "probed on this machine ("
            + ", ".join(f"{m} {r.learning_steps_per_second:.0f}" for m, r in probed.items())
            + ")"
        )
        reacher = [r.seconds_per_copy_step for r in probed.values()]
        if "measured in" not in rates[True][1]:
            rates[True] = (sum(reacher) / len(reacher), "probed on this machine")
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


def load(path: Path, configfiles: list[str], scale: str | None) -> dict:
    """config.yaml with --configfile files merged on top (as snakemake merges them), checked and prepared."""
    raw = yaml.safe_load(Path(path).read_text()) or {}
    for extra in configfiles:
        merge(raw, yaml.safe_load(Path(extra).read_text()) or {})
    if scale is not None:
        raw["scale"] = scale
    study_config.prepare(raw)
    return raw


def merge(into: dict, more: dict) -> None:
    """Nested dicts merged key by key, other values replaced (snakemake.utils.update_config)."""
    for key, value in more.items():
        if isinstance(value, dict) and isinstance(into.get(key), dict):
            merge(into[key], value)
        else:
            into[key] = value


def probe(config: dict, presets: dict, scale: str, groups, cores: int, saved: Path | None) -> dict:
    """{method name: machine_rate.Rate} of the methods the groups train, measured here (each on the task
    of its first group), or read from `saved` where an earlier probe wrote them (--rates)."""
    if saved and saved.is_file():
        rates = {n: machine_rate.Rate(**r) for n, r in json.loads(saved.read_text()).items()}
        print(f"rates read from {saved} (--rates; delete it to measure again)", file=sys.stderr)
        return rates
    labels = parts.run_labels(config, presets, scale)
    names = {}
    for g in groups:
        names.setdefault(parts.label_of(g, labels, []), g.env)
    precision = config["scales"][scale]["precision"]
    print(f"measuring this machine: {', '.join(names)}, {cores} run(s) side by side ...", file=sys.stderr, flush=True)
    rates = machine_rate.measure(names, cores, precision)
    if saved:
        saved.parent.mkdir(parents=True, exist_ok=True)
        saved.write_text(json.dumps({n: dataclasses.asdict(r) for n, r in rates.items()}, indent=1) + "\n")
    return rates


def next_part(args, config: dict, presets: dict, scale: str) -> int:
    """Plan the next part, write the tables config of the runs then in, print the commands (module
    docstring). Runs are in when the shipped tables hold them or they finished here (results/runs)."""
    members = {e: study_grid.experiment_members(config, e, presets, scale) for e in study_grid.experiment_names(config)}
    wanted = {m.run.dir for ms in members.values() for m in ms}
    shipped: set[str] = set()
    if args.tables_from:
        problem = shipped_runs.tables_folder_problem(args.tables_from)
        if problem:
            print(f"error: {problem}", file=sys.stderr)
            return 2
        found, problems = shipped_runs.shipped(
            args.tables_from, members, config["scales"][scale], study_grid.load_presets
        )
        if problems:
            print("error: " + "\n  ".join(shipped_runs.summary(problems)), file=sys.stderr)
            return 2
        shipped = set().union(*found.values())
    # Trained here and not shipped yet: run folders are relative to the working directory, as the workflow's.
    here = {run for run in wanted - shipped if Path(run, "run.json").is_file()}
    # Groups cut as the workflow cuts them (the shipped runs left out), so that their rules are its rules.
    groups = study_grid.study_groups(config, presets, scale, finished=shipped)
    todo, waiting = parts.trainable(groups, here | shipped)
    print(
        f"scale {scale}: {len(wanted)} runs; {len(shipped)} in the shipped tables, {len(here)} finished here"
        f" (results/runs), {len(todo)} group(s) to train"
        + (f", {len(waiting)} fixed-policy group(s) waiting for their actors to finish here" if waiting else "")
    )
    order = args.order.split(",") if args.order else list(study_grid.METHOD_ORDER)
    unknown = [m for m in order if m not in study_grid.METHOD_ORDER]
    if unknown:
        print(
            f"error: --order: unknown method(s) {', '.join(unknown)} (methods: {', '.join(study_grid.METHOD_ORDER)})",
            file=sys.stderr,
        )
        return 2
    part = []
    if todo and args.steps_per_second:
        per_copy = (args.measurement_us or 30.0) * 1e-6
        rates = {n: (args.steps_per_second, per_copy) for n in order}
        print(f"rate: {args.steps_per_second:.0f} learning member-steps/s per core, given with --steps-per-second")
    elif todo:
        probed = probe(config, presets, scale, todo, args.cores, args.rates)
        rates = {n: (r.learning_steps_per_second, r.seconds_per_copy_step) for n, r in probed.items()}
        for n, r in probed.items():
            print(
                f"rate of {n}: {r.learning_steps_per_second:.0f} learning member-steps/s per run,"
                f" {1e6 * r.seconds_per_copy_step:.0f} us per copy-step ({r.parallel} side by side, {r.precision})"
            )
    if todo:
        estimated = parts.estimates(config, presets, scale, todo, rates, order, done=here)
        part = parts.plan(estimated, args.hours, args.cores)
        if not part:
            cheapest = min(seconds for _, _, seconds in estimated)
            print(
                f"no part: the cheapest group left takes about {cheapest / 3600:.1f} h here, more than"
                f" --hours {args.hours:g}; nothing is started"
            )
    else:
        print("nothing to train: every run is in")
    runs_in = shipped | here | {r.dir for p in part for r in p.group.runs}
    args.part_config.parent.mkdir(parents=True, exist_ok=True)
    args.part_config.write_text(
        "# The tables of the runs in (python workflow/tools/study_cost.py --next-part): shipped, finished in\n"
        "# results/runs, or planned in the next part.\n"
        + yaml.safe_dump(parts.tables_config(config, presets, scale, runs_in), sort_keys=False)
    )
    step = 1
    if part:
        hours = [sum(p.seconds for p in part if p.core == c) / 3600 for c in range(args.cores)]
        per_core = ", ".join(f"{h:.1f} h" for h in hours)
        print(f"the next part: {len(part)} group(s), about {max(hours):.1f} h on {args.cores} core(s) ({per_core})")
        for p in part:
            seeds = study_grid.td3core.config.seed_spec(p.group.seeds)
            print(f"  {p.label:8s} seeds {seeds:6s} {p.seconds / 3600:4.1f} h  core {p.core}  {p.group.rule_name}")
        print("\n1. train it:")
        print("   " + parts.train_command(part, args.cores, args.configfile, scale, args.tables_from))
        step = 2
    if part or here:
        print(
            f"{step}. the final evaluations of the runs trained here, and the tables and exhibits of the"
            f" {len(runs_in)} runs then in ({args.part_config}):"
        )
        print("   " + parts.tables_command(args.cores, args.configfile, str(args.part_config), scale, args.tables_from))
        print(
            f"{step + 1}. ship them: python workflow/tools/ship_results.py --results results --dest DEST"
            f" --scale {scale}"
            + (" --extended" if shipped else "")
            + " --actors --wall-s SECONDS --command 'the training command'"
        )
    return 0 if part or not todo else 1


if __name__ == "__main__":
    raise SystemExit(main())
