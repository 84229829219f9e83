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
CPU kinds met, docs/performance.md). Where no run has finished, study_cost.py measures each method
on this machine (machine_rate.py) and keeps those rates in results/rates.json (RATES_FILE), where the
workflow's start-up message reads them too: both then give one estimate, at the same rates (rates(),
estimate()). The wall time on N cores is the larger of core-hours / N and the longest group.
Critic-only runs of the fixed-policy experiment are counted at the full step cost (an upper bound).
"""

from __future__ import annotations

import dataclasses
import json
import math
import shlex
from dataclasses import dataclass, field
from pathlib import Path

from . import machine_rate, study_config, study_grid, study_paths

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
# The rates study_cost.py's probe measured on this machine, {method name: machine_rate.Rate's fields},
# in the results folder: written by study_cost.py (--rates, its default), read by it and by the
# workflow's start-up message.
RATES_FILE = "rates.json"
# The command that measures this machine's rates and writes them there (study_cost.py's plain mode).
MEASURE_COMMAND = ".venv/bin/python workflow/tools/study_cost.py --scale {scale}"
# The results shipped beside the code, a folder per scale: docs/results/<scale>/, its tidy tables in
# tables/ and its README.md headed by the command that rebuilds every exhibit from them
# (rebuild_command: the one source of that command, which tests/test_docs_commands.py dry-runs).
SHIPPED_DOCS = study_paths.REPO / "docs" / "results"
# The rebuild of a shipped scale whose README shows none.
REBUILD_COMMAND = ".venv/bin/snakemake --cores 2 --config scale={scale} tables_from=docs/results/{scale}/tables"
# The tables config of the runs in, beside the tables of a scale shipped in parts (study_cost.py
# --next-part writes it; its ship step copies it there): the rebuild names it to hold each experiment
# to the runs in. The same command without it extends the tables: it trains the runs they lack.
RUNS_IN = "runs_in.yaml"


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


def core_seconds(total_seconds, members):
    """A run's core-seconds: its group's wall time over the group's K members, which shared one core
    (numbers or pandas Series). The one definition behind the planner's rates (measured_throughput) and
    the shipped provenance's core-hours and all-in rate (ship_results.py)."""
    return total_seconds / members


def measured_throughput(results: Path):
    """(learning member-steps per core-second, number of runs) from finished runs' run.json, or (None, 0):
    the planner's rate, which counts neither the random warm-up steps nor the value measurements
    (costed apart, measured_measurement_cost) where its run.json records them."""
    steps = seconds = 0.0
    n = 0
    for info in _finished_runs(results):
        try:
            s = float(info["completed_steps"]) - float(info["config"].get("start_steps", 0))
            members = int((info.get("group") or {}).get("members", 1))  # runs sharing its process
            t = core_seconds(float(info["total_seconds"]), members) - float(
                (info.get("measurements") or {}).get("seconds", 0)
            )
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


def cost(config: dict, presets: dict, scale: str, plan=None) -> dict:
    """The whole scale's runs, steps and measurements. plan: the scale's plan.StudyPlan without shipped
    tables, whose periods and groups are read instead of derived again (study_cost.py passes it)."""
    train = study_grid.study_runs(config, presets, scale, kind="train")
    fixed = study_grid.study_runs(config, presets, scale, kind="fixed_policy")
    cells = {n: study_grid.experiment_cells(config, n, presets, scale) for n in study_grid.experiment_names(config)}
    periods = plan.periods if plan is not None else study_grid.run_periods(config, presets, scale)
    groups = plan.groups if plan is not None else study_grid.study_groups(config, presets, scale, periods=periods)
    measure_at = study_grid.td3core.config.measurement_steps
    return {
        "groups": len(groups),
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


def read_rates(path: Path) -> dict[str, machine_rate.Rate]:
    """{method name: the rate its probe measured} of a rates file (study_cost.py --rates), {} where there
    is none; a file that is not one is a ValueError naming it."""
    path = Path(path)
    if not path.is_file():
        return {}
    names = {f.name for f in dataclasses.fields(machine_rate.Rate)}
    try:
        raw = json.loads(path.read_text())
        return {m: machine_rate.Rate(**{k: v for k, v in r.items() if k in names}) for m, r in raw.items()}
    except (ValueError, TypeError, AttributeError) as e:
        raise ValueError(f"{path} is not a rates file of study_cost.py ({e}); delete it to measure again") from None


def write_rates(path: Path, rates: dict[str, machine_rate.Rate]) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({m: dataclasses.asdict(r) for m, r in rates.items()}, indent=1) + "\n")


@dataclass(frozen=True)
class Rates:
    """The rates a cost is counted at (rates()), and where each comes from."""

    steps_per_second: float
    """Learning member-steps per second per core of a run whose method has no rate of its own."""
    per_copy_step: dict[bool, float]
    """Seconds per simulator copy-step {is Reacher: s} of a run whose method has none of its own there."""
    training_source: str
    measurement_source: dict[bool, str]
    method_steps_per_second: dict[str, float] = field(default_factory=dict)
    """{method name: learning member-steps per second}: each method's own (probed), where the rates are."""
    method_per_copy_step: dict[tuple[str, bool], float] = field(default_factory=dict)
    """{(method name, is Reacher): seconds per copy-step}: each method's own (probed) on a task kind."""

    def of(self, name: str, reacher: bool) -> tuple[float, float]:
        """(learning member-steps per second, seconds per copy-step) of a run of method `name`."""
        return (
            self.method_steps_per_second.get(name, self.steps_per_second),
            self.method_per_copy_step.get((name, reacher), self.per_copy_step[reacher]),
        )

    def training_text(self) -> str:
        if self.method_steps_per_second:
            return f"at each method's learning member-steps/s per core, {self.training_source}"
        return f"at {self.steps_per_second:.0f} learning member-steps/s per core, {self.training_source}"

    def measurement_text(self, reacher: bool) -> str:
        own = {m: s for (m, kind), s in self.method_per_copy_step.items() if kind == reacher}
        if own:
            rated = ", ".join(f"{m} {1e6 * s:.0f} us" for m, s in own.items())
            return f"at each method's cost per copy-step ({rated}), {self.measurement_source[reacher]}"
        return f"at {1e6 * self.per_copy_step[reacher]:.0f} us per copy-step, {self.measurement_source[reacher]}"


def rates(
    results: Path,
    probed: dict[str, machine_rate.Rate] | None = None,
    names=(),
    steps_per_second: float | None = None,
    measurement_us: float | None = None,
    probed_from: str = "probed on this machine",
) -> Rates:
    """The rates of a cost, each from the first of: the value given (--steps-per-second, --measurement-us:
    Reacher's); finished runs under results/runs (one rate for every method); each method's probed rate
    (`probed`: machine_rate.measure or a rates file, a method's measurement cost on the task kind it
    was probed on); the planning default. `names`: the methods costed, so that those that `probed`
    lacks are named at the planning default."""
    results = Path(results)
    probed = probed or {}
    lacking = sorted(set(names) - set(probed)) if probed else []
    default = f"; {', '.join(lacking)} at the planning default" if lacking else ""
    sps, n = measured_throughput(results)
    by_method: dict[str, float] = {}
    if steps_per_second:
        sps, source = steps_per_second, "given with --steps-per-second"
    elif sps is not None:
        source = f"measured in {n} finished run(s) under {results}/runs"
    elif probed:
        sps, by_method = DEFAULT_STEPS_PER_SECOND, {m: r.learning_steps_per_second for m, r in probed.items()}
        source = f"{probed_from} (" + ", ".join(f"{m} {v:.0f}" for m, v in by_method.items()) + ")" + default
    else:
        sps, source = DEFAULT_STEPS_PER_SECOND, f"the planning default (no finished runs under {results}/runs)"
    measured = measured_measurement_cost(results)
    per_copy, measurement_source, by_copy = {}, {}, {}
    for reacher in (True, False):
        if reacher and measurement_us:
            per_copy[reacher], measurement_source[reacher] = measurement_us * 1e-6, "given with --measurement-us"
            continue
        if reacher in measured:
            per_copy[reacher] = measured[reacher][0]
            measurement_source[reacher] = f"measured in {measured[reacher][1]} finished run(s)"
            continue
        per_copy[reacher] = DEFAULT_MEASUREMENT_US[reacher] * 1e-6
        own = {
            (m, reacher): r.seconds_per_copy_step
            for m, r in probed.items()
            if study_paths.is_reacher(r.env_id) == reacher and math.isfinite(r.seconds_per_copy_step)
        }
        by_copy |= own
        measurement_source[reacher] = (probed_from + default) if own else "the planning default"
    return Rates(sps, per_copy, source, measurement_source, by_method, by_copy)


def rate_names(config: dict, presets: dict, scale: str, groups) -> list[str]:
    """The method name each group is rated under (parts.label_of, in the registry's order): td3-dp for
    td3 at d = 1."""
    from . import parts

    labels = parts.run_labels(config, presets, scale)
    return [parts.label_of(g, labels, list(study_grid.METHOD_ORDER)) for g in groups]


def rate_tasks(config: dict, presets: dict, scale: str, groups) -> dict[str, str]:
    """{method name (rate_names): the task of its first group}: what a probe of it trains on."""
    tasks: dict[str, str] = {}
    for g, name in zip(groups, rate_names(config, presets, scale, groups)):
        tasks.setdefault(name, g.env)
    return tasks


def usable_rates(saved: dict[str, machine_rate.Rate], tasks: dict[str, str]) -> dict[str, machine_rate.Rate]:
    """The saved rates of the methods costed, each probed on the task its probe here would train on (a
    rate of TD3 on Hopper does not cost TD3 on Reacher)."""
    return {n: saved[n] for n, env in tasks.items() if n in saved and saved[n].env_id == env}


@dataclass(frozen=True)
class Estimate:
    """What the runs left of some groups cost (estimate())."""

    runs: int
    groups: int
    """Groups with a run left."""
    training_s: float
    measurement_s: float
    wall_h: float
    """On `parallel` jobs of one core each: the larger of the core-hours / parallel and the longest group."""

    @property
    def core_hours(self) -> float:
        return (self.training_s + self.measurement_s) / 3600


def estimate(config: dict, presets: dict, scale: str, groups, rates: Rates, parallel: int, left=None) -> Estimate:
    """The core-seconds of the groups' runs `left` (a predicate on a run; default every run), each at its
    method's rate (rate_names), and the wall time on `parallel` jobs: the one model of study_cost.py
    and the workflow's start-up message."""
    names = rate_names(config, presets, scale, groups)
    per = [
        [
            run_cost(config, r, g.measure_every, scale, rates.of(name, study_paths.is_reacher(r.env)))
            for r in g.runs
            if left is None or left(r)
        ]
        for g, name in zip(groups, names)
    ]
    per_group = [sum(a + b for a, b in t) for t in per]
    parallel = max(1, int(parallel))
    return Estimate(
        runs=sum(len(t) for t in per),
        groups=sum(1 for t in per if t),
        training_s=sum(a for t in per for a, _ in t),
        measurement_s=sum(b for t in per for _, b in t),
        wall_h=max(sum(per_group) / parallel, max(per_group, default=0)) / 3600,
    )


def hours_text(hours: float) -> str:
    """A wall time as the start-up message and study_cost.py print it: hours, or minutes below one."""
    return f"{hours:,.1f} h" if hours >= 1 else f"{hours * 60:.0f} min"


def run_cost(config: dict, run: study_grid.Run, periods, scale: str, rate: tuple[float, float]) -> tuple:
    """(training, measurement) core-seconds of one run at rate (learning member-steps/s, s per copy-step)."""
    sps, per_copy_step = rate
    copy_steps = measurement_copy_steps(config, run, periods, scale)
    return learning_steps(config, run, scale) / sps, copy_steps * per_copy_step


def run_seconds(config: dict, run: study_grid.Run, periods, scale: str, sps: float, per_copy_step: dict) -> tuple:
    """(training, measurement) core-seconds of one run."""
    copy_steps = measurement_copy_steps(config, run, periods, scale)
    return learning_steps(config, run, scale) / sps, copy_steps * per_copy_step[study_paths.is_reacher(run.env)]


def rebuild_command(readme: str, scale: str) -> list[str] | None:
    """The words of a shipped scale's rebuild in its README: the first command of an indented code
    block (four spaces or more, backslash continuations joined) that starts with `.venv/bin/snakemake`
    or `snakemake` and names scale=<scale> and tables_from=, as `.venv/bin/snakemake`; None where
    there is none."""
    lines = readme.splitlines()
    for k, line in enumerate(lines):
        if not line.startswith("    ") or not line.lstrip().startswith(("snakemake ", ".venv/bin/snakemake ")):
            continue
        text, j = line, k
        while text.rstrip().endswith("\\") and j + 1 < len(lines):
            j += 1
            text = text.rstrip()[:-1] + " " + lines[j]
        try:
            words = shlex.split(text, comments=True)
        except ValueError:
            continue
        if f"scale={scale}" in words and any(w.startswith("tables_from=") for w in words):
            return [".venv/bin/snakemake", *words[1:]]
    return None


def extend_command(rebuild: list[str]) -> list[str]:
    """The rebuild without the tables config of the runs in (RUNS_IN): it trains the runs the tables lack."""
    words = [w for w in rebuild if Path(w).name != RUNS_IN]
    # A --configfile left without a file (the runs-in file was its only one) goes too.
    return [
        w
        for k, w in enumerate(words)
        if not (w in ("--configfile", "--configfiles") and (k + 1 == len(words) or words[k + 1].startswith("-")))
    ]


def shipped_commands(scale: str, docs: Path | None = None) -> tuple[list[str], list[str]] | None:
    """(rebuild, extend) of the scale's shipped results, where docs/results/<scale>/tables is there:
    the rebuild its README shows (rebuild_command; else REBUILD_COMMAND), trains nothing; the extension
    (extend_command), the rebuild itself where it names no RUNS_IN."""
    folder = Path(docs or SHIPPED_DOCS) / scale
    if not (folder / "tables").is_dir():
        return None
    readme = folder / "README.md"
    rebuild = rebuild_command(readme.read_text(), scale) if readme.is_file() else None
    rebuild = rebuild or shlex.split(REBUILD_COMMAND.format(scale=scale))
    return rebuild, extend_command(rebuild)


def command_config(words: list[str], repo: Path = study_paths.REPO) -> dict:
    """The config a command of the docs (run from the repository root) builds with: config.yaml (the
    Snakefile's configfile), its --configfile files merged on top, then its --config values, as
    Snakemake merges them, prepared as the Snakefile reads it."""
    import yaml

    option, configfiles, overrides = None, [], {}
    for w in words[1:]:
        if w.startswith("-"):
            option = w
        elif option in ("--configfile", "--configfiles"):
            configfiles.append(repo / w)
        elif option in ("--config", "-C") and "=" in w:
            key, _, value = w.partition("=")
            overrides[key] = yaml.safe_load(value) if value else value
    return study_config.load_config(repo / "config.yaml", overrides=overrides, configfiles=configfiles)


def extension_estimate(
    words: list[str], presets: dict, parallel: int, results: Path, repo: Path = study_paths.REPO
) -> Estimate:
    """What the command `words` (an extension of shipped tables) trains, at the start-up message's rates."""
    from . import shipped_runs

    config = command_config(words, repo)
    scale, tables = config["scale"], Path(config["tables_from"])
    cells = {e: study_grid.experiment_cells(config, e, presets, scale) for e in study_grid.experiment_names(config)}
    shipped, problems = shipped_runs.shipped(repo / tables, cells, config["scales"][scale], study_grid.load_presets)
    if problems:
        raise ValueError("; ".join(problems))
    groups = study_grid.study_groups(config, presets, scale, finished=set().union(*shipped.values()))
    at, _, _ = _start_up_rates(config, presets, scale, groups, results)
    return estimate(config, presets, scale, groups, at, parallel, left=lambda r: not Path(r.dir, "run.json").exists())


def shipped_options(
    scale: str, presets: dict, parallel: int, results: Path = Path("results"), docs: Path | None = None
) -> str:
    """The start-up message's lines on a scale with shipped results (shipped_commands), for a build
    that does not read them (no tables_from): the command that rebuilds every exhibit from them,
    training nothing, and the one that extends them, with what it trains; "" where none is shipped."""
    commands = shipped_commands(scale, docs)
    if commands is None:
        return ""
    rebuild, extend = (shlex.join(c) for c in commands)
    folder = Path(docs or SHIPPED_DOCS) / scale
    where = folder.relative_to(study_paths.REPO) if folder.is_relative_to(study_paths.REPO) else folder
    text = (
        f"\ntd3-reacher: {where} ships this scale's results, which this build trains again (no tables_from);"
        " stop now and instead:"
    )
    if rebuild == extend:
        return text + (
            f"\n  rebuild every exhibit from them, training nothing (asking for more runs, the same command"
            f" extends them, training only those): {rebuild}"
        )
    try:  # what the extension trains; an estimate, never a reason to stop the build
        e = extension_estimate(commands[1], presets, parallel, results)
        trains = f" ({e.runs} runs, about {hours_text(e.wall_h)} wall on {max(1, int(parallel))} parallel job(s))"
    except Exception:
        trains = ""
    return text + (
        f"\n  rebuild every exhibit from them, training nothing: {rebuild}"
        f"\n  extend them, training only the runs they lack{trains}: {extend}"
    )


def announcement(
    plan, parallel: int, results: Path = Path("results"), planned: set | None = None, docs: Path | None = None
) -> str:
    """What the workflow prints before its first job for its plan (plan.StudyPlan): scale, runs,
    estimated wall time, the shipped results of the scale where it does not read them
    (shipped_options), and the finished runs that lack measurements an experiment now reads.

    Runs whose run.json exists are finished; the others are costed at their full step count and
    measurements, in their groups, on `parallel` jobs of one core each (the wall time is at least the
    longest group). planned: the training rules this invocation runs (RunGroup.rule_name), so that
    naming one figure costs what it trains; None: every group of the scale. The runs the tables of
    the plan's tables_from hold count as in, never as work. docs: the folder of the shipped scales
    (default SHIPPED_DOCS).
    """
    groups, subset = plan.groups, planned is not None and {g.rule_name for g in plan.groups} - set(planned)
    if subset:
        groups = [g for g in groups if g.rule_name in planned]
    text = _cost_line(plan, groups, parallel, results, subset)
    text += (
        "\ntd3-reacher: not the scale you meant? Stop now (Ctrl-C) and choose one with "
        f"--config scale={'|'.join(study_config.SCALES)}."
    )
    if not plan.tables_from:
        text += shipped_options(plan.scale, plan.presets, max(1, int(parallel)), results, docs)
    return text + _measurement_warnings(plan)


def _cost_line(plan, groups, parallel: int, results: Path, subset: bool) -> str:
    """The scale, its runs (shipped, finished, to train: the `groups` this invocation trains, a `subset`
    of the plan's where its targets need fewer) and their estimated wall time and core-hours."""
    config, presets, scale, tables_from = plan.config, plan.presets, plan.scale, plan.tables_from
    held = set().union(*plan.shipped.values())
    runs = [r for g in plan.groups for r in g.runs]
    in_tables = [r for r in plan.periods if r.dir in held]
    finished, n_groups = sum(Path(r.dir, "run.json").exists() for r in runs), len(plan.groups)
    at, rated, note = _start_up_rates(config, presets, scale, groups, results)
    if not rated and at.training_source.startswith("the planning default"):
        measure = MEASURE_COMMAND.format(scale=scale) + (f" --tables-from {tables_from}" if tables_from else "")
        note += f"; {measure} measures this machine's rates, which this message then uses"
    e = estimate(config, presets, scale, groups, at, parallel, left=lambda r: not Path(r.dir, "run.json").exists())
    parallel = max(1, int(parallel))
    # What this invocation trains: the scale's groups, or those its targets need.
    todo_text = f"{e.runs} to train" + (f" for this invocation's targets ({len(groups)} group(s))" if subset else "")
    steps = f"{sum(r.steps for r in runs + in_tables):,} environment steps"
    if tables_from:  # the shipped runs are in; the others are grouped as the workflow trains them
        whole = (
            f"{len(runs) + len(in_tables)} training runs, {steps}; {len(in_tables)} in the shipped tables of"
            f" {tables_from}, the other {len(runs)} in {n_groups} groups:"
        )
    else:
        whole = f"{len(runs)} training runs in {n_groups} groups, {steps};"
    return (
        f"td3-reacher: the study at scale {scale}: {whole} {finished} finished, {todo_text}: "
        f"about {hours_text(e.wall_h)} wall on {parallel} parallel job(s) ({e.core_hours:,.1f} core-hours: "
        f"{e.training_s / 3600:,.1f} training {at.training_text()}; "
        f"{e.measurement_s / 3600:,.1f} value measurements {_reacher_text(at)}{note})."
    )


def _measurement_warnings(plan) -> str:
    """A warning line for the finished runs, and one for the shipped runs, that lack value measurements
    an experiment now reads (none: '')."""
    from . import shipped_runs

    text = ""
    missing = study_grid.missing_measurements(plan.config, plan.presets, plan.scale, all_periods=plan.periods)
    if missing:
        text += (
            f"\ntd3-reacher: WARNING: {len(missing)} finished run(s) lack value measurements that an experiment now "
            f"reads, and are not retrained for them: {_lacking(missing)}. Their exhibits draw without those points; "
            "delete a run's folder to train it again with them."
        )
    tables_from = plan.tables_from
    lacking = shipped_runs.missing_measurements(tables_from, plan.shipped, plan.periods) if tables_from else {}
    if lacking:
        text += (
            f"\ntd3-reacher: WARNING: {len(lacking)} shipped run(s) in {tables_from} lack value measurements that an"
            f" experiment now reads: {_lacking(lacking)}. Their exhibits draw without those points; build without"
            " tables_from to train them again with them."
        )
    return text


def _start_up_rates(config: dict, presets: dict, scale: str, groups, results: Path) -> tuple[Rates, dict, str]:
    """(the rates the start-up message costs the groups at, the saved rates usable for them, a note
    where the rates file could not be read)."""
    tasks = rate_tasks(config, presets, scale, groups)
    saved, note = _saved_rates(results)
    rated = usable_rates(saved, tasks)
    at = rates(
        results,
        rated,
        names=tasks,
        probed_from=f"probed on this machine by study_cost.py ({Path(results) / RATES_FILE})",
    )
    return at, rated, note


def _saved_rates(results: Path) -> tuple[dict, str]:
    """(the rates study_cost.py keeps in results/, a note where its file could not be read)."""
    try:
        return read_rates(Path(results) / RATES_FILE), ""
    except ValueError as e:
        return {}, f"; {e}"


def _reacher_text(at: Rates) -> str:
    """The rate of a Reacher copy-step, as the start-up message gives it."""
    own = {m: s for (m, reacher), s in at.method_per_copy_step.items() if reacher}
    if own:
        rated = ", ".join(f"{m} {1e6 * s:.0f}" for m, s in own.items())
        return f"at each method's us per Reacher copy-step ({rated}), {at.measurement_source[True]}"
    return f"at {1e6 * at.per_copy_step[True]:.0f} us per Reacher copy-step, {at.measurement_source[True]}"


def _lacking(missing: dict) -> str:
    """The first five runs with the steps each lacks, then how many more."""
    named = "; ".join(f"{r.dir} (steps {', '.join(map(str, s))})" for r, s in list(missing.items())[:5])
    return named + (f" and {len(missing) - 5} more" if len(missing) > 5 else "")
