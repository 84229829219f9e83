"""Where a run's files live and how parameters read in folder names: the study's path conventions.

A run's folder is named by its resolved parameters (study_grid.Run.dir); the study's task's runs
live in results/runs/ itself (results/runs/td3/...), any other task's one folder down
(results/runs/Hopper-v5/td3/...). The workflow's modules read the study's settings from
td3core.config, which imports no torch.
"""

from __future__ import annotations

from pathlib import Path

import td3core.config

REPO = Path(__file__).resolve().parents[2]  # the checkout: this package is two folders down

seed_spec = td3core.config.seed_spec  # [0, 1, 2, 5] -> '0-2,5', for the tables that name seeds
# The study's task: its runs, tables and figures sit in results/{runs,tables,figures}/ themselves.
DEFAULT_ENV = td3core.config.FIELDS["env_id"].default
# The files a finished run writes (docs/run-contract.md); never the checkpoint.
RUNS_DIR = "results/runs"
RUN_FILES = ("evaluations.csv", "values.csv", "run.json", "actor.pt", "critic.pt")
# The tidy tables of an experiment, results/tables/{envdir}{experiment}_{kind}.csv (aggregate_runs.py).
TIDY_KINDS = ("evaluations", "values", "runs", "final")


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


def path_text(value) -> str:
    """A hyper-parameter's value in a folder name: 0.1 -> '0.1', True -> 'true', (400, 300) -> '400-300'."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, (list, tuple)):
        return "-".join(map(path_text, value))
    return fmt_float(value) if isinstance(value, float) else str(value)


def cli_text(value) -> str:
    """A hyper-parameter's value on td3core's command line: True -> 'true', (400, 300) -> '400,300'."""
    if isinstance(value, (list, tuple)):
        return ",".join(map(cli_text, value))
    return path_text(value)
