"""Runs that shipped tidy tables already hold (config `tables_from`): they count as finished.

A scale is extended from its shipped tables by asking for more runs than they hold (e.g. seeds 0-19
where they hold 0-9): the workflow trains only the runs the tables lack and aggregates the union
(aggregate_runs.py). A run is named by its resolved parameters (study_grid.Run.dir: method, tau, d,
grid fields, steps, seed and task), so a shipped run is one of the config's runs exactly when its
`run_dir` is. A run shipped in one experiment's tables and asked for by another that has no tables of
it (a part that shipped Table 3's experiments; the policy-delay figure asks for TD3 at d = 2 too) is
read by the other from the tables that hold it (its `holder`), relabelled as the other names it
(aggregate_runs.py): a run is trained once, whichever experiments show it. Refused by name, before
any job runs:
- a shipped run of an experiment that the config asks for again under another identity (the same
  method and seed, another folder: other steps, tau, d or task);
- a shipped run whose evaluation protocol or value measurement differs from the scale's (PROTOCOL).
A shipped run measured at fewer steps than its experiments now read (measure_every) is named, not
refused (missing_measurements), as a run trained here is. Plain Python (no Snakemake), like study_grid.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from . import study_grid, study_paths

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


def actor_dir(tables_from: str | Path, run_dir: str) -> Path:
    """Where a shipped run's final actor (actor.pt, run.json) is: beside the tables, in
    DEST/actors/<run folder below results/runs>/ (tables_from=DEST/tables; ship_results --actors)."""
    return Path(tables_from).parent / "actors" / Path(run_dir).relative_to(study_paths.RUNS_DIR)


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


def shipped(tables_from, cells_of: dict, settings: dict, presets_of) -> tuple[dict[str, dict[str, str]], list[str]]:
    """The shipped runs of each experiment and the problems that refuse the extension:
    {experiment: {run folder of one of its cells: the experiment whose shipped tables hold it}},
    the experiment itself where its own tables hold the run, else the first (by name) of the others
    asking for it whose tables do. cells_of: {experiment: [study_grid.Cell]} (the enabled ones);
    presets_of(env): the task's presets."""
    by_experiment: dict[str, dict[str, str]] = {}
    problems: list[str] = []
    holders: dict[str, set[str]] = {}  # run folder -> the experiments whose shipped tables hold it
    askers: dict[str, set[str]] = {}  # run folder -> the experiments asking for it
    for experiment, cells in cells_of.items():
        found: dict[str, str] = {}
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
                    found[m.run.dir] = experiment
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
    # A run that an asking experiment's tables hold is shipped for every experiment asking for it (its
    # protocol was checked above, in the holder's row).
    for run_dir, wanted in sorted(askers.items()):
        held = sorted(holders.get(run_dir, set()) & wanted)
        for experiment in wanted - set(held) if held else ():
            by_experiment[experiment][run_dir] = held[0]
    return by_experiment, problems


def missing_measurements(tables_from, shipped: dict[str, dict[str, str]], periods: dict) -> dict:
    """Shipped runs that lack value measurements an experiment now reads: {run: missing steps}, the
    twin of study_grid.missing_measurements for the runs trained here. shipped: as shipped() returns it;
    periods: study_grid.run_periods. What a run measured is what its holder's values table holds for it
    (its rows share the runs row's id columns: method, tau, d, steps, seed, grid fields); a config that
    reads it more often than it was measured would draw without those points, so the workflow names them."""
    holder = {run_dir: h for found in shipped.values() for run_dir, h in found.items()}
    measured: dict[Path, dict] = {}  # runs table -> _measured_steps of it
    missing = {}
    for run, wanted in periods.items():
        if run.dir not in holder:
            continue
        path = table_path(tables_from, holder[run.dir], run.env)
        if path not in measured:
            measured[path] = _measured_steps(path, table_path(tables_from, holder[run.dir], run.env, "values"))
        lacking = study_grid.lacking_steps(wanted, run.steps, *measured[path][run.dir])
        if lacking:
            missing[run] = lacking
    return missing


def _measured_steps(runs_path: Path, values_path: Path) -> dict[str, tuple[set[int], float | None]]:
    """{run folder: (the steps its values rows hold, its diverged_step or None)} of one shipped table."""
    runs = pd.read_csv(runs_path, dtype=str, keep_default_na=False)
    values = pd.read_csv(values_path, dtype=str, keep_default_na=False) if values_path.is_file() else runs.iloc[:0]
    ids = [c for c in runs.columns if c in values.columns and c != "experiment"]

    def key(table):
        return table[ids].agg("|".join, axis=1) if len(table) else pd.Series(dtype=str)

    steps = values["step"].astype(int).groupby(key(values)).agg(set).to_dict() if len(values) else {}
    return {
        row.run_dir: (steps.get(k, set()), float(row.diverged_step) if row.diverged_step else None)
        for row, k in zip(runs.itertuples(), key(runs))
    }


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
