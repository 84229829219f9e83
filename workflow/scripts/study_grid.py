"""Experiments -> runs: the grid expansion shared by the Snakefile, study_cost.py and the tests.

A run is identified by its parameters, not by the figure that asks for it. Each experiment cell
(method, tau, d, steps, seed) is resolved against the method presets of td3core.config (the one
registry of methods, order included); cells whose fully resolved hyper-parameters are equal are
one run, named by the first method in METHOD_ORDER whose preset (with the cell's tau and d)
resolves to the same configuration. So td3-dp is trained as td3 with d = 1, and the td3 default run is
shared by every figure that uses it.

Plain Python (no Snakemake import at module level) so that scripts and tests can use it; it
imports td3core.config, which imports no torch.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:  # td3core from this checkout, also when it is not installed
    sys.path.insert(0, str(REPO))
import td3core.config  # noqa: E402

seed_spec = td3core.config.seed_spec  # [0, 1, 2, 5] -> '0-2,5', for the tables that name seeds

SCHEMA = REPO / "workflow" / "schemas" / "config.schema.yaml"
CONFIG = REPO / "config.yaml"
# The scales, as the schema's `scale` enum names them (written there once).
SCALES = tuple(yaml.safe_load(SCHEMA.read_text())["properties"]["scale"]["enum"])

# The study's methods, in display and naming order: td3core.config.METHODS is the one registry.
METHOD_ORDER = tuple(td3core.config.METHODS)
# The study's task. Its runs, tables and figures keep the paths they had before tasks were a
# dimension (results/runs/td3/..., results/figures/fig7_learning_curve.png); any other task's
# live one folder down (results/runs/Hopper-v5/td3/..., results/figures/Hopper-v5/...).
DEFAULT_ENV = td3core.config.FIELDS["env_id"].default
# Preset keys that label a run rather than change what it computes.
LABEL_KEYS = {"method", "seed"}
# The files a finished run writes (docs/run-contract.md); never the checkpoint.
RUNS_DIR = "results/runs"
RUN_FILES = ("evaluations.csv", "values.csv", "run.json", "actor.pt", "critic.pt")
# Planning throughput (environment steps per second per core, measurement included) used where
# no finished run has measured it: study_cost.py and the scheduler's runtime hints.
DEFAULT_STEPS_PER_SECOND = 180.0
# Planning cost of a value measurement, in microseconds per simulator copy-step (one rollout's
# environment step), {is Reacher: us}, where no finished run has measured it. Reacher's rollouts step
# in C in lock-step: 26 us measured on an AMD EPYC, 62 on an Intel Xeon Skylake-SP
# (benchmarks/value_measurement.py). Other tasks step through gymnasium one copy at a time: 100 us
# is the locomotion scale's ~10 s per member-measurement (200 rollouts x 500 steps) on the AMD EPYC.
DEFAULT_MEASUREMENT_US = {True: 30.0, False: 100.0}
# TD3Config fields an experiment's `grid:` may not sweep: the ones with an axis of their own
# (field -> its experiment key), and the ones every run of a scale shares (scales.<scale>).
OWN_AXES = {"method": "methods", "seed": "seeds", "env_id": "envs", "total_steps": "steps", "tau": "tau"}
OWN_AXES |= {"policy_delay": "d"}
SCALE_FIELDS = ("eval_every", "eval_episodes", "start_steps", "checkpoint_every", "precision")
SCALE_FIELDS += ("value_states", "true_value_rollouts", "true_value_horizon", *td3core.config.SCHEDULE_FIELDS)


class ConfigError(ValueError):
    """A bad config.yaml; the message names the key."""


# ----------------------------------------------------------------------------- presets


@functools.cache
def load_presets(env: str = DEFAULT_ENV) -> dict:
    """{method: resolved hyper-parameters on task `env`}, as `python -m td3core presets` prints them for
    Reacher (cached). Tasks differ in their protocol defaults (td3core.config.task_defaults)."""
    if env == DEFAULT_ENV:
        return td3core.config.presets()
    return {m: td3core.config.resolve(m, {"env_id": env}).to_dict() for m in td3core.config.METHODS}


def is_reacher(env: str) -> bool:
    """Whether a task's value measurement runs on the lock-step Reacher simulator (td3core.envs)."""
    return env.split("-v")[0] == "Reacher"


def envdir(env: str) -> str:
    """The task's folder below results/runs|tables|figures: '' for the study's task, else 'Hopper-v5/'."""
    return "" if env == DEFAULT_ENV else f"{env}/"


def env_of_dir(folder: str) -> str:
    """envdir's inverse: '' -> DEFAULT_ENV, 'Hopper-v5/' -> 'Hopper-v5'."""
    return folder.rstrip("/") or DEFAULT_ENV


def task_of_path(path) -> str:
    """The task an exhibit shows, from its folder: results/figures/Hopper-v5/x.png -> Hopper-v5; the
    study's task's exhibits sit in results/figures/ and results/tables/ themselves."""
    folder = Path(path).parent.name
    return DEFAULT_ENV if folder in ("figures", "tables") else folder


def fmt_float(x: float) -> str:
    """Stable, exponent-free text for a float in paths: 0.005 -> '0.005', 1.0 -> '1'."""
    text = f"{float(x):.10f}".rstrip("0").rstrip(".")
    return text or "0"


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


def _path_text(value) -> str:
    """A hyper-parameter's value in a folder name: 0.1 -> '0.1', True -> 'true', (400, 300) -> '400-300'."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, (list, tuple)):
        return "-".join(map(_path_text, value))
    return fmt_float(value) if isinstance(value, float) else str(value)


def cli_text(value) -> str:
    """A hyper-parameter's value on td3core's command line: True -> 'true', (400, 300) -> '400,300'."""
    if isinstance(value, (list, tuple)):
        return ",".join(map(cli_text, value))
    return _path_text(value)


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
        runs without a grid keep the paths they always had."""
        cell = f"tau{fmt_float(self.tau)}_d{self.d}" + "".join(f"_{k}{_path_text(v)}" for k, v in self.params)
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
class Member:
    """One cell of an experiment: the method as the figure names it, and the run that serves it."""

    experiment: str
    method: str  # as requested by the experiment (e.g. td3-dp)
    tau: float  # resolved
    d: int  # resolved
    steps: int
    seed: int
    run: Run  # canonical run (e.g. td3, d = 1)
    actor_from: Run | None = None  # fixed_policy experiments: the run whose actor is fixed
    axes: tuple = ()  # the experiment's grid cell, resolved: ((field, value), ...)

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
            **{field: _path_text(v) if isinstance(v, (list, tuple)) else v for field, v in self.axes},
            "run_dir": self.run.dir,
        }


def canonical_run(
    presets: dict, method: str, tau, d, steps: int, seed: int, env: str = DEFAULT_ENV, axes=(), fixed=False
) -> Run:
    """The run serving (method, tau, d, steps, seed, grid cell `axes`) on `env` (presets: that task's).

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


def grid_cells(exp: dict) -> list[tuple]:
    """The experiment's `grid:` as its cells, ((field, value), ...) each, in the order written
    (one empty cell without a grid)."""
    cells = [()]
    for field, values in (exp.get("grid") or {}).items():
        cells = [(*cell, (field, v)) for cell in cells for v in values]
    return cells


def seed_list(value) -> list[int]:
    """An experiment's seeds at one scale (schema `seeds`): n -> 0 .. n-1, '10-19' or '0,3,5-7' -> those,
    a list -> those, sorted. td3core.config.ConfigError names a seed given twice."""
    if isinstance(value, bool):
        raise td3core.config.ConfigError(f"seeds: {value!r} is not a number, a range or a list of seeds")
    if isinstance(value, int):
        return list(range(value))
    if isinstance(value, str):
        return td3core.config.parse_seeds(value)
    seeds = [int(s) for s in value]
    if len(set(seeds)) != len(seeds):
        raise td3core.config.ConfigError(f"seeds: {value!r} names a seed twice")
    return sorted(seeds)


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


def experiment_members(config: dict, name: str, presets: dict, scale: str | None = None) -> list[Member]:
    """Every cell of experiment `name` at `scale` (default: config['scale']), in grid order, task by task.

    `presets` are the study task's; other tasks' come from load_presets(env).
    """
    scale = scale or config["scale"]
    exp = config["experiments"][name]
    if not at_scale(exp, scale):
        return []
    steps, seeds = int(exp["steps"][scale]), seed_list(exp["seeds"][scale])
    members = []
    for env in experiment_envs(config, name, scale):
        task_presets = presets if env == DEFAULT_ENV else load_presets(env)
        fixed = exp.get("kind", "train") == "fixed_policy"
        # Critic-only runs (fixed-<method>) get their own folder; the fixed actor is the
        # source experiment's first method's run with the same seed.
        src = experiment_members(config, exp["actor_from"], presets, scale) if fixed else []
        for method in exp["methods"]:
            for tau in exp.get("tau", ["default"]):
                for d in exp.get("d", ["default"]):
                    for cell in grid_cells(exp):
                        axes = tuple((f, _hashable(axis_value(f, v))) for f, v in cell)
                        # Resolved and named once per cell: a run's name does not depend on its seed.
                        cell_run = canonical_run(task_presets, method, tau, d, steps, 0, env, axes, fixed)
                        for seed in seeds:
                            run = dataclasses.replace(cell_run, seed=seed)
                            actor = next(m.run for m in src if m.seed == seed and m.env == env) if fixed else None
                            members.append(Member(name, method, run.tau, run.d, steps, seed, run, actor, axes))
    return members


@dataclass(frozen=True)
class Group:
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

    @property
    def fixed_actor(self) -> str | None:
        return f"{self.actors[0].config_dir}/seed{{seed}}/actor.pt" if self.actors else None

    def files(self) -> list[str]:
        return [f for r in self.runs for f in r.files()]


def run_periods(config: dict, presets: dict, scale: str | None = None) -> dict[Run, tuple[int, ...]]:
    """Every enabled run's measurement periods at `scale`: the union of its experiments' measure_every
    (empty: the final step only, which every run measures)."""
    scale = scale or config["scale"]
    periods: dict[Run, set[int]] = {}
    for name in experiment_names(config, scale=scale):
        every = config["experiments"][name].get("measure_every", {}).get(scale)
        for m in experiment_members(config, name, presets, scale):
            periods.setdefault(m.run, set()).update([int(every)] if every else [])
    return {run: tuple(sorted(p)) for run, p in periods.items()}


def study_groups(config: dict, presets: dict, scale: str | None = None, finished=frozenset()) -> list[Group]:
    """Every enabled run (training and fixed-policy), grouped: runs that differ only in seed and that
    measure at the same steps, at most `scales.<scale>.group_seeds` per group, seeds in ascending order
    (group_seeds 1: one job per run). `finished`: run folders not to train (shipped_runs: the runs that
    shipped tables hold), left out before the groups are cut."""
    scale = scale or config["scale"]
    size = int(config["scales"][scale]["group_seeds"])  # the schema's default where config.yaml names none
    periods = run_periods(config, presets, scale)
    by_config: dict[tuple, dict[int, tuple[Run, Run | None]]] = {}
    for kind in ("train", "fixed_policy"):
        for name in experiment_names(config, kind, scale=scale):
            for m in experiment_members(config, name, presets, scale):
                r, a = m.run, m.actor_from
                if r.dir in finished:
                    continue
                # Members of a fixed-policy group fix actors of one source configuration.
                key = (r.method, r.tau, r.d, r.params, r.steps, a.config_dir if a else None, r.env, periods[r])
                by_config.setdefault(key, {})[r.seed] = (r, a)
    groups = []
    for key in sorted(by_config, key=lambda k: tuple(map(str, k))):
        members = [by_config[key][s] for s in sorted(by_config[key])]
        for i in range(0, len(members), size):
            chunk = members[i : i + size]
            actors = tuple(a for _, a in chunk) if chunk[0][1] else None
            groups.append(Group(tuple(r for r, _ in chunk), actors, key[-1]))
    return groups


def missing_measurements(config: dict, presets: dict, scale: str | None = None) -> dict[Run, list[int]]:
    """Finished runs (run.json present) that lack value measurements their experiments read now: {run:
    missing steps}. A run finished before an experiment that reads it more often was added; it is
    never retrained for that (measuring does not change training), so the workflow names it."""
    missing = {}
    for run, periods in run_periods(config, presets, scale).items():
        folder = Path(run.dir)
        try:
            info = json.loads((folder / "run.json").read_text())
            measured = {int(line.split(",", 1)[0]) for line in (folder / "values.csv").read_text().splitlines()[1:]}
        except (OSError, ValueError):
            continue  # not finished (or unreadable: the train job reports that)
        stop = info.get("diverged_step")  # a diverged run measures nothing from its divergence on
        due = td3core.config.measurement_steps(periods, True, run.steps)
        lacking = [s for s in due if s not in measured and (stop is None or s < stop)]
        if lacking:
            missing[run] = lacking
    return missing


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
        m.run
        for n in experiment_names(config, kind, scale=scale)
        for m in experiment_members(config, n, presets, scale)
    }
    return sorted(runs)


# ----------------------------------------------------------------------------- config


def _where(path) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "(top level)"


def check_config(config: dict, schema_path: Path = SCHEMA) -> None:
    """Raise ConfigError listing every schema violation as 'key.path: problem' (short, no dump).

    Snakemake's own `validate` (which also fills in defaults) reports the same problems, but
    with the whole schema printed; this runs first so that the user sees the key at once.
    """
    import jsonschema
    import yaml

    schema = yaml.safe_load(Path(schema_path).read_text())
    validator = jsonschema.validators.validator_for(schema)(schema)
    problems = _budget_problems(config) if isinstance(config, dict) else []
    config = with_budgets(config)  # an experiment's budget gives its seeds and steps
    for err in sorted(validator.iter_errors(config), key=lambda e: list(map(str, e.absolute_path))):
        where = _where(err.absolute_path)
        if err.validator == "additionalProperties":
            allowed = sorted(err.schema.get("properties", {}))
            extra = sorted(set(err.instance) - set(allowed))
            for key in extra:
                key_where = f"{where}.{key}" if err.absolute_path else key
                moved = " (when to measure is now per experiment: experiments.<name>.measure_every)"
                hint = moved if key == "measure_every" and where.endswith("measurement") else ""
                problems.append(f"{key_where}: unknown key {key!r} (allowed here: {', '.join(allowed)}){hint}")
            continue
        if err.validator == "enum":
            msg = f"{err.instance!r} is not one of {', '.join(map(str, err.validator_value))}"
        elif err.validator == "oneOf":
            msg = f"{err.instance!r} is not valid; expected " + " or ".join(_describe(o) for o in err.validator_value)
        else:
            msg = err.message
        problems.append(f"{where}: {msg}")
    # What the schema cannot express: method names and precisions (td3core.config's METHODS and
    # PRECISIONS, not copies in the schema) and cross-references.
    scales = config.get("scales", {}) if isinstance(config, dict) else {}
    for scale, settings in scales.items() if isinstance(scales, dict) else ():
        precision = settings.get("precision") if isinstance(settings, dict) else None
        if precision is not None and precision not in td3core.config.PRECISIONS:
            problems.append(
                f"scales.{scale}.precision: unknown precision {precision!r}"
                f" (precisions: {', '.join(td3core.config.PRECISIONS)})"
            )
    exps = config.get("experiments", {}) if isinstance(config, dict) else {}
    for name, exp in exps.items():
        methods = exp.get("methods") if isinstance(exp, dict) else None
        for i, method in enumerate(methods if isinstance(methods, list) else []):
            if isinstance(method, str) and method not in METHOD_ORDER:
                problems.append(
                    f"experiments.{name}.methods[{i}]: unknown method {method!r} (methods: {', '.join(METHOD_ORDER)})"
                )
        if not isinstance(exp, dict):
            continue
        problems += _grid_problems(name, exp.get("grid"))
        envs = exp.get("envs")
        for where, tasks in _task_lists(envs):
            for i, env in enumerate(tasks):
                if isinstance(env, str) and env not in _registered_tasks():
                    problems.append(
                        f"experiments.{name}.envs{where}[{i}]: unknown task {env!r} (not registered in gymnasium)"
                    )
        seeds, steps = exp.get("seeds"), exp.get("steps")
        for scale, value in seeds.items() if isinstance(seeds, dict) else ():
            if isinstance(value, (int, str)) and not isinstance(value, bool):
                try:
                    seed_list(value)
                except td3core.config.ConfigError as e:
                    problems.append(f"experiments.{name}.seeds.{scale}: {str(e).removeprefix('seeds: ')}")
        if isinstance(seeds, dict) and isinstance(steps, dict):
            for scale in sorted(set(seeds) ^ set(steps)):
                has, lacks = ("seeds", "steps") if scale in seeds else ("steps", "seeds")
                problems.append(f"experiments.{name}.{lacks}.{scale}: missing ({has} names the scale {scale!r})")
        every = exp.get("measure_every")
        for scale, n in every.items() if isinstance(every, dict) and isinstance(seeds, dict) else ():
            if scale not in seeds:
                problems.append(f"experiments.{name}.measure_every.{scale}: the experiment does not run at {scale!r}")
            elif (
                isinstance(n, int)
                and isinstance(steps, dict)
                and isinstance(steps.get(scale), int)
                and n > steps[scale]
            ):
                problems.append(
                    f"experiments.{name}.measure_every.{scale}: {n} is more than the {steps[scale]} steps of its "
                    "runs (to measure at the last step only, leave the scale out)"
                )
        if isinstance(envs, dict) and isinstance(seeds, dict):
            for scale in sorted(set(envs) - set(seeds)):
                problems.append(f"experiments.{name}.envs.{scale}: the experiment does not run at {scale!r} (no seeds)")
        if exp.get("kind") != "fixed_policy":
            if "actor_from" in exp:  # would be ignored
                problems.append(f"experiments.{name}.actor_from: only for kind: fixed_policy")
            continue
        src = exp.get("actor_from")
        if src not in exps:
            problems.append(f"experiments.{name}.actor_from: {src!r} is not an experiment")
            continue
        src_exp = exps[src] if isinstance(exps[src], dict) else {}
        for scale in seeds if isinstance(seeds, dict) else []:
            cfg = {"experiments": {name: exp, src: src_exp}, "scale": scale}
            src_envs = experiment_envs(cfg, src)
            for env in experiment_envs(cfg, name):
                if env not in src_envs:
                    problems.append(
                        f"experiments.{name}.envs: {env!r} is not a task of actor_from {src!r} at scale {scale!r}"
                    )
        # Each seed's actor comes from the same seed of the source (its first method).
        src_seeds = src_exp.get("seeds")
        if isinstance(seeds, dict) and isinstance(src_seeds, dict):
            for scale, n in seeds.items():
                have = src_seeds.get(scale)
                if have is None:
                    problems.append(f"experiments.{name}.seeds.{scale}: actor_from {src!r} does not run at {scale!r}")
                    continue
                try:
                    lacking = sorted(set(seed_list(n)) - set(seed_list(have)))
                except (td3core.config.ConfigError, TypeError, ValueError):
                    continue  # the schema names the bad value
                if lacking:
                    problems.append(
                        f"experiments.{name}.seeds.{scale}: actor_from {src!r} has no seed "
                        f"{td3core.config.seed_spec(lacking)} at that scale (its seeds: {have})"
                    )
    if problems:
        raise ConfigError("invalid config:\n  " + "\n  ".join(problems))


def _grid_problems(name: str, grid) -> list[str]:
    """What is wrong with an experiment's `grid:` (the schema has checked it maps keys to lists)."""
    problems = []
    for field, values in grid.items() if isinstance(grid, dict) else ():
        where = f"experiments.{name}.grid.{field}"
        if field in OWN_AXES:
            problems.append(f"{where}: {field} has its own key (experiments.{name}.{OWN_AXES[field]})")
        elif field in SCALE_FIELDS:
            problems.append(f"{where}: {field} is a setting of every run at a scale (scales.<scale>), not an axis")
        elif field not in td3core.config.FIELDS:
            fields = sorted(set(td3core.config.FIELDS) - set(OWN_AXES) - set(SCALE_FIELDS))
            problems.append(f"{where}: unknown hyper-parameter {field!r} (TD3Config fields: {', '.join(fields)})")
        else:
            for i, value in enumerate(values if isinstance(values, list) else []):
                try:
                    axis_value(field, value)
                except td3core.config.ConfigError as e:
                    problems.append(f"{where}[{i}]: {e}")
    return problems


def _task_lists(envs) -> list[tuple[str, list]]:
    """(where, tasks) of an experiment's `envs`: one list, or one per scale ('.locomotion')."""
    if isinstance(envs, list):
        return [("", envs)]
    if isinstance(envs, dict):
        return [(f".{scale}", tasks) for scale, tasks in envs.items() if isinstance(tasks, list)]
    return []


@functools.cache
def _registered_tasks() -> frozenset:
    import gymnasium

    return frozenset(gymnasium.envs.registry)


def _describe(option: dict) -> str:
    """'number > 0, <= 1' / "'default'": one alternative of a oneOf, in words."""
    if "const" in option:
        return repr(option["const"])
    bounds = [
        f"{op} {option[k]}"
        for k, op in (("exclusiveMinimum", ">"), ("minimum", ">="), ("exclusiveMaximum", "<"), ("maximum", "<="))
        if k in option
    ]
    return " ".join([str(option.get("type", "value"))] + ([", ".join(bounds)] if bounds else []))


# The protocol settings of every run at a scale that TD3Config defaults (the TD3 paper's protocol):
# a scale that does not name one gets TD3Config's value, written once in td3core/config.py.
PROTOCOL_FIELDS = ("eval_every", "eval_episodes", "checkpoint_every", "precision")
MEASUREMENT_FIELDS = ("value_states", "true_value_rollouts", "true_value_horizon")


def with_budgets(config: dict) -> dict:
    """A copy of config whose experiments carry their budget's seeds and steps (`budget: name` refers to
    config `budgets`), the experiment's own per-scale entries added on top (e.g. a locomotion scale)."""
    import copy

    config = copy.deepcopy(config)
    budgets = config.get("budgets") if isinstance(config, dict) else None
    for exp in (config.get("experiments") or {}).values() if isinstance(config, dict) else ():
        budget = budgets.get(exp.get("budget")) if isinstance(exp, dict) and isinstance(budgets, dict) else None
        for key in ("seeds", "steps") if isinstance(budget, dict) else ():
            own = exp.get(key)
            if isinstance(budget.get(key), dict) and (own is None or isinstance(own, dict)):
                exp[key] = {**budget[key], **(own or {})}
    return config


def _budget_problems(config: dict) -> list[str]:
    budgets = config.get("budgets") or {}
    names = sorted(budgets) if isinstance(budgets, dict) else []
    return [
        f"experiments.{name}.budget: unknown budget {exp['budget']!r} (budgets: {', '.join(names) or 'none'})"
        for name, exp in (config.get("experiments") or {}).items()
        if isinstance(exp, dict) and "budget" in exp and exp["budget"] not in names
    ]


def prepare(config: dict) -> None:
    """config as the workflow reads it, in place: checked (check_config, naming the bad key), budgets
    expanded into experiments, and defaults filled in: the schema's, then TD3Config's protocol."""
    from snakemake.utils import validate

    check_config(config)
    expanded = with_budgets(config)
    config.clear()
    config.update(expanded)
    validate(config, str(SCHEMA), set_default=True)
    defaults = {f: td3core.config.FIELDS[f].default for f in PROTOCOL_FIELDS + MEASUREMENT_FIELDS}
    for settings in config["scales"].values():
        for f in PROTOCOL_FIELDS:
            settings.setdefault(f, defaults[f])
        for f in MEASUREMENT_FIELDS:
            settings["measurement"].setdefault(f, defaults[f])


def load_config(path: Path = CONFIG, scale: str | None = None, overrides: dict | None = None) -> dict:
    """config.yaml checked, with budgets and defaults filled in (prepare: as the Snakefile sees it)."""
    import yaml

    config = yaml.safe_load(Path(path).read_text()) or {}
    if overrides:
        config.update(overrides)
    if scale is not None:
        config["scale"] = scale
    prepare(config)
    return config
