"""What a scale of the study costs, before running it, and which part of it to train next (the model:
workflow/td3workflow/cost.py; parts: workflow/td3workflow/parts.py).

    .venv/bin/python workflow/tools/study_cost.py --scale paper [--cores 2] [--per-experiment]
    .venv/bin/python workflow/tools/study_cost.py --scale paper --tables-from docs/results/paper/tables
    .venv/bin/python workflow/tools/study_cost.py --scale paper --configfile docs/results/paper/table3.yaml \
        --next-part --hours 2 --tables-from docs/results/paper/tables

Prints the runs after de-duplication, the groups (jobs) they train in, the environment steps and
the estimated core-hours of training and of value measurements, and the wall time on N cores; with
--tables-from, or runs finished here, also the rest: the runs neither the shipped tables hold nor
results/runs, and their wall time here. The rate is, in this order: --steps-per-second; the finished
runs under results/runs; each method's rate probed on this machine (machine_rate.py: under a minute,
both cores busy as a part's jobs keep them), kept in --rates (default results/rates.json, where the
workflow's start-up message reads it too; a method it lacks is probed and added); with --no-probe,
the rates the file has and the planning default for the others. It says which.

--next-part plans the groups to train next so that they finish within --hours (default 2) on --cores
(whole runs only, in the --order of their methods: by default the scale's plan's, config
scales.<scale>.plan.order, else the registry's), writes the config of the tables of the runs then
in (--part-config), and prints the commands that train the part, build its tables and ship it.
Nonsense (--hours 0, --hours without --next-part, an unknown method) is refused before anything is
measured.
"""

from __future__ import annotations

import argparse
import math
import shlex
import sys
from pathlib import Path

import yaml

from td3workflow import cost as costs
from td3workflow import machine_rate, parts, plan, study_config, study_grid
from td3workflow.cost import cost, hours_text, measured_throughput

REPO = Path(__file__).resolve().parents[2]
DEFAULT_HOURS = 2.0


def positive(kind, what: str):
    """An argparse type: a number of `kind` above 0 (and finite), else the reason, naming `what`."""

    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number of {what}") from None
        if not (value > 0 and math.isfinite(value)):
            raise argparse.ArgumentTypeError(f"{text!r}: {what} must be more than 0")
        return value

    return parse


def method_list(text: str) -> list[str]:
    """--order: known methods, comma-separated, each once."""
    order = [m.strip() for m in text.split(",") if m.strip()]
    unknown = [m for m in order if m not in study_grid.METHOD_ORDER]
    if unknown or not order:
        raise argparse.ArgumentTypeError(
            f"unknown method(s) {', '.join(unknown) or repr(text)} (methods: {', '.join(study_grid.METHOD_ORDER)})"
        )
    twice = sorted({m for m in order if order.count(m) > 1})
    if twice:
        raise argparse.ArgumentTypeError(f"{', '.join(twice)} named twice")
    return order


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scale", choices=study_config.SCALES, help="default: config.yaml's scale")
    p.add_argument("--config", type=Path, default=study_config.CONFIG, help="default: config.yaml")
    p.add_argument(
        "--results",
        type=Path,
        default=Path("results"),
        help="folder with finished runs to measure throughput from (default results/)",
    )
    p.add_argument(
        "--steps-per-second", type=positive(float, "steps per second"), help="override the throughput per core"
    )
    p.add_argument(
        "--measurement-us",
        type=positive(float, "microseconds"),
        help="override the cost of a Reacher copy-step (microseconds)",
    )
    p.add_argument(
        "--cores", type=positive(int, "cores"), default=2, help="cores for the wall-time estimate (default 2)"
    )
    p.add_argument("--per-experiment", action="store_true", help="also list each experiment")
    p.add_argument(
        "--configfile",
        nargs="+",
        default=[],
        metavar="FILE",
        help="config files on top of --config, as snakemake's --configfile (e.g. docs/results/paper/table3.yaml)",
    )
    p.add_argument(
        "--no-probe",
        action="store_true",
        help="measure nothing: without finished runs, the rates --rates has, the planning default for the others",
    )
    p.add_argument(
        "--rates",
        type=Path,
        help="this machine's probed rates: read from FILE, a method it lacks measured and added"
        f" (default RESULTS/{costs.RATES_FILE}, where the workflow's start-up message reads them)",
    )
    p.add_argument(
        "--tables-from",
        help="the shipped tables the scale extends: the cost of the rest (with --next-part: the part extends them)",
    )
    p.add_argument("--next-part", action="store_true", help="plan the groups to train next (--hours, --tables-from)")
    p.add_argument(
        "--hours",
        type=positive(float, "hours"),
        help=f"--next-part: hours the part may take (default {DEFAULT_HOURS:g})",
    )
    p.add_argument(
        "--order",
        type=method_list,
        help="--next-part: methods in the order their runs are planned, comma-separated"
        " (default: the scale's plan's, config scales.<scale>.plan.order, else the registry's)",
    )
    p.add_argument(
        "--part-config",
        type=Path,
        help="--next-part: where to write the config of the tables of the runs then in (default results/part.yaml)",
    )
    return p


def main(argv=None) -> int:
    p = parser()
    args = p.parse_args(argv)
    alone = [name for name in ("hours", "order", "part_config") if getattr(args, name) is not None]
    if alone and not args.next_part:
        p.error(
            ", ".join(f"--{n.replace('_', '-')}" for n in alone) + " goes with --next-part (the part it plans);"
            " without --next-part the whole scale is costed"
        )
    if args.rates is None:
        args.rates = args.results / costs.RATES_FILE

    try:
        config = study_config.load_config(args.config, args.scale, configfiles=args.configfile)
    except (study_config.ConfigError, OSError, yaml.YAMLError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    scale = config["scale"]
    presets = study_grid.load_presets()
    if args.next_part:
        return next_part(args, config, presets, scale)
    return scale_cost(args, config, presets, scale)


def scale_cost(args, config: dict, presets: dict, scale: str) -> int:
    """Print what the whole scale costs here, and the rest of it where shipped tables hold some runs."""
    # The whole scale, and the rest of it where shipped tables hold some of its runs.
    whole_plan = study_plan(config, presets, scale, None)
    rest_plan = study_plan(config, presets, scale, args.tables_from) if args.tables_from else whole_plan
    if rest_plan is None:
        return 2
    shipped = rest_plan.shipped_runs
    c = cost(config, presets, scale, plan=whole_plan)
    groups = whole_plan.groups
    # Probed only where nothing else gives the training rate; a rates file is read whatever gives it.
    measure = not (args.steps_per_second or measured_throughput(args.results)[0] or args.no_probe)
    try:
        probed = probe(config, presets, scale, groups, args.cores, args.rates, measure=measure)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    at = costs.rates(
        args.results,
        probed,
        names=costs.rate_names(config, presets, scale, groups),
        steps_per_second=args.steps_per_second,
        measurement_us=args.measurement_us,
        probed_from=f"probed on this machine ({args.rates})",
    )
    whole = costs.estimate(config, presets, scale, groups, at, args.cores)
    print(
        f"scale {scale}: {c['runs']} runs after de-duplication "
        f"({c['cells']} experiment cells; {c['train_runs']} training runs"
        + (f" + {c['fixed_policy_runs']} fixed-policy critic runs" if c["fixed_policy_runs"] else "")
        + f"), trained in {c['groups']} groups (jobs)"
    )
    print(f"  environment steps: {c['steps']:,} ({c['learning_steps']:,} learning steps, after the start steps)")
    print(f"  training: {whole.training_s / 3600:,.1f} core-hours {at.training_text()}")
    kinds = [(True, "Reacher"), (False, "other tasks")]
    per_kind = ", ".join(
        f"{name} {c['measurement_copy_steps'][k]:,} copy-steps {at.measurement_text(k)}"
        for k, name in kinds
        if c["measurement_copy_steps"][k]
    )
    print(
        f"  value measurements: {c['measurements']:,}, {whole.measurement_s / 3600:,.1f} core-hours"
        f" ({per_kind or 'none'})"
    )
    print(
        f"  estimated cost: {whole.core_hours:,.1f} core-hours; about {hours_text(whole.wall_h)} wall on"
        f" {args.cores} cores"
    )
    left = lambda run: not Path(run.dir, "run.json").is_file()  # run folders: relative, as the workflow's
    rest_groups = rest_plan.groups
    rest = costs.estimate(config, presets, scale, rest_groups, at, args.cores, left=left)
    if rest.runs != c["runs"]:  # some are in: what is left, as the workflow's start-up message costs it
        here = sum(1 for g in rest_groups for r in g.runs if not left(r))
        where = [f"{len(shipped)} in the shipped tables of {args.tables_from}"] if args.tables_from else []
        print(
            f"  the rest: {rest.runs} runs in {rest.groups} groups, {rest.core_hours:,.1f} core-hours; about"
            f" {hours_text(rest.wall_h)} wall on {args.cores} cores (in: "
            + ", ".join([*where, f"{here} finished in results/runs"])
            + ")"
        )
    if args.per_experiment:
        print("  per experiment (runs shared between experiments are listed under each):")
        for name, e in c["per_experiment"].items():
            print(f"    {name:24s} {e['cells']:4d} cells {e['runs']:4d} runs {e['steps']:>13,} steps")
    return 0


def plan_order(config: dict, scale: str) -> tuple[list[str], str]:
    """(the methods in the order the scale's parts train them, where that order comes from): its plan's
    `order` (config scales.<scale>.plan.order, as its PLAN.md fixes it), then the other methods in the
    registry's order; without one, the registry's."""
    order = list((config["scales"][scale].get("plan") or {}).get("order") or [])
    if not order:
        return list(study_grid.METHOD_ORDER), "the registry's order"
    rest = [m for m in study_grid.METHOD_ORDER if m not in order]
    return order + rest, f"scales.{scale}.plan.order, as {config['scales'][scale]['plan']['file']} fixes it"


def study_plan(config: dict, presets: dict, scale: str, tables_from: str | None) -> plan.StudyPlan | None:
    """The scale's plan (plan.build, as the workflow builds it) with the runs the shipped tables of
    tables_from hold counted as in; None, the problem printed, where they cannot be read."""
    try:
        return plan.build(config, presets, tables_from, scale)
    except plan.PlanError as e:
        print(f"error: {e}", file=sys.stderr)
        return None


def probe(
    config: dict, presets: dict, scale: str, groups, cores: int, saved: Path, measure: bool = True
) -> dict[str, machine_rate.Rate]:
    """{method name: machine_rate.Rate} of the methods the groups train (cost.rate_names), each on the task
    of its first group: read from the rates file `saved` where an earlier probe, of any mode, wrote it;
    the others measured here and added to it, unless not `measure`. A file that is not a rates file is
    a ValueError."""
    tasks = costs.rate_tasks(config, presets, scale, groups)
    kept = costs.read_rates(saved)
    rates = costs.usable_rates(kept, tasks)
    precision = config["scales"][scale]["precision"]
    if rates:
        print(f"rates of {', '.join(rates)} read from {saved} (delete it to measure again)", file=sys.stderr)
        other = [f"{n} ({r.precision}, {r.parallel} side by side)" for n, r in rates.items()]
        other = [o for o, r in zip(other, rates.values()) if (r.precision, r.parallel) != (precision, cores)]
        if other:
            print(
                f"note: {', '.join(other)} probed otherwise than this plan ({precision}, {cores} cores)",
                file=sys.stderr,
            )
    lacking = {n: env for n, env in tasks.items() if n not in rates}  # or probed on another task
    if lacking and measure:
        print(
            f"measuring this machine: {', '.join(lacking)}, {cores} run(s) side by side ...",
            file=sys.stderr,
            flush=True,
        )
        new = machine_rate.measure(lacking, cores, precision)
        costs.write_rates(saved, {**kept, **new})
        rates |= new
    return rates


def next_part(args, config: dict, presets: dict, scale: str) -> int:
    """Plan the next part, write the tables config of the runs then in, print the commands (module
    docstring). Runs are in when the shipped tables hold them or they finished here (results/runs)."""
    hours = args.hours if args.hours is not None else DEFAULT_HOURS
    part_config = args.part_config or Path("results/part.yaml")
    if args.order:
        order, whence = args.order, "--order"
    else:
        order, whence = plan_order(config, scale)
    given = " (--hours)" if args.hours is not None else " (the default --hours)"
    print(f"planning {hours:.1f} h{given}" if hours >= 0.1 else f"planning {hours:g} h{given}")
    print(f"order: {', '.join(order)} ({whence})")
    the_plan = study_plan(config, presets, scale, args.tables_from)
    if the_plan is None:
        return 2
    wanted = {m.run.dir for e in study_grid.experiment_names(config, scale=scale) for m in the_plan.cells[e]}
    shipped = the_plan.shipped_runs
    # Trained here and not shipped yet: run folders are relative to the working directory, as the workflow's.
    here = {run for run in wanted - shipped if Path(run, "run.json").is_file()}
    # Groups cut as the workflow cuts them (the shipped runs left out), so that their rules are its rules.
    groups = the_plan.groups
    todo, waiting = parts.trainable(groups, here | shipped)
    print(
        f"scale {scale}: {len(wanted)} runs; {len(shipped)} in the shipped tables, {len(here)} finished here"
        f" (results/runs), {len(todo)} group(s) to train"
        + (f", {len(waiting)} fixed-policy group(s) waiting for their actors to finish here" if waiting else "")
    )
    part = []
    if todo:
        rates = part_rates(args, config, presets, scale, todo, order)
        if rates is None:
            return 2
        estimated = parts.estimates(config, presets, scale, todo, rates, order, done=here)
        part = parts.plan(estimated, hours, args.cores)
        if not part:
            cheapest = min(seconds for _, _, seconds in estimated)
            print(
                f"no part: the cheapest group left takes about {cheapest / 3600:.1f} h here, more than"
                f" --hours {hours:g}; nothing is started"
            )
    else:
        print("nothing to train: every run is in")
    runs_in = shipped | here | {r.dir for p in part for r in p.group.runs}
    part_config.parent.mkdir(parents=True, exist_ok=True)
    part_config.write_text(
        "# The tables of the runs in (python workflow/tools/study_cost.py --next-part): shipped, finished in\n"
        "# results/runs, or planned in the next part.\n"
        + yaml.safe_dump(parts.tables_config(config, presets, scale, runs_in), sort_keys=False)
    )
    print_part(args, scale, part, here, shipped, runs_in, part_config)
    return 0 if part or not todo else 1


def print_part(args, scale: str, part, here: set, shipped: set, runs_in: set, part_config: Path) -> None:
    """The part's groups, core by core, and the commands that train it, build its tables and ship it."""
    step = 1
    train = ""
    if part:
        per_core = [sum(p.seconds for p in part if p.core == c) / 3600 for c in range(args.cores)]
        on_cores = ", ".join(f"{h:.1f} h" for h in per_core)
        print(f"the next part: {len(part)} group(s), about {max(per_core):.1f} h on {args.cores} core(s) ({on_cores})")
        for p in part:
            seeds = study_grid.td3core.config.seed_spec(p.group.seeds)
            print(f"  {p.label:8s} seeds {seeds:6s} {p.seconds / 3600:4.1f} h  core {p.core}  {p.group.rule_name}")
        train = parts.train_command(part, args.cores, args.configfile, scale, args.tables_from)
        print("\n1. train it:")
        print("   " + train)
        step = 2
    if part or here:
        print(
            f"{step}. the final evaluations of the runs trained here, and the tables and exhibits of the"
            f" {len(runs_in)} runs then in ({part_config}):"
        )
        print("   " + parts.tables_command(args.cores, args.configfile, str(part_config), scale, args.tables_from))
        for line in ship_commands(scale, args.tables_from, bool(shipped), train, part_config):
            print(line.replace("STEP", str(step + 1)))


def part_rates(args, config: dict, presets: dict, scale: str, todo, order: list[str]) -> dict | None:
    """{method: (learning member-steps/s per run, seconds per copy-step)} to plan the groups `todo` at:
    --steps-per-second for every method, or the probe's (probe), each printed; None, the problem
    printed, where the rates cannot be had."""
    if args.steps_per_second:
        per_copy = (args.measurement_us or 30.0) * 1e-6
        print(f"rate: {args.steps_per_second:.0f} learning member-steps/s per core, given with --steps-per-second")
        return {n: (args.steps_per_second, per_copy) for n in order}
    try:
        probed = probe(config, presets, scale, todo, args.cores, args.rates, measure=not args.no_probe)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return None
    lacking = sorted(set(costs.rate_names(config, presets, scale, todo)) - set(probed))
    if lacking:
        print(
            f"error: --no-probe: {args.rates} has no rate of {', '.join(lacking)}; measure them (without"
            " --no-probe) or give --steps-per-second",
            file=sys.stderr,
        )
        return None
    for n, r in probed.items():
        print(
            f"rate of {n}: {r.learning_steps_per_second:.0f} learning member-steps/s per run,"
            f" {1e6 * r.seconds_per_copy_step:.0f} us per copy-step ({r.parallel} side by side, {r.precision},"
            f" products {r.products})"
        )
    return {n: (r.learning_steps_per_second, r.seconds_per_copy_step) for n, r in probed.items()}


def ship_commands(scale: str, tables_from: str | None, extended: bool, train: str, part_config: Path) -> list[str]:
    """The ship step's lines: ship_results.py into the folder above the shipped tables (DEST without
    them), then the tables config of the runs in beside them as runs_in.yaml, which the rebuild reads."""
    dest = shlex.quote(str(Path(tables_from).parent)) if tables_from else "DEST"
    command = shlex.quote(train or "the training command")
    return [
        "STEP. ship them (SECONDS: the wall time of the training command"
        + ("" if tables_from else "; DEST: the folder to ship to")
        + "):",
        f"   .venv/bin/python workflow/tools/ship_results.py --results results --dest {dest} --scale {scale}"
        + (" --extended" if extended else "")
        + f" --actors --wall-s SECONDS --command {command}",
        f"   cp {shlex.quote(str(part_config))} {dest}/runs_in.yaml",
    ]


if __name__ == "__main__":
    raise SystemExit(main())
