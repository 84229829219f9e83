"""The study's plan (td3workflow.plan): built once per workflow invocation, and what it holds read
against config.yaml by hand."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
from snakemake.api import SnakemakeApi
from snakemake.settings.types import ConfigSettings, DAGSettings, OutputSettings, ResourceSettings, StorageSettings
from workflow_support import REPO

from td3workflow import exhibits, plan, study_config, study_grid


def test_the_workflow_builds_one_plan_per_invocation(tmp_path, monkeypatch):
    """A dry run of the smoke scale, in this process: one plan, one pass over the runs' measurement
    periods (the workflow, its groups and its cost line read them from the plan)."""
    calls = []
    periods = study_grid.run_periods
    monkeypatch.setattr(study_grid, "run_periods", lambda *a, **k: calls.append(1) or periods(*a, **k))
    before = plan.BUILDS
    with SnakemakeApi(OutputSettings(quiet=None)) as api:
        workflow = api.workflow(
            snakefile=REPO / "Snakefile",
            workdir=tmp_path,
            config_settings=ConfigSettings(config={"scale": "smoke"}),
            resource_settings=ResourceSettings(cores=1),
            storage_settings=StorageSettings(),
        )
        workflow.dag(DAGSettings()).execute_workflow(executor="dryrun")
    assert plan.BUILDS - before == 1
    assert len(calls) == 1
    assert not (tmp_path / "results").exists()


def test_the_plan_of_the_paper_scale_with_its_shipped_tables():
    """docs/results/paper: Table 3's six methods at 10 seeds (60 runs, table3.yaml); the runs its
    tables hold (counted here from returns_table_runs.csv) are in, the others its groups, one run each."""
    paper = REPO / "docs/results/paper"
    config = study_config.load_config(scale="paper", configfiles=[paper / "table3.yaml"])
    p = plan.build(config, tables_from=str(paper / "tables"))
    in_tables = set(pd.read_csv(paper / "tables/returns_table_runs.csv")["run_dir"])
    assert p.shipped_runs == in_tables and 0 < len(in_tables) <= 60
    assert len(p.groups) == 60 - len(in_tables) and {len(g.runs) for g in p.groups} == {1}
    assert not {r.dir for g in p.groups for r in g.runs} & p.shipped_runs
    assert p.exhibit_experiments(exhibits.BY_NAME["table3_returns"], "Reacher-v5")[0] == "returns_table"


def test_an_exhibit_reads_the_first_of_its_experiments_the_scale_runs():
    """Table 3 reads returns_table where a scale runs it, the ablations at the horizon scale (which runs
    only them); on a task none of its experiments runs it shows nothing."""
    table3 = exhibits.BY_NAME["table3_returns"]
    horizon = plan.build(study_config.load_config(scale="horizon"))
    assert horizon.exhibit_experiments(table3, "Reacher-v5") == ["ablations"]
    verify = plan.build(study_config.load_config(scale="verify"))
    assert verify.exhibit_experiments(table3, "Reacher-v5") == ["returns_table", "ablations"]
    assert verify.exhibit_experiments(table3, "Hopper-v5") == []


def test_a_scales_folder_for_its_tables_is_a_problem_of_the_folder(tmp_path):
    config = study_config.load_config(scale="verify")
    with pytest.raises(plan.PlanError) as e:
        plan.build(config, tables_from=str(REPO / "docs/results/verify"))
    assert e.value.of_folder and "no tidy tables at its own level" in str(e.value)
    with pytest.raises(plan.PlanError) as e:
        plan.build(config, tables_from=str(Path(tmp_path) / "none"))
    assert e.value.of_folder
