"""The study's plan, built once per invocation from the checked config and the shipped tables
(tables_from): every experiment's cells, the runs the shipped tables hold, each run's measurement
steps, the training groups of the runs still to train, and which experiment each exhibit reads.

The workflow (common.smk), the start-up cost line (cost.announcement) and the planning tool
(study_cost.py) read this one object instead of each deriving its pieces; `BUILDS` counts the builds,
so that a test can hold the workflow to one. Plain Python (no Snakemake), like study_grid.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

from . import shipped_runs, study_grid, study_paths

BUILDS = 0  # plans built in this process (tests: the workflow builds one per invocation)
# The files of a run that its experiments' aggregation reads: training's, and the final evaluation's.
AGGREGATED_FILES = ("evaluations.csv", "values.csv", "run.json", "final_evaluation.csv")


class PlanError(ValueError):
    """The shipped tables cannot be read: the message names the folder and what is wrong with it.
    `of_folder`: the folder holds no tables at its own level (a path seen from the wrong place, or a
    scale's folder for its tables folder), not tables with a problem."""

    def __init__(self, message: str, of_folder: bool = False):
        super().__init__(message)
        self.of_folder = of_folder


@dataclass(frozen=True)
class StudyPlan:
    config: dict
    scale: str
    presets: dict
    tables_from: str | None
    cells: dict[str, list[study_grid.Cell]]
    """Every experiment's cells at the scale, enabled or not (study_grid.experiment_cells)."""
    shipped: dict[str, dict[str, str]]
    """{experiment: {run folder the shipped tables hold: the experiment whose tables hold it}}."""
    periods: dict[study_grid.Run, tuple[int, ...]]
    """Each enabled run's measurement periods (study_grid.run_periods)."""
    groups: list[study_grid.RunGroup]
    """The training jobs: every enabled run not shipped, grouped (study_grid.study_groups)."""

    @functools.cached_property
    def shipped_runs(self) -> set[str]:
        """Every run folder the shipped tables hold."""
        return set().union(*self.shipped.values())

    @functools.cached_property
    def tasks(self) -> list[str]:
        """The tasks of any experiment (each exhibit and table rule has an {envdir} for its task)."""
        return sorted({c.env for cells in self.cells.values() for c in cells})

    def enabled(self, experiment: str, env: str | None = None) -> bool:
        """Whether `rule all` builds this experiment (of any kind) and its exhibits (on task env)."""
        return bool(study_grid.exhibit_experiments(self.config, [experiment], env, self.scale))

    def enabled_tasks(self) -> list[tuple[str, str]]:
        """(experiment, task) of every enabled experiment on each of its tasks."""
        return [
            (e, env)
            for e in study_grid.experiment_names(self.config, scale=self.scale)
            for env in study_grid.experiment_envs(self.config, e, self.scale)
        ]

    def exhibit_experiments(self, ex, env: str | None = None) -> list[str]:
        """The experiments exhibit ex shows on task env; one that does not read them all reads the first."""
        return study_grid.exhibit_experiments(self.config, ex.experiments, env, self.scale)

    # --- what an experiment's aggregation on one task reads ----------------------------------------------

    def run_files(self, experiment: str, env: str) -> list[str]:
        """The run files it reads (only its own runs: targeted rebuilds), of the runs trained here (not
        those the shipped tables hold)."""
        held = self.shipped_runs
        runs = dict.fromkeys(m.run for m in self.cells[experiment] if m.env == env and m.run.dir not in held)
        return [f"{run.dir}/{f}" for run in runs for f in AGGREGATED_FILES]

    def cell_rows(self, experiment: str, env: str) -> list[dict]:
        """Its cells (study_grid.Cell.row), each marked shipped (in the experiment's own shipped
        tables) or trained here; a run that another experiment's shipped tables hold has shipped_from,
        those tables ({kind: path})."""
        found = self.shipped.get(experiment, {})
        rows = []
        for m in self.cells[experiment]:
            if m.env != env:
                continue
            holder = found.get(m.run.dir)
            rows.append(m.row() | {"shipped": holder == experiment})
            if holder not in (None, experiment):
                rows[-1]["shipped_from"] = self.shipped_tables(holder, env)
        return rows

    def shipped_tables(self, experiment: str, env: str) -> dict[str, str]:
        """{kind: path} of the experiment's shipped tidy tables that exist (tables_from), else {}."""
        if not self.tables_from:
            return {}
        kinds = study_paths.TIDY_KINDS
        paths = {kind: shipped_runs.table_path(self.tables_from, experiment, env, kind) for kind in kinds}
        return {kind: str(p) for kind, p in paths.items() if p.is_file()}

    def aggregation_tables(self, experiment: str, env: str) -> list[str]:
        """The shipped tables it reads: its own, and those of the experiments holding runs it shares."""
        own = list(self.shipped_tables(experiment, env).values())
        others = [p for row in self.cell_rows(experiment, env) for p in row.get("shipped_from", {}).values()]
        return list(dict.fromkeys(own + others))


def build(config: dict, presets: dict | None = None, tables_from: str | None = None, scale: str | None = None):
    """The plan of `config` (checked, defaults filled: study_config.prepare) at `scale` (default its
    own), with the runs the tables of `tables_from` hold counted as in. PlanError where they cannot be
    read: a folder without tables at its own level is refused, not read as "nothing shipped" (that
    would train the whole scale again)."""
    global BUILDS
    BUILDS += 1
    scale = scale or config["scale"]
    presets = presets if presets is not None else study_grid.load_presets()
    cells = {
        name: study_grid.experiment_cells(config, name, presets, scale)
        for name in study_grid.experiment_names(config, enabled_only=False, scale=scale)
    }
    shipped = {}
    if tables_from:
        problem = shipped_runs.tables_folder_problem(tables_from)
        if problem:
            raise PlanError(problem, of_folder=True)
        enabled = {e: cells[e] for e in study_grid.experiment_names(config, scale=scale)}
        shipped, problems = shipped_runs.shipped(tables_from, enabled, config["scales"][scale], study_grid.load_presets)
        if problems:
            raise PlanError(f"tables_from={tables_from}:\n  " + "\n  ".join(shipped_runs.summary(problems)))
    periods = study_grid.run_periods(config, presets, scale)
    held = set().union(*shipped.values())
    groups = study_grid.study_groups(config, presets, scale, finished=held, periods=periods)
    return StudyPlan(config, scale, presets, tables_from, cells, shipped, periods, groups)
