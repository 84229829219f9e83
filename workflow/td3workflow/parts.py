"""A scale trained in parts: the runs that are in, the groups to train next within a machine's hours,
and the config of the tables of the runs that will then be in.

A part holds whole groups (one run each where `group_seeds` is 1): a run is never shortened, and a
group that would not finish within the hours on the machine at hand is not planned. Groups are taken
in a priority order of methods (the plan's), each placed on the core that frees first; one that does
not fit is skipped for a later, cheaper one that does. The part's command names its rules in that
order, and the workflow starts named train rules in the order named (priorities), so the part runs
as planned.

The part's tables config restricts each enabled experiment to the runs that are in after the part
(shipped ones and the part's): `methods` to those with a run in, `method_seeds` to the seeds a method
has so far, `enabled: false` where none is in; so the tables, and every exhibit drawn from them,
hold exactly the runs that are in. Plain Python (no Snakemake), like study_grid.
"""

from __future__ import annotations

from dataclasses import dataclass

from . import cost, study_grid


@dataclass(frozen=True)
class Planned:
    """One group of the part, with its estimated core-seconds and the core it runs on."""

    group: study_grid.RunGroup
    label: str
    """The method as the experiments name it (td3-dp, not td3 at d = 1): the plan's order and the rate read it."""
    seconds: float
    core: int


def run_labels(config: dict, presets: dict, scale: str) -> dict[str, list[str]]:
    """{run folder: the method names its enabled experiments give it}, in the experiments' order."""
    labels: dict[str, dict[str, None]] = {}
    for name in study_grid.experiment_names(config, scale=scale):
        for m in study_grid.experiment_cells(config, name, presets, scale):
            labels.setdefault(m.run.dir, {})[m.method] = None
    return {run: list(names) for run, names in labels.items()}


def label_of(group: study_grid.RunGroup, labels: dict[str, list[str]], order: list[str]) -> str:
    """The name a group is planned and rated under: of its run's names, the first in `order`, a name
    other than its folder's method (td3-dp for td3 at d = 1) before that one."""
    names = labels.get(group.runs[0].dir) or [group.method]
    specific = [n for n in names if n != group.method] or names
    return min(specific, key=lambda n: order.index(n) if n in order else len(order))


def group_seconds(
    config: dict,
    group: study_grid.RunGroup,
    scale: str,
    steps_per_second: float,
    per_copy_step: float,
    done=frozenset(),
):
    """Estimated core-seconds of one group's job: the learning member-steps of its runs not `done` at the
    rate, and their value measurements at the seconds per copy-step (cost.run_seconds)."""
    rate = {True: per_copy_step, False: per_copy_step}
    return sum(
        sum(cost.run_seconds(config, r, group.measure_every, scale, steps_per_second, rate))
        for r in group.runs
        if r.dir not in done
    )


def trainable(groups, done: set[str]) -> tuple[list[study_grid.RunGroup], list[study_grid.RunGroup]]:
    """(groups a part can train, fixed-policy groups that wait): a group with runs left to train, whose
    fixed actors, if it has any, are `done`: finished here (results/runs: a job reads them from there,
    and a part does not order one group after another) or shipped (their actors beside the tables)."""
    ready, waiting = [], []
    for g in groups:
        if all(r.dir in done for r in g.runs):
            continue
        (waiting if g.actors and not all(a.dir in done for a in g.actors) else ready).append(g)
    return ready, waiting


def estimates(
    config: dict,
    presets: dict,
    scale: str,
    groups,
    rates: dict[str, tuple[float, float]],
    order: list[str],
    done=frozenset(),
) -> list[tuple[str, study_grid.RunGroup, float]]:
    """(method name, group, estimated core-seconds of its runs not `done`) of each group, in `order` of
    its method, then seed.

    rates: {method name: (learning member-steps per second, seconds per copy-step)}; a name missing
    from it is rated as the first of `rates`."""
    labels = run_labels(config, presets, scale)
    keyed = sorted(
        ((label_of(g, labels, order), g) for g in groups),
        key=lambda lg: (order.index(lg[0]) if lg[0] in order else len(order), lg[1].seeds, lg[1].id),
    )
    first = next(iter(rates.values()))
    return [(label, g, group_seconds(config, g, scale, *rates.get(label, first), done=done)) for label, g in keyed]


def plan(estimated: list[tuple[str, study_grid.RunGroup, float]], hours: float, cores: int) -> list[Planned]:
    """The next part: the groups of `estimated` (estimates: in priority order), each on the core that
    frees first, as long as that core still finishes within `hours`; one that does not fit is left
    for a later part and a cheaper one after it may still fit."""
    budget = hours * 3600
    free = [0.0] * cores
    part = []
    for label, group, seconds in estimated:
        core = min(range(cores), key=lambda c: free[c])
        if free[core] + seconds <= budget:
            free[core] += seconds
            part.append(Planned(group, label, seconds, core))
    return part


def tables_config(config: dict, presets: dict, scale: str, runs_in: set[str]) -> dict:
    """The config overrides whose experiments hold exactly the runs in `runs_in` (a --configfile on top
    of the scale's own): per enabled experiment its methods with a run in, the seeds a method has where
    it has fewer than the experiment's, or enabled: false where it has none in. A (method, seed) is in
    when every cell of it is (an experiment with tau, d or grid axes has several)."""
    experiments = {}
    for name in study_grid.experiment_names(config, scale=scale):
        exp = config["experiments"][name]
        cells = study_grid.experiment_cells(config, name, presets, scale)
        seeds_in: dict[str, dict[int, bool]] = {}  # method -> seed -> whether its run is in
        for m in cells:
            seeds = seeds_in.setdefault(m.method, {})
            seeds[m.seed] = seeds.get(m.seed, True) and m.run.dir in runs_in
        have = {method: sorted(s for s, ok in seeds.items() if ok) for method, seeds in seeds_in.items()}
        methods = [method for method in exp["methods"] if have.get(method)]
        if not methods:
            experiments[name] = {"enabled": False}
            continue
        if exp.get("kind") == "fixed_policy" and any(have[m] != sorted(seeds_in[m]) for m in methods):
            experiments[name] = {"enabled": False}  # its seeds follow its source's: only whole
            continue
        own = study_grid.seed_list(exp["seeds"][scale])
        fewer = {method: have[method] for method in methods if have[method] != own}
        entry: dict = {"methods": methods}
        if fewer:
            entry["method_seeds"] = {scale: fewer}
        if methods != list(exp["methods"]) or fewer:
            experiments[name] = entry
    return {"experiments": experiments}


def _config_words(configfiles: list[str], scale: str, tables_from: str | None) -> str:
    files = f" --configfile {' '.join(['config.yaml', *configfiles])}" if configfiles else ""
    shipped = f" tables_from={tables_from}" if tables_from else ""
    return f"{files} --config scale={scale}{shipped}"


def train_command(part: list[Planned], cores: int, configfiles: list[str], scale: str, tables_from: str | None) -> str:
    """The snakemake command that trains exactly the part's groups (their rules, by name: targets go
    before --config), named in the plan's order, which is the order they start in (priorities)."""
    rules = " ".join(p.group.rule_name for p in part)
    return f".venv/bin/snakemake {rules} --cores {cores}{_config_words(configfiles, scale, tables_from)}"


def priorities(words: list[str], rule_names: list[str]) -> dict[str, int]:
    """The Snakemake priority of each train rule among `words` (the command line's): the first named the
    highest, every other train rule 0. As a core frees, Snakemake starts the ready job of highest
    priority, so the jobs start in the order named, which is how `plan` placed them on the cores; left
    to itself it may start two short jobs together and end a long one alone, past the part's hours."""
    known = set(rule_names)
    named = list(dict.fromkeys(w for w in words if w in known))
    return {r: len(named) - i for i, r in enumerate(named)}


def tables_command(cores: int, configfiles: list[str], part_config: str, scale: str, tables_from: str | None) -> str:
    """The snakemake command that, after the part, gives its runs their final evaluations and builds the
    tables and exhibits of every run that is in, training nothing."""
    return f".venv/bin/snakemake --cores {cores}{_config_words([*configfiles, part_config], scale, tables_from)}"
