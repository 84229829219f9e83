"""config.yaml checked and prepared: every problem named by its key, budgets and defaults filled in.

check_config lists every schema violation (workflow/schemas/config.schema.yaml) as 'key.path:
problem', and what the schema cannot say: method names and precisions (td3core.config's registries,
not copies in the schema), grid axes, tasks, seeds, measurement periods and fixed-policy sources.
prepare() is what the Snakefile runs; load_config() is the same for scripts and tests.
"""

from __future__ import annotations

import functools
import re
from pathlib import Path

import yaml

from .study_grid import METHOD_ORDER, OWN_AXES, axis_value, experiment_envs, seed_list
from .study_paths import REPO, td3core

SCHEMA = REPO / "workflow" / "schemas" / "config.schema.yaml"
CONFIG = REPO / "config.yaml"
# The scales, as the schema's `scale` enum names them (written there once).
SCALES = tuple(yaml.safe_load(SCHEMA.read_text())["properties"]["scale"]["enum"])
# TD3Config fields every run of a scale shares (scales.<scale>): no experiment's grid may sweep them.
SCALE_FIELDS = ("eval_every", "eval_episodes", "start_steps", "checkpoint_every", "precision")
SCALE_FIELDS += ("value_states", "true_value_rollouts", "true_value_horizon", *td3core.config.SCHEDULE_FIELDS)


class ConfigError(ValueError):
    """A bad config.yaml; the message names the key."""


def _where(path) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "(top level)"


def check_config(config: dict, schema_path: Path = SCHEMA) -> None:
    """Raise ConfigError listing every problem as 'key.path: problem' (short, no schema dump).

    Snakemake's own `validate` (which also fills in defaults) reports the schema's problems, but
    with the whole schema printed; this runs first so that the user sees the key at once.
    """
    problems = _budget_problems(config) if isinstance(config, dict) else []
    config = with_budgets(config)  # an experiment's budget gives its seeds and steps
    problems += _schema_problems(config, schema_path)
    # What the schema cannot express: names from td3core's registries (not copies in the schema),
    # and cross-references between keys.
    problems += _precision_problems(config.get("scales", {}) if isinstance(config, dict) else {})
    problems += _plan_problems(config.get("scales", {}) if isinstance(config, dict) else {})
    exps = config.get("experiments", {}) if isinstance(config, dict) else {}
    for name, exp in exps.items() if isinstance(exps, dict) else ():
        if isinstance(exp, dict):
            problems += _experiment_problems(name, exp, exps)
    if problems:
        raise ConfigError("invalid config:\n  " + "\n  ".join(problems))


def _schema_problems(config, schema_path: Path) -> list[str]:
    """Every violation of the schema, one line each, naming its key."""
    import jsonschema

    schema = yaml.safe_load(Path(schema_path).read_text())
    validator = jsonschema.validators.validator_for(schema)(schema)
    problems = []
    for err in sorted(validator.iter_errors(config), key=lambda e: list(map(str, e.absolute_path))):
        where = _where(err.absolute_path)
        if err.validator == "additionalProperties":
            allowed = sorted(err.schema.get("properties", {}))
            patterns = list(err.schema.get("patternProperties", {}))
            named = [k for k in err.instance if k not in allowed and not any(re.match(p, k) for p in patterns)]
            for key in sorted(named):
                key_where = f"{where}.{key}" if err.absolute_path else key
                moved = " (when to measure is per experiment: experiments.<name>.measure_every)"
                hint = moved if key == "measure_every" and where.endswith("measurement") else ""
                rule = (
                    f"allowed here: {', '.join(allowed)}" if allowed else f"a name here matches {' or '.join(patterns)}"
                )
                problems.append(f"{key_where}: unknown key {key!r} ({rule}){hint}")
            continue
        if err.validator == "enum":
            msg = f"{err.instance!r} is not one of {', '.join(map(str, err.validator_value))}"
        elif err.validator == "oneOf":
            msg = f"{err.instance!r} is not valid; expected " + " or ".join(_describe(o) for o in err.validator_value)
        else:
            msg = err.message
        problems.append(f"{where}: {msg}")
    return problems


def _precision_problems(scales) -> list[str]:
    """Precisions are td3core.config.PRECISIONS."""
    problems = []
    for scale, settings in scales.items() if isinstance(scales, dict) else ():
        precision = settings.get("precision") if isinstance(settings, dict) else None
        if precision is not None and precision not in td3core.config.PRECISIONS:
            problems.append(
                f"scales.{scale}.precision: unknown precision {precision!r}"
                f" (precisions: {', '.join(td3core.config.PRECISIONS)})"
            )
    return problems


def merge(into: dict, more: dict) -> None:
    """Nested dicts merged key by key, other values replaced, as Snakemake merges config files
    (snakemake.utils.update_config)."""
    for key, value in more.items():
        if isinstance(value, dict) and isinstance(into.get(key), dict):
            merge(into[key], value)
        else:
            into[key] = value


def _plan_problems(scales) -> list[str]:
    """A scale's pre-registered family names known methods on seeds that parse (parse_seeds)."""
    problems = []
    for scale, settings in scales.items() if isinstance(scales, dict) else ():
        plan = settings.get("plan") if isinstance(settings, dict) else None
        if not isinstance(plan, dict):
            continue
        for key in ("compare", "order"):
            for i, method in enumerate(plan.get(key) if isinstance(plan.get(key), list) else []):
                if isinstance(method, str) and method not in METHOD_ORDER:
                    known = ", ".join(METHOD_ORDER)
                    problems.append(f"scales.{scale}.plan.{key}[{i}]: unknown method {method!r} (methods: {known})")
        if isinstance(plan.get("seeds"), str):
            try:
                td3core.config.parse_seeds(plan["seeds"])
            except td3core.config.ConfigError as e:
                problems.append(f"scales.{scale}.plan.{e}")
    return problems


def _experiment_problems(name: str, exp: dict, exps: dict) -> list[str]:
    """One experiment: its methods, grid, tasks, seeds and steps, measurement periods, fixed actors."""
    problems = []
    methods = exp.get("methods")
    for i, method in enumerate(methods if isinstance(methods, list) else []):
        if isinstance(method, str) and method not in METHOD_ORDER:
            problems.append(
                f"experiments.{name}.methods[{i}]: unknown method {method!r} (methods: {', '.join(METHOD_ORDER)})"
            )
    problems += _grid_problems(name, exp.get("grid"))
    problems += _task_problems(name, exp)
    problems += _budget_shape_problems(name, exp)
    problems += _method_seeds_problems(name, exp)
    if exp.get("kind") == "fixed_policy":
        problems += _fixed_policy_problems(name, exp, exps)
    elif "actor_from" in exp:  # would be ignored
        problems.append(f"experiments.{name}.actor_from: only for kind: fixed_policy")
    return problems


def _task_problems(name: str, exp: dict) -> list[str]:
    """Tasks registered in gymnasium, and per-scale tasks only at scales the experiment runs at."""
    problems = []
    envs, seeds = exp.get("envs"), exp.get("seeds")
    for where, tasks in _task_lists(envs):
        for i, env in enumerate(tasks):
            if isinstance(env, str) and env not in _registered_tasks():
                problems.append(
                    f"experiments.{name}.envs{where}[{i}]: unknown task {env!r} (not registered in gymnasium)"
                )
    if isinstance(envs, dict) and isinstance(seeds, dict):
        for scale in sorted(set(envs) - set(seeds)):
            problems.append(f"experiments.{name}.envs.{scale}: the experiment does not run at {scale!r} (no seeds)")
    return problems


def _budget_shape_problems(name: str, exp: dict) -> list[str]:
    """Seeds readable, seeds and steps naming the same scales, measurement periods within the runs."""
    problems = []
    seeds, steps, every = exp.get("seeds"), exp.get("steps"), exp.get("measure_every")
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
    for scale, n in every.items() if isinstance(every, dict) and isinstance(seeds, dict) else ():
        if scale not in seeds:
            problems.append(f"experiments.{name}.measure_every.{scale}: the experiment does not run at {scale!r}")
        elif isinstance(n, int) and isinstance(steps, dict) and isinstance(steps.get(scale), int) and n > steps[scale]:
            problems.append(
                f"experiments.{name}.measure_every.{scale}: {n} is more than the {steps[scale]} steps of its "
                "runs (to measure at the last step only, leave the scale out)"
            )
    return problems


def _method_seeds_problems(name: str, exp: dict) -> list[str]:
    """method_seeds: a method of the experiment at a scale it runs at, with readable seeds."""
    problems = []
    given, seeds, methods = exp.get("method_seeds"), exp.get("seeds"), exp.get("methods")
    for scale, per_method in given.items() if isinstance(given, dict) else ():
        if isinstance(seeds, dict) and scale not in seeds:
            problems.append(f"experiments.{name}.method_seeds.{scale}: the experiment does not run at {scale!r}")
        for method, value in per_method.items() if isinstance(per_method, dict) else ():
            where = f"experiments.{name}.method_seeds.{scale}.{method}"
            if isinstance(methods, list) and method not in methods:
                problems.append(f"{where}: not one of the experiment's methods ({', '.join(map(str, methods))})")
            elif isinstance(value, (int, str)) and not isinstance(value, bool):
                try:
                    seed_list(value)
                except td3core.config.ConfigError as e:
                    problems.append(f"{where}: {str(e).removeprefix('seeds: ')}")
    return problems


def typed_overrides(overrides: dict) -> dict:
    """--config values as a config file would read them. Snakemake parses a nested value (a dict or a
    list given with --config) with YAML's base loader, which keeps every scalar as text: {"quick": 5}
    arrives as {"quick": "5"}. Each such scalar is read again as YAML reads it unquoted, so that 5 is
    a number and "10-19" stays text; top-level values (scale=quick) are Snakemake's already."""

    def again(value):
        if isinstance(value, dict):
            return {k: again(v) for k, v in value.items()}
        if isinstance(value, list):
            return [again(v) for v in value]
        if isinstance(value, str):
            import yaml

            try:
                read = yaml.safe_load(value)
            except yaml.YAMLError:
                return value
            return read if isinstance(read, (int, float, bool)) else value
        return value

    return {k: again(v) if isinstance(v, (dict, list)) else v for k, v in overrides.items()}


def _fixed_policy_problems(name: str, exp: dict, exps: dict) -> list[str]:
    """A fixed-policy experiment's source: an experiment with its tasks and, per scale, its seeds (each
    seed's actor is the same seed of the source's first method)."""
    src, seeds = exp.get("actor_from"), exp.get("seeds")
    if src not in exps:
        return [f"experiments.{name}.actor_from: {src!r} is not an experiment"]
    problems = []
    src_exp = exps[src] if isinstance(exps[src], dict) else {}
    for scale in seeds if isinstance(seeds, dict) else []:
        cfg = {"experiments": {name: exp, src: src_exp}, "scale": scale}
        src_envs = experiment_envs(cfg, src)
        for env in experiment_envs(cfg, name):
            if env not in src_envs:
                problems.append(
                    f"experiments.{name}.envs: {env!r} is not a task of actor_from {src!r} at scale {scale!r}"
                )
    src_seeds = src_exp.get("seeds")
    for scale, n in seeds.items() if isinstance(seeds, dict) and isinstance(src_seeds, dict) else ():
        have = src_seeds.get(scale)
        if have is None:
            problems.append(f"experiments.{name}.seeds.{scale}: actor_from {src!r} does not run at {scale!r}")
            continue
        if exp.get("enabled", True):  # the actors are its source's first method's runs, on its seeds there
            first = (src_exp.get("methods") or [None])[0]
            have = ((src_exp.get("method_seeds") or {}).get(scale) or {}).get(first, have)
        try:
            lacking = sorted(set(seed_list(n)) - set(seed_list(have)))
        except (td3core.config.ConfigError, TypeError, ValueError):
            continue  # the schema names the bad value
        if lacking:
            problems.append(
                f"experiments.{name}.seeds.{scale}: actor_from {src!r} has no seed "
                f"{td3core.config.seed_spec(lacking)} at that scale (its seeds: {have})"
            )
    return problems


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


def load_config(path: Path = CONFIG, scale: str | None = None, overrides: dict | None = None, configfiles=()) -> dict:
    """config.yaml with its --configfile files and --config overrides merged on top, as Snakemake
    merges them (merge), checked, with budgets and defaults filled in (prepare: as the Snakefile sees it)."""
    import yaml

    config = yaml.safe_load(Path(path).read_text()) or {}
    for extra in configfiles:
        merge(config, yaml.safe_load(Path(extra).read_text()) or {})
    merge(config, overrides or {})
    if scale is not None:
        config["scale"] = scale
    prepare(config)
    return config
