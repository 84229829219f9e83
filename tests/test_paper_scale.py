"""The paper scale as shipped so far (docs/results/paper/): its plan predates every run, every run is
the paper scale's own (500,000 steps, fp32, the paper protocol, its final evaluation and actor), the
tables config shipped beside it is the one the next-part planner writes for these runs, and the
reading's table of runs in and to train is what the tables hold."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pandas as pd
import pytest
import yaml
from workflow_support import is_shallow, planned_train_dirs, repo_git, snakemake, tool, utc

from td3workflow import parts, plan, study_config, study_grid

REPO = Path(__file__).resolve().parents[1]
PAPER = REPO / "docs" / "results" / "paper"
PLAN = "docs/results/paper/PLAN.md"


def runs() -> pd.DataFrame:
    tables = [pd.read_csv(p) for p in sorted((PAPER / "tables").glob("*_runs.csv"))]
    return pd.concat(tables, ignore_index=True).drop_duplicates("run_dir")


def paper_config() -> dict:
    raw = yaml.safe_load((REPO / "config.yaml").read_text())
    for extra in (PAPER / "table3.yaml",):
        for name, entry in yaml.safe_load(extra.read_text())["experiments"].items():
            raw["experiments"][name].update(entry)
    raw["scale"] = "paper"
    study_config.prepare(raw)
    return raw


def test_the_plan_was_committed_once_before_every_run_started():
    if is_shallow():
        pytest.skip("a shallow clone has no history to date the plan by")
    commits = repo_git("log", "--format=%H %cI", "--", PLAN).splitlines()
    assert len(commits) == 1, f"{PLAN} was edited after it was committed: {commits}"
    committed = utc(commits[0].split()[1])
    for _, run in runs().iterrows():
        starts = [run["started_at"]] + [seg["started_at"] for seg in json.loads(run["trained_on"])]
        assert all(utc(t) > committed for t in starts), run["run_dir"]


def test_the_analysis_tool_was_committed_before_the_last_comparison_run_finished():
    """PLAN.md fixes the analysis before the runs that test it: table3_verdicts.py's first commit
    precedes the finish of the latest of the plan's comparison runs in (TD3's and each compared
    method's), so once the family is complete it precedes the finish of its last run."""
    if is_shallow():
        pytest.skip("a shallow clone has no history to date the tool by")
    path = "workflow/tools/table3_verdicts.py"
    added = repo_git("log", "--diff-filter=A", "--format=%cI", "--", path).splitlines()
    assert added, f"{path} is not committed"
    verdicts = tool("table3_verdicts")  # the family it analyses: TD3 and the plan's compared methods
    compared = [verdicts.REFERENCE, *verdicts.Plan.from_config().compare]
    table = runs()
    finished = table.loc[table["method"].isin(compared), "finished_at"]
    last = max(utc(t) for t in finished)
    assert utc(added[-1]) < last, (added[-1], last)


def test_every_run_is_the_paper_scales_own_with_its_final_evaluation_and_actor():
    table = runs()
    assert len(table) >= 1
    assert set(table["completed_steps"]) == {500_000} and set(table["config.total_steps"]) == {500_000}
    assert set(table["precision"]) == {"fp32"} and set(table["config.precision"]) == {"fp32"}
    assert set(table["config.eval_every"]) == {5000} and set(table["config.eval_episodes"]) == {10}
    assert not table["diverged"].any()
    finals = pd.concat([pd.read_csv(p) for p in (PAPER / "tables").glob("*_final.csv")]).drop_duplicates(
        ["run_dir", "episode"]
    )
    for run_dir in table["run_dir"]:
        episodes = finals[finals["run_dir"] == run_dir]
        assert sorted(episodes["reset_seed"]) == [1_000_000 + i for i in range(100)], run_dir
        actor = PAPER / "actors" / Path(run_dir).relative_to("results/runs")
        assert (actor / "actor.pt").is_file() and (actor / "run.json").is_file(), actor


def test_the_shipped_tables_config_is_the_planners_for_the_runs_in():
    """runs_in.yaml restricts each experiment to the runs the tables hold: what `study_cost.py
    --next-part` writes for them (parts.tables_config)."""
    config = paper_config()
    shipped = yaml.safe_load((PAPER / "runs_in.yaml").read_text())
    assert shipped == parts.tables_config(config, study_grid.load_presets(), "paper", set(runs()["run_dir"]))


def test_the_reading_lists_the_runs_in_and_to_train():
    """README.md's table | method | seeds in | seeds to train | is what the tables hold and what the
    plan's runs lack."""
    text = (PAPER / "README.md").read_text()
    rows = re.findall(r"^\| (td3|td3-cdq|td3-dp|td3-tps|ddpg|ourddpg) \| ([^|]*) \| ([^|]*) \|", text, flags=re.M)
    assert {m for m, _, _ in rows} == {"td3", "td3-cdq", "td3-dp", "td3-tps", "ddpg", "ourddpg"}
    table = pd.read_csv(PAPER / "tables" / "returns_table_runs.csv")
    have = {m: set(g["seed"]) for m, g in table.groupby("method")}

    def seeds(cell: str) -> set[int]:
        cell = cell.strip()
        if cell in ("", "none"):
            return set()
        return {int(cell)} if cell.isdigit() else set(study_grid.seed_list(cell))

    for method, cell_in, cell_todo in rows:
        assert seeds(cell_in) == have.get(method, set()), method
        assert seeds(cell_todo) == set(range(10)) - have.get(method, set()), method


def test_the_whole_paper_scale_extends_from_the_shipped_runs(tmp_path):
    """`snakemake --config scale=paper tables_from=docs/results/paper/tables` (every experiment, not
    Table 3's alone) trains each paper-scale run the tables lack, and no run they hold: the policy
    delay and target smoothing figures ask for the shipped TD3 runs too, and read them from the
    tables that hold them."""
    _, out = snakemake(
        "-n", "--cores", "2", "--config", "scale=paper", f"tables_from={PAPER / 'tables'}", workdir=tmp_path
    )
    config = study_config.load_config(scale="paper")
    presets = study_grid.load_presets()
    members = [study_grid.experiment_cells(config, e, presets) for e in study_grid.experiment_names(config)]
    wanted = {m.run.dir for ms in members for m in ms}
    shipped = set(runs()["run_dir"])
    assert shipped < wanted
    assert sorted(planned_train_dirs(out)) == sorted(wanted - shipped)


def test_the_start_up_message_counts_the_shipped_runs_in_and_names_those_measured_too_rarely(tmp_path, monkeypatch):
    """With tables_from the message counts the shipped runs as in (not as runs to cost), and names a shipped
    run that an experiment now reads more often than it was measured: it cannot retrain for it."""
    from td3workflow import cost, shipped_runs

    monkeypatch.chdir(tmp_path)  # no run folders here: every run is either shipped or to train
    presets, tables = study_grid.load_presets(), str(PAPER / "tables")

    def message(cfg):
        members = {e: study_grid.experiment_cells(cfg, e, presets) for e in study_grid.experiment_names(cfg)}
        shipped, problems = shipped_runs.shipped(tables, members, cfg["scales"]["paper"], study_grid.load_presets)
        assert problems == []
        periods = study_grid.run_periods(cfg, presets)
        text = cost.announcement(plan.build(cfg, presets, tables_from=tables), 2, results=tmp_path)
        return text, shipped_runs.missing_measurements(tables, shipped, periods), len(periods)

    cfg = paper_config()
    text, lacking, total = message(cfg)
    held = len(runs())
    assert f"{total} training runs, " in text
    assert f"{held} in the shipped tables of {tables}, the other {total - held} in " in text
    assert lacking == {} and "WARNING" not in text
    # Figure 3 read every 5,000 steps: its shipped TD3 runs were measured every 10,000.
    cfg["experiments"]["overestimation"]["measure_every"]["paper"] = 5000
    text, lacking, _ = message(cfg)
    td3 = runs()[runs()["method"] == "td3"]
    assert sorted(r.dir for r in lacking) == sorted(td3["run_dir"])
    assert all(steps == list(range(5000, 500_000, 10_000)) for steps in lacking.values())
    assert f"WARNING: {len(td3)} shipped run(s) in {tables} lack value measurements" in text
    assert any(f"{run} (steps 5000, 15000, 25000" in text for run in td3["run_dir"])
