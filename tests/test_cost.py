"""What a scale costs before it runs (workflow/td3workflow/cost.py, workflow/tools/study_cost.py): its runs,
learning steps and value measurements, the rates finished runs measured, and the start-up message."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

from workflow_support import REPO

from td3workflow import plan, study_config, study_grid


def test_cost_command():
    n = 166  # config.yaml's paper scale de-duplicated by hand (test_dry_runs.paper_runs_by_hand)
    out = subprocess.run(
        [sys.executable, "workflow/tools/study_cost.py", "--scale", "paper", "--results", "/nonexistent", "--no-probe"],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert f"scale paper: {n} runs after de-duplication" in out
    assert "core-hours" in out and "default" in out


def test_cost_counts_learning_steps_not_the_start_steps(presets, tmp_path):
    """The start steps (no update) are free: locomotion's 25,000 per run are a quarter of a 100k run."""
    from td3workflow import cost

    cfg = study_config.load_config(scale="locomotion")
    c = cost.cost(cfg, presets, "locomotion")
    # TD3 and OurDDPG on two tasks (4 configurations x 5 seeds x 125k), Walker2d's learned-policy
    # tau (3 x 2 x 100k) and fixed-policy tau (4 x 2 x 150k): each less its 25,000 start steps.
    assert c["steps"] == 20 * 125_000 + 6 * 100_000 + 8 * 150_000
    assert c["learning_steps"] == 20 * 100_000 + 6 * 75_000 + 8 * 125_000
    quick = study_config.load_config(scale="quick")
    q = cost.cost(quick, presets, "quick")
    assert q["learning_steps"] == q["steps"] - 1000 * q["runs"]  # Reacher: 1,000 start steps
    # Measured throughput: a finished group member's learning steps over its share of the process.
    run = tmp_path / "runs" / "x" / "seed0"
    run.mkdir(parents=True)
    info = {"completed_steps": 125_000, "total_seconds": 2000.0, "group": {"members": 5}}
    (run / "run.json").write_text(json.dumps({**info, "config": {"start_steps": 25_000}}))
    assert cost.measured_throughput(tmp_path) == (100_000 / 400.0, 1)


def test_finished_runs_lacking_measurements_are_named_not_retrained(presets, tmp_path, monkeypatch):
    """A finished run measured at its last step alone, then an experiment that reads it every 500
    steps: the workflow names the run and the steps it lacks; a diverged run owes nothing after it stopped."""
    from td3workflow import cost

    monkeypatch.chdir(tmp_path)
    cfg = study_config.load_config(scale="smoke")
    cdq = study_grid.canonical_run(presets, "td3-cdq", "default", "default", 2000, 0)
    cdq1 = study_grid.canonical_run(presets, "td3-cdq", "default", "default", 2000, 1)
    for run, measured, info in ((cdq, [2000], {}), (cdq1, [500], {"diverged": True, "diverged_step": 1000})):
        Path(run.dir).mkdir(parents=True)
        Path(run.dir, "values.csv").write_text(
            "step,kind,value\n" + "".join(f"{s},true_value,-1.0\n" for s in measured)
        )
        Path(run.dir, "run.json").write_text(json.dumps(info))
    assert study_grid.missing_measurements(cfg, presets) == {}
    cfg["experiments"]["ablations"]["measure_every"] = {"smoke": 500}
    assert study_grid.missing_measurements(cfg, presets) == {cdq: [500, 1000, 1500]}
    text = cost.announcement(plan.build(cfg, presets), 2)
    assert "WARNING: 1 finished run(s) lack value measurements" in text
    assert f"{cdq.dir} (steps 500, 1000, 1500)" in text and "not retrained" in text


def test_the_start_up_message_costs_the_groups_this_invocation_runs(presets, tmp_path, monkeypatch):
    """Naming one figure plans a few groups: the message counts their runs, beside the scale's."""
    from td3workflow import cost

    monkeypatch.chdir(tmp_path)
    cfg = study_config.load_config(scale="smoke")
    groups = study_grid.study_groups(cfg, presets)
    whole = cost.announcement(plan.build(cfg, presets), 2)
    n = sum(len(g.runs) for g in groups)
    assert f"{n} training runs in {len(groups)} groups" in whole and f"0 finished, {n} to train: about" in whole
    cdq = [g for g in groups if g.method == "td3-cdq"]
    some = cost.announcement(plan.build(cfg, presets), 2, planned={g.rule_name for g in cdq} | {"fig8_ablations"})
    k = sum(len(g.runs) for g in cdq)
    assert f"{n} training runs in {len(groups)} groups" in some
    assert f"0 finished, {k} to train for this invocation's targets ({len(cdq)} group(s)): about" in some
    assert cost.announcement(plan.build(cfg, presets), 2, planned={g.rule_name for g in groups}) == whole


def test_cost_counts_each_runs_measurements_at_their_measured_cost(presets, tmp_path):
    """Measurements are counted per run at its schedule (the last step's twice: the smoothed-policy
    rollouts), in simulator copy-steps, at the seconds per copy-step finished runs measured."""
    from td3workflow import cost

    cfg = study_config.load_config(scale="smoke")
    c = cost.cost(cfg, presets, "smoke")
    periods = study_grid.run_periods(cfg, presets)
    per_set = 10 * 500  # smoke: 10 rollouts x 500 steps
    td3 = study_grid.canonical_run(presets, "td3", "default", "default", 2000, 0)
    cdq = study_grid.canonical_run(presets, "td3-cdq", "default", "default", 2000, 0)
    assert cost.measurement_copy_steps(cfg, td3, periods[td3], "smoke") == per_set * (3 + 2)  # 500..1500, 2000
    assert cost.measurement_copy_steps(cfg, cdq, periods[cdq], "smoke") == per_set * 2  # 2000 only
    runs = study_grid.study_runs(cfg, presets) + study_grid.study_runs(cfg, presets, kind="fixed_policy")
    assert c["measurement_copy_steps"][True] == sum(
        cost.measurement_copy_steps(cfg, r, periods[r], "smoke") for r in runs
    )
    assert c["measurements"] < sum(r.steps // 500 for r in runs)  # the scale-wide period measured them all
    assert cost.measurement_rates(tmp_path)[True] == (
        cost.DEFAULT_MEASUREMENT_US[True] * 1e-6,
        "the planning default",
    )
    run = tmp_path / "runs" / "x" / "seed0"
    run.mkdir(parents=True)
    info = {"completed_steps": 2000, "total_seconds": 30.0, "group": {"members": 2}}
    info |= {
        "config": {"start_steps": 1000, "env_id": "Reacher-v5"},
        "measurements": {"seconds": 5.0, "copy_steps": 250_000},
    }
    (run / "run.json").write_text(json.dumps(info))
    assert cost.measurement_rates(tmp_path)[True] == (5.0 / 250_000, "measured in 1 finished run(s)")
    # Training throughput counts a member's share of the process less its measurements.
    assert cost.measured_throughput(tmp_path) == (1000 / (15.0 - 5.0), 1)


# The shipped scales' commands as their READMEs show them (docs/results/paper/README.md: its rebuild;
# without runs_in.yaml, the same command trains the rest of Table 3's runs).
PAPER_REBUILD = (
    ".venv/bin/snakemake --cores 2 --configfile config.yaml docs/results/paper/table3.yaml"
    " docs/results/paper/runs_in.yaml --config scale=paper tables_from=docs/results/paper/tables"
)
PAPER_EXTEND = (
    ".venv/bin/snakemake --cores 2 --configfile config.yaml docs/results/paper/table3.yaml"
    " --config scale=paper tables_from=docs/results/paper/tables"
)


def test_the_start_up_message_names_the_shipped_results_a_build_does_not_read(presets, tmp_path, monkeypatch):
    """A bare build of the paper scale trains it all, and its message names the command that rebuilds
    every exhibit from the shipped tables and the one that extends them; with tables_from it names
    neither, nor on a scale with nothing shipped."""
    from td3workflow import cost

    monkeypatch.chdir(tmp_path)  # no run folders here
    paper = study_config.load_config(scale="paper")
    text = cost.announcement(plan.build(paper, presets), 2, results=tmp_path)
    assert "td3-reacher: docs/results/paper ships this scale's results, which this build trains again" in text
    assert f"rebuild every exhibit from them, training nothing: {PAPER_REBUILD}\n" in text
    assert re.search(
        r"extend them, training only the runs they lack \(\d+ runs, about [\d.,]+ (h|min) wall on 2 ", text
    )
    assert text.count("\n") <= 4 and text.endswith(f": {PAPER_EXTEND}")  # a few lines: no warning here
    assert text.index("Stop now (Ctrl-C)") < text.index(PAPER_REBUILD)

    tables = str(REPO / "docs/results/paper/tables")
    given = cost.announcement(plan.build(paper, presets, tables_from=tables), 2, results=tmp_path)
    assert "ships this scale's results" not in given and PAPER_REBUILD not in given and PAPER_EXTEND not in given
    for scale in ("quick", "smoke"):
        assert cost.shipped_commands(scale) is None
        assert "ships this scale's results" not in cost.announcement(
            plan.build(study_config.load_config(scale=scale), presets), 2
        )


def test_the_shipped_commands_are_those_the_readmes_head(tmp_path):
    """Each shipped scale's README shows its rebuild (the one source of the commands); a scale shipped
    in parts extends without its runs-in tables config, the others with the rebuild itself."""
    from td3workflow import cost

    assert cost.shipped_commands("paper") == (PAPER_REBUILD.split(), PAPER_EXTEND.split())
    for scale in ("verify", "horizon", "locomotion"):
        readme = (REPO / "docs/results" / scale / "README.md").read_text()
        rebuild = cost.rebuild_command(readme, scale)
        assert rebuild == cost.REBUILD_COMMAND.format(scale=scale).split()
        assert cost.shipped_commands(scale) == (rebuild, rebuild)

    readme = (
        "Prose naming `snakemake --config scale=x tables_from=t` inline.\n\n"
        "    snakemake --cores 2 --config scale=other tables_from=docs/results/other/tables\n\n"
        "    snakemake --cores 2 --configfile docs/results/x/runs_in.yaml \\\n"
        "        --config scale=x tables_from=docs/results/x/tables   # rebuild\n"
    )
    rebuild = cost.rebuild_command(readme, "x")
    words = "--cores 2 --configfile docs/results/x/runs_in.yaml --config scale=x tables_from=docs/results/x/tables"
    assert rebuild == [".venv/bin/snakemake", *words.split()]  # continuation joined, comment dropped
    assert cost.extend_command(rebuild) == [
        w for w in rebuild if w not in ("--configfile", "docs/results/x/runs_in.yaml")
    ]
    assert cost.rebuild_command(readme, "y") is None
    (tmp_path / "x").mkdir()
    assert cost.shipped_commands("x", tmp_path) is None  # no tables: nothing shipped
    (tmp_path / "x" / "tables").mkdir()
    fallback = cost.REBUILD_COMMAND.format(scale="x").split()
    assert cost.shipped_commands("x", tmp_path) == (fallback, fallback)  # no README: the documented form
    (tmp_path / "x" / "README.md").write_text(readme)
    assert cost.shipped_commands("x", tmp_path) == (rebuild, cost.extend_command(rebuild))
    assert cost.shipped_options("quick", {}, 2, tmp_path, docs=tmp_path) == ""
