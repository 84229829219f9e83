"""Runs that shipped tidy tables already hold (config `tables_from`): they count as finished.

A scale is extended from its shipped tables by asking for more runs than they hold (e.g. seeds 0-19
where they hold 0-9): the workflow trains only the runs the tables lack and aggregates the union
(aggregate_runs.py). A run is named by its resolved parameters (study_grid.Run.dir: method, tau, d,
grid fields, steps, seed and task), so a shipped run is one of the config's runs exactly when its
`run_dir` is. Refused by name, before any job runs:
- a shipped run of an experiment that the config asks for again under another identity (the same
  method and seed, another folder: other steps, tau, d or task);
- a shipped run whose evaluation protocol or value measurement differs from the scale's (PROTOCOL);
- a run shipped in one experiment's tables and not in another's that also asks for it.
Plain Python (no Snakemake), like study_grid.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from . import study_paths

# The run.json config fields that make two runs' evaluations comparable: how often and how many
# episodes they were evaluated on, when the policy started acting, how values were measured.
PROTOCOL = ("eval_every", "eval_episodes", "start_steps", "value_states", "true_value_rollouts", "true_value_horizon")


def tables_folder_problem(tables_from: str | Path) -> str | None:
    """Why `tables_from` is not a folder of shipped tidy tables, or None. The tables are at the folder's
    own level, another task's in its task subfolders (Hopper-v5/); a folder holding them only deeper
    (a scale's folder, not its tables/) is refused with the folder that would work, since reading it
    as "nothing shipped" would train the whole scale again."""
    folder = Path(tables_from)
    if not folder.is_dir():
        return f"tables_from={tables_from}: no such folder"
    if any(folder.glob("*_runs.csv")) or any(folder.glob("*-v[0-9]*/*_runs.csv")):
        return None
    below = sorted({p.parent for p in folder.glob("**/*_runs.csv")})
    if below:
        found = ", ".join(str(p) for p in below[:3]) + (f" and {len(below) - 3} more" if len(below) > 3 else "")
        return (
            f"tables_from={tables_from}: no tidy tables at its own level; found some below it in {found}:"
            f" give tables_from={below[0]}"
        )
    return f"tables_from={tables_from}: no shipped tidy tables (<experiment>_runs.csv) there"


def summary(problems: list[str], limit: int = 8) -> list[str]:
    """At most `limit` problems, then how many more: one scale's tables at another scale name every run
    (over a hundred lines), while the first few already say what is wrong."""
    if len(problems) <= limit:
        return problems
    return [*problems[:limit], f"... and {len(problems) - limit} more like these (tables of another scale?)"]


def table_path(tables_from: str | Path, experiment: str, env: str, kind: str = "runs") -> Path:
    """Where a scale's shipped tidy table of one experiment on one task is."""
    return Path(tables_from) / f"{study_paths.envdir(env)}{experiment}_{kind}.csv"


def expected_protocol(settings: dict, presets: dict, method: str) -> dict:
    """The PROTOCOL values every run of a scale is trained with (start_steps: the task's own where the
    scale names none; presets: that task's)."""
    m = settings["measurement"]
    start = settings["start_steps"] if settings["start_steps"] is not None else presets[method]["start_steps"]
    return {
        "eval_every": settings["eval_every"],
        "eval_episodes": settings["eval_episodes"],
        "start_steps": start,
        **{f: m[f] for f in ("value_states", "true_value_rollouts", "true_value_horizon")},
    }


def shipped(tables_from, members: dict, settings: dict, presets_of) -> tuple[dict[str, set[str]], list[str]]:
    """The shipped runs of each experiment ({experiment: its members' run folders the tables hold}) and
    the problems that refuse the extension. members: {experiment: [study_grid.Member]} (the enabled
    ones); presets_of(env): the task's presets."""
    by_experiment: dict[str, set[str]] = {}
    problems: list[str] = []
    holders: dict[str, set[str]] = {}  # run folder -> the experiments whose shipped tables hold it
    askers: dict[str, set[str]] = {}  # run folder -> the experiments asking for it
    for experiment, cells in members.items():
        found: set[str] = set()
        for env in dict.fromkeys(m.env for m in cells):
            path = table_path(tables_from, experiment, env)
            mine = [m for m in cells if m.env == env]
            for m in mine:
                askers.setdefault(m.run.dir, set()).add(experiment)
            if not path.is_file():
                continue
            table = pd.read_csv(path)
            rows = {r["run_dir"]: r for _, r in table.iterrows()}
            for run_dir in rows:
                holders.setdefault(run_dir, set()).add(experiment)
            for m in mine:
                row = rows.get(m.run.dir)
                if row is not None:
                    found.add(m.run.dir)
                    problems += _protocol_problems(path, row, settings, presets_of(env), m)
                    continue
                # The same cell shipped under another identity: the config would mix two kinds of run.
                for other in table[(table["method"] == m.method) & (table["seed"] == m.seed)].itertuples():
                    problems.append(
                        f"{path}: shipped run {other.run_dir} ({m.method}, seed {m.seed}) is not the config's"
                        f" {m.run.dir} ({_differences(other, m)}); extend a scale with the runs it shipped, or"
                        " build this one without tables_from"
                    )
        by_experiment[experiment] = found
    for run_dir, wanted in sorted(askers.items()):
        held = holders.get(run_dir, set()) & wanted
        if held and held != wanted:
            problems.append(
                f"{tables_from}: run {run_dir} is shipped in the tables of {', '.join(sorted(held))} but not of"
                f" {', '.join(sorted(wanted - held))}, which also ask for it"
            )
    return by_experiment, problems


def _protocol_problems(path: Path, row, settings: dict, presets: dict, m) -> list[str]:
    want = expected_protocol(settings, presets, m.run.method.removeprefix("fixed-"))
    return [
        f"{path}: shipped run {m.run.dir} has {field} {row[f'config.{field}']!r}, the scale's runs {value!r}:"
        f" their evaluations would not compare (scales.<scale>.{field}, or measurement.{field})"
        for field, value in want.items()
        if f"config.{field}" in row and float(row[f"config.{field}"]) != float(value)
    ]


def _differences(row, m) -> str:
    diffs = [
        f"{name} {getattr(row, col)!r} shipped, {want!r} now"
        for name, col, want in (
            ("steps", "steps", m.steps),
            ("tau", "tau", m.tau),
            ("d", "d", m.d),
            ("task", "env", m.env),
        )
        if str(getattr(row, col)) != str(want) and not _same_number(getattr(row, col), want)
    ]
    return "; ".join(diffs) or "another run folder: a grid field differs"


def _same_number(a, b) -> bool:
    try:
        return float(a) == float(b)
    except (TypeError, ValueError):
        return False
