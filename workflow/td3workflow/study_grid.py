"""Experiments -> runs: the grid expansion shared by the Snakefile, the cost model and the tests.

A run is identified by its parameters, not by the figure that asks for it. Each experiment cell
(method, tau, d, steps, seed) is resolved against the method presets of td3core.config (the one
registry of methods, order included); cells whose fully resolved hyper-parameters are equal are
one run, named by the first method in METHOD_ORDER whose preset (with the cell's tau and d)
resolves to the same configuration. So td3-dp is trained as td3 with d = 1, and the td3 default run
is shared by every figure that uses it. Runs of one configuration that differ only in seed train as
a RunGroup: one training job, whose process trains them as a td3core.group.Group. Checking
config.yaml is study_config's; where files live and how folders are named, study_paths'.

Plain Python (no Snakemake import at module level) so that scripts and tests can use it.
"""

from __future__ import annotations

import dataclasses
import functools
import json
from dataclasses import dataclass
from pathlib import Path

from .study_paths import DEFAULT_ENV, RUN_FILES, RUNS_DIR, envdir, fmt_float, path_text, td3core

# The study's methods, in display and naming order: td3core.config.METHODS is the one registry.
METHOD_ORDER = tuple(td3core.config.METHODS)
# Preset keys that label a run rather than change what it computes.
LABEL_KEYS = {"method", "seed"}
# TD3Config fields with an axis of their own in an experiment (field -> its experiment key).
OWN_AXES = {"method": "methods", "seed": "seeds", "env_id": "envs", "total_steps": "steps", "tau": "tau"}
OWN_AXES |= {"policy_delay": "d"}


@functools.cache
def load_presets(env: str = DEFAULT_ENV) -> dict:
    """{method: resolved hyper-parameters on task `env`} (cached): td3core.config.presets() on Reacher
    (the table `python -m td3core presets` prints). Tasks differ in their protocol defaults
    (td3core.config.task_defaults)."""
    if env == DEFAULT_ENV:
        return td3core.config.presets()
    return {m: td3core.config.resolve(m, {"env_id": env}).to_dict() for m in td3core.config.METHODS}


def axis_value(field: str, value):
    """A grid value of TD3Config `field` as presets hold it (checked and typed by td3core.config;
    its ConfigError names the field)."""
    return td3core.config.resolve("td3", {field: value}).to_dict()[field]


def resolve(presets: dict, method: str, tau="default", d="default", steps: int | None = None, axes=()) -> dict:
    """The method's preset with tau, policy_delay, total_steps and the grid's (field, value) pairs
    overridden (labels dropped)."""
    cfg = {k: v for k, v in presets[method].items() if k not in LABEL_KEYS}
    if tau != "default":
        cfg["tau"] = float(tau)
    if d != "default":
        cfg["policy_delay"] = int(d)
    if steps is not None:
        cfg["total_steps"] = int(steps)
    cfg.update((field, axis_value(field, value)) for field, value in axes)
    return cfg


def _hashable(value):
    return tuple(value) if isinstance(value, list) else value


# ----------------------------------------------------------------------------- runs


@dataclass(frozen=True, order=True)
class Run:
    """One training run, named by its canonical method and resolved parameters."""

    method: str
    tau: float
    d: int
    steps: int
    seed: int
    env: str = DEFAULT_ENV
    # A grid's other hyper-parameters where they differ from the method's preset: ((field, value), ...).
    params: tuple = ()

    @property
    def config_dir(self) -> str:
        """The folder of every seed of this configuration: results/runs/[<task>/]<method>/tau<tau>_d<d>
        [_<field><value>...]/steps<steps>; a field appears only where it differs from the preset, so
        a run without a grid has no field in its folder's name."""
        cell = f"tau{fmt_float(self.tau)}_d{self.d}" + "".join(f"_{k}{path_text(v)}" for k, v in self.params)
        return f"{RUNS_DIR}/{envdir(self.env)}{self.method}/{cell}/steps{self.steps}"

    @property
    def dir(self) -> str:
        return f"{self.config_dir}/seed{self.seed}"

    @property
    def id(self) -> str:
        """The run's path below results/runs/, also used for its log and benchmark files."""
        return self.dir.removeprefix(f"{RUNS_DIR}/")

    def files(self) -> list[str]:
        return [f"{self.dir}/{f}" for f in RUN_FILES]


@dataclass(frozen=True)
class Cell:
    """One cell of an experiment (a seed of a method at one tau, d and grid point): the method as the
    figure names it, and the run that serves it. Not a member of a training group (RunGroup.runs, the
    seeds that td3core trains in one process)."""

    experiment: str
    method: str  # as requested by the experiment (e.g. td3-dp)
    tau: float  # resolved
    d: int  # resolved
    steps: int
    seed: int
    run: Run  # canonical run (e.g. td3, d = 1)
    actor_from: Run | None = None  # fixed_policy experiments: the run whose actor is fixed
    axes: tuple = ()  # the experiment's grid point, resolved: ((field, value), ...)

    @property
    def env(self) -> str:
        return self.run.env

    def row(self) -> dict:
        """A flat dict for tables (and for Snakemake params, which must be simple values)."""
        return {
            "experiment": self.experiment,
            "env": self.env,
            "method": self.method,
            "run_method": self.run.method,
            "tau": self.tau,
            "d": self.d,
            "steps": self.steps,
            "seed": self.seed,
            **{field: path_text(v) if isinstance(v, (list, tuple)) else v for field, v in self.axes},
            "run_dir": self.run.dir,
        }


def canonical_run(
    presets: dict, method: str, tau, d, steps: int, seed: int, env: str = DEFAULT_ENV, axes=(), fixed=False
) -> Run:
    """The run serving (method, tau, d, steps, seed, grid point `axes`) on `env` (presets: that task's).

    Named by the method whose preset it differs from in the fewest fields other than tau, d and
    steps (the first in METHOD_ORDER among equals), those fields in its folder: so the name depends
    on the resolved parameters alone, and td3 with clipped_double_q off is td3-cdq's run. fixed: a
    critic-only run of `method`'s own, named fixed-<method>."""
    target = resolve(presets, method, tau, d, steps, axes)

    def differing(name):
        return tuple((f, _hashable(v)) for f, v in target.items() if f not in OWN_AXES and v != presets[name][f])

    name = min([method] if fixed else METHOD_ORDER, key=lambda n: len(differing(n)))
    tau_, d_ = float(target["tau"]), int(target["policy_delay"])
    return Run(f"fixed-{name}" if fixed else name, tau_, d_, int(steps), int(seed), env, differing(name))


def grid_points(exp: dict) -> list[tuple]:
    """The experiment's `grid:` as its points, ((field, value), ...) each, in the order written
    (one empty point without a grid)."""
    points = [()]
    for field, values in (exp.get("grid") or {}).items():
        points = [(*point, (field, v)) for point in points for v in values]
    return points


def seed_list(value) -> list[int]:
    """An experiment's seeds at one scale (schema `seeds`): n -> 0 .. n-1, '10-19' or '0,3,5-7' -> those,
    a list -> those, sorted. td3core.config.ConfigError names a seed given twice."""
    if isinstance(value, bool):
        raise td3core.config.ConfigError(f"seeds: {value!r} is not a number, a range or a list of seeds")
    if isinstance(value, int):
        return list(range(value))
    if isinstance(value, str):
        if value.strip().isdigit():  # "5": five seeds, or seed 5? --config passes nested values as text
            n = int(value)
            many = f"write {n} for seeds 0-{n - 1}, or " if n > 1 else ""
            raise td3core.config.ConfigError(
                f"seeds: {value!r} is text, a number or a seed: {many}[{n}] for seed {n} alone"
            )
        return td3core.config.parse_seeds(value)
    seeds = [int(s) for s in value]
    if len(set(seeds)) != len(seeds):
        raise td3core.config.ConfigError(f"seeds: {value!r} names a seed twice")
    return sorted(seeds)


def method_seeds(exp: dict, method: str, scale: str) -> list[int]:
    """The seeds of one of an experiment's methods at `scale`: its `method_seeds` where it names the
    method (a scale trained in parts holds some methods on fewer seeds so far), else its `seeds`."""
    given = (exp.get("method_seeds") or {}).get(scale, {})
    return seed_list(given[method] if method in given else exp["seeds"][scale])


def at_scale(exp: dict, scale: str) -> bool:
    """Whether an experiment runs at `scale`: it names the scale in its seeds (the study's four
    scales always; the locomotion scale only in the experiments made there)."""
    return scale in exp["seeds"]


def experiment_envs(config: dict, name: str, scale: str | None = None) -> list[str]:
    """The tasks of experiment `name` at `scale` (default: config['scale']): its `envs`, a list for
    every scale or a list per scale; the study's task alone where it names none."""
    envs = config["experiments"][name].get("envs")
    if isinstance(envs, dict):
        envs = envs.get(scale or config["scale"])
    return list(envs or [DEFAULT_ENV])


def exhibit_experiments(config: dict, experiments, env: str | None = None, scale: str | None = None) -> list[str]:
    """The experiments an exhibit shows on task env (any task where None) at `scale`: those of its
    `experiments` (exhibits.Exhibit.experiments, in the registry's order) that are enabled there and run
    on env. An exhibit that does not read them all reads the first: the one rule of which experiment an
    exhibit reads, for its rule's inputs, its targets, its caption (the rule's `experiment` param) and
    Figure 1's run."""
    on = set(experiment_names(config, scale=scale))
    return [e for e in experiments if e in on and (env is None or env in experiment_envs(config, e, scale))]


def experiment_cells(config: dict, name: str, presets: dict, scale: str | None = None) -> list[Cell]:
    """Every cell of experiment `name` at `scale` (default: config['scale']), in grid order, task by task.

    `presets` are the study task's; other tasks' come from load_presets(env).
    """
    scale = scale or config["scale"]
    exp = config["experiments"][name]
    if not at_scale(exp, scale):
        return []
    steps = int(exp["steps"][scale])
    cells = []
    for env in experiment_envs(config, name, scale):
        task_presets = presets if env == DEFAULT_ENV else load_presets(env)
        fixed = exp.get("kind", "train") == "fixed_policy"
        # Critic-only runs (fixed-<method>) get their own folder; the fixed actor is the
        # source experiment's first method's run with the same seed.
        src = experiment_cells(config, exp["actor_from"], presets, scale) if fixed else []
        for method in exp["methods"]:
            seeds = method_seeds(exp, method, scale)
            for tau in exp.get("tau", ["default"]):
                for d in exp.get("d", ["default"]):
                    for point in grid_points(exp):
                        axes = tuple((f, _hashable(axis_value(f, v))) for f, v in point)
                        # Resolved and named once per grid point: a run's name does not depend on its seed.
                        cell_run = canonical_run(task_presets, method, tau, d, steps, 0, env, axes, fixed)
                        for seed in seeds:
                            run = dataclasses.replace(cell_run, seed=seed)
                            actor = next((m.run for m in src if m.seed == seed and m.env == env), None)
                            if fixed and actor is None:
                                # Only where the source holds fewer seeds than an experiment that is off
                                # (study_config refuses it for one that is on): no actor, no cell.
                                continue
                            cells.append(
                                Cell(name, method, run.tau, run.d, steps, seed, run, actor if fixed else None, axes)
                            )
    return cells


@dataclass(frozen=True)
class RunGroup:
    """Runs of one configuration that differ only in seed: one job, one process (`--seeds`).

    A run stays the unit of results (its own folder, the same files); the group is the unit of
    computation. Fixed-policy groups also name, per member, the run whose final actor it fixes.
    """

    runs: tuple[Run, ...]
    actors: tuple[Run, ...] | None = None
    measure_every: tuple[int, ...] = ()  # the union of its runs' experiments' periods (run_periods)

    @property
    def seeds(self) -> list[int]:
        return [r.seed for r in self.runs]

    @property
    def method(self) -> str:
        """The method given to `python -m td3core train` (fixed-policy folders are named fixed-<method>)."""
        return self.runs[0].method.removeprefix("fixed-")

    @property
    def env(self) -> str:
        return self.runs[0].env

    @property
    def dir(self) -> str:
        """The folder holding the members' run folders (and, while it trains, the group's checkpoint)."""
        return self.runs[0].config_dir

    @property
    def id(self) -> str:
        """Below results/runs/, with the seeds: names the job's log and benchmark files."""
        return f"{self.dir.removeprefix(f'{RUNS_DIR}/')}/seeds{td3core.config.seed_spec(self.seeds)}"

    @property
    def rule_name(self) -> str:
        return "train_" + "".join(c if c.isalnum() else "_" for c in self.id)

    @property
    def out(self) -> str:
        return f"{self.dir}/seed{{seed}}"

    def files(self) -> list[str]:
        return [f for r in self.runs for f in r.files()]


def run_periods(config: dict, presets: dict, scale: str | None = None) -> dict[Run, tuple[int, ...]]:
    """Every enabled run's measurement periods at `scale`: the union of its experiments' measure_every
    (empty: the final step only, which every run measures)."""
    scale = scale or config["scale"]
    periods: dict[Run, set[int]] = {}
    for name in experiment_names(config, scale=scale):
        every = config["experiments"][name].get("measure_every", {}).get(scale)
        for m in experiment_cells(config, name, presets, scale):
            periods.setdefault(m.run, set()).update([int(every)] if every else [])
    return {run: tuple(sorted(p)) for run, p in periods.items()}


def study_groups(
    config: dict, presets: dict, scale: str | None = None, finished=frozenset(), periods=None
) -> list[RunGroup]:
    """Every enabled run (training and fixed-policy), grouped: runs that differ only in seed and that
    measure at the same steps, at most `scales.<scale>.group_seeds` per group, seeds in ascending order
    (group_seeds 1: one job per run). `finished`: run folders not to train (shipped_runs: the runs that
    shipped tables hold), left out before the groups are cut; a fixed-policy group's source runs are
    all finished or none. `periods`: run_periods' answer, where the caller has it (plan.build)."""
    scale = scale or config["scale"]
    size = int(config["scales"][scale]["group_seeds"])  # the schema's default where config.yaml names none
    periods = periods if periods is not None else run_periods(config, presets, scale)
    by_config: dict[tuple, dict[int, tuple[Run, Run | None]]] = {}
    for kind in ("train", "fixed_policy"):
        for name in experiment_names(config, kind, scale=scale):
            for m in experiment_cells(config, name, presets, scale):
                r, a = m.run, m.actor_from
                if r.dir in finished:
                    continue
                # Members of a fixed-policy group fix actors of one source configuration, all trained
                # here or all shipped (their actors shipped beside the tables: one --fixed-actor path).
                source = (a.config_dir, a.dir in finished) if a else None
                key = (r.method, r.tau, r.d, r.params, r.steps, source, r.env, periods[r])
                by_config.setdefault(key, {})[r.seed] = (r, a)
    groups = []
    for key in sorted(by_config, key=lambda k: tuple(map(str, k))):
        members = [by_config[key][s] for s in sorted(by_config[key])]
        for i in range(0, len(members), size):
            chunk = members[i : i + size]
            actors = tuple(a for _, a in chunk) if chunk[0][1] else None
            groups.append(RunGroup(tuple(r for r, _ in chunk), actors, key[-1]))
    return groups


def missing_measurements(
    config: dict, presets: dict, scale: str | None = None, all_periods=None
) -> dict[Run, list[int]]:
    """Finished runs (run.json present) that lack value measurements their experiments read now: {run:
    missing steps}. A run finished before an experiment that reads it more often was added; it is
    never retrained for that (measuring does not change training), so the workflow names it.
    `all_periods`: run_periods' answer, where the caller has it."""
    missing = {}
    all_periods = all_periods if all_periods is not None else run_periods(config, presets, scale)
    for run, periods in all_periods.items():
        folder = Path(run.dir)
        try:
            info = json.loads((folder / "run.json").read_text())
            measured = {int(line.split(",", 1)[0]) for line in (folder / "values.csv").read_text().splitlines()[1:]}
        except (OSError, ValueError):
            continue  # not finished (or unreadable: the train job reports that)
        lacking = lacking_steps(periods, run.steps, measured, info.get("diverged_step"))
        if lacking:
            missing[run] = lacking
    return missing


def lacking_steps(periods, total_steps: int, measured, diverged_step=None) -> list[int]:
    """The steps a run's measurement periods (and its last step) call for that `measured` lacks; a
    diverged run measures nothing from its divergence on."""
    due = td3core.config.measurement_steps(periods, True, total_steps)
    return [s for s in due if s not in measured and (diverged_step is None or s < diverged_step)]


def experiment_names(
    config: dict, kind: str | None = None, enabled_only: bool = True, scale: str | None = None
) -> list[str]:
    """Experiments of `kind` (default: any); enabled_only: those enabled and run at `scale`
    (default: config['scale'])."""
    scale = scale or config.get("scale")
    return [
        n
        for n, e in config["experiments"].items()
        if (not enabled_only or (e.get("enabled", True) and at_scale(e, scale)))
        and (kind is None or e.get("kind", "train") == kind)
    ]


def study_runs(config: dict, presets: dict, scale: str | None = None, kind: str = "train") -> list[Run]:
    """The de-duplicated, sorted runs of every enabled experiment of `kind`."""
    runs = {
        m.run for n in experiment_names(config, kind, scale=scale) for m in experiment_cells(config, n, presets, scale)
    }
    return sorted(runs)
