"""Experiments -> runs (study_grid): runs named by their resolved parameters and de-duplicated, any
hyper-parameter as an axis, when each run measures, and the registry of exhibits (workflow/td3workflow/exhibits.py)
the workflow generates its rules, targets and report from."""

from __future__ import annotations

import json
import re
from pathlib import Path

import yaml
from workflow_support import EXHIBIT_FILES, REPO, snakemake

from td3workflow import exhibits, study_config, study_grid, study_paths


def test_runs_are_named_by_parameters_and_deduplicated(presets):
    cfg = study_config.load_config(scale="paper")
    members = study_grid.experiment_cells(cfg, "ablations", presets)
    by_method = {m.method: m.run for m in members if m.seed == 0}
    # td3-dp is td3 with d = 1; the others keep their own name.
    assert by_method["td3-dp"] == study_grid.Run("td3", 0.005, 1, 500000, 0)
    assert by_method["td3-dp"].dir == "results/runs/td3/tau0.005_d1/steps500000/seed0"
    assert by_method["td3-cdq"].method == "td3-cdq"
    # The policy-delay figure's d = 1 curve is the same run as the ablation's td3-dp.
    delay = {m.d: m.run for m in study_grid.experiment_cells(cfg, "policy_delay", presets) if m.seed == 0}
    assert delay[1] == by_method["td3-dp"]
    # DDPG at its own default tau.
    ddpg = [m.run for m in study_grid.experiment_cells(cfg, "ddpg_baseline", presets) if m.method == "ddpg"]
    assert ddpg[0].dir.startswith("results/runs/ddpg/tau0.001_d1/")
    # No two runs compute the same thing.
    runs = study_grid.study_runs(cfg, presets)
    resolved = [
        json.dumps(study_grid.resolve(presets, r.method, r.tau, r.d, r.steps, r.params), sort_keys=True) + str(r.seed)
        for r in runs
    ]
    assert len(set(resolved)) == len(runs)


def test_any_hyper_parameter_is_an_axis_named_in_the_folder_only_where_it_differs(presets, tmp_path):
    """A grid on a field nobody sweeps (batch_size): no code names it. Its runs are identified by their
    resolved parameters (td3 at DDPG's batch is its own folder, td3 at its own batch is td3's run; td3
    with clipped double Q off is td3-cdq's run), and the train command sets the field."""
    cfg = yaml.safe_load((REPO / "config.yaml").read_text())
    cfg["experiments"]["ablations"]["grid"] = {"batch_size": [64, 256]}
    cfg["experiments"]["ddpg_baseline"]["grid"] = {"clipped_double_q": [False]}
    study_config.prepare(cfg)  # checked, budgets and defaults filled in
    cfg["scale"] = "smoke"
    runs = {
        (m.method, dict(m.axes)["batch_size"]): m.run for m in study_grid.experiment_cells(cfg, "ablations", presets)
    }
    assert runs[("td3", 64)].dir == "results/runs/td3/tau0.005_d2_batch_size64/steps2000/seed1"
    assert runs[("td3", 64)].params == (("batch_size", 64),)
    assert runs[("td3", 256)] == study_grid.Run("td3", 0.005, 2, 2000, 1)  # the shared default run
    assert runs[("td3-dp", 64)].dir == "results/runs/td3/tau0.005_d1_batch_size64/steps2000/seed1"
    ddpg = {m.method: m.run for m in study_grid.experiment_cells(cfg, "ddpg_baseline", presets) if m.seed == 0}
    assert ddpg["td3"] == study_grid.Run("td3-cdq", 0.005, 2, 2000, 0)
    assert ddpg["ddpg"] == study_grid.Run("ddpg", 0.001, 1, 2000, 0)  # DDPG has one critic already
    # The grid's column labels every row of the experiment's tables; other experiments keep theirs.
    rows = [m.row() for m in study_grid.experiment_cells(cfg, "ablations", presets)]
    assert list(rows[0])[-2:] == ["batch_size", "run_dir"] and {r["batch_size"] for r in rows} == {64, 256}
    assert "batch_size" not in study_grid.experiment_cells(cfg, "learning_curve", presets)[0].row()
    path = tmp_path / "grid.yaml"
    path.write_text(yaml.safe_dump(cfg))
    _, out = snakemake("-n", "--configfile", str(path), "--config", "scale=smoke", workdir=tmp_path / "wd")
    cmd = re.search(r"python -m td3core train [^\n]*--out results/runs/td3/tau0.005_d2_batch_size64/[^\n]*", out)
    assert cmd and "--batch-size 64 " in cmd.group(0)
    assert out.count("--batch-size") == 4  # td3, td3-cdq, td3-dp (td3 at d = 1), td3-tps at 64
    assert "--clipped-double-q" not in out


def test_every_method_of_the_registry_has_a_colour_and_labels():
    from td3workflow import plotting

    for table in (plotting.METHOD_COLORS, plotting.METHOD_LABELS, plotting.METHOD_SHORT):
        assert list(table) == list(study_grid.METHOD_ORDER)


def test_fmt_float_is_stable():
    assert [study_paths.fmt_float(x) for x in (0.005, 1, 1.0, 0.1, 0.001, 1e-5)] == [
        "0.005",
        "1",
        "1",
        "0.1",
        "0.001",
        "0.00001",
    ]


def test_a_run_measures_at_the_union_of_what_its_experiments_read(presets):
    """TD3's default run serves the curves (final only) and Figure 3 (every 10k): it measures every 10k;
    a run only the final-only experiments read measures its last step alone; adding a periodic
    experiment on a shared run changes its schedule, never its identity."""
    cfg = study_config.load_config(scale="paper")
    periods = study_grid.run_periods(cfg, presets)
    td3 = study_grid.canonical_run(presets, "td3", "default", "default", 500_000, 0)
    cdq = study_grid.canonical_run(presets, "td3-cdq", "default", "default", 500_000, 0)
    assert periods[td3] == (10_000,) and periods[cdq] == ()
    cfg["experiments"]["ablations"]["measure_every"] = {"paper": 25_000}
    periods = study_grid.run_periods(cfg, presets)
    assert periods[td3] == (10_000, 25_000) and periods[cdq] == (25_000,)
    groups = study_grid.study_groups(cfg, presets)
    assert next(g for g in groups if td3 in g.runs).measure_every == (10_000, 25_000)
    assert td3 in study_grid.study_runs(cfg, presets)  # the same run, at the same path


def test_fixed_policy_groups_keep_shipped_source_actors_apart(presets):
    """A fixed-policy group fixes its actors through one path pattern: where the shipped tables hold
    some source runs (their actors beside the tables) and not others (their actors in results/runs),
    the members split into one group per place; with none shipped, one group as before."""
    cfg = study_config.load_config(scale="verify")
    fixed = [g for g in study_grid.study_groups(cfg, presets) if g.actors and g.runs[0].tau == 1]
    assert len(fixed) == 1 and fixed[0].seeds == [0, 1], fixed
    source = fixed[0].actors[0]
    split = [g for g in study_grid.study_groups(cfg, presets, finished={source.dir}) if g.actors and g.runs[0].tau == 1]
    assert sorted(g.seeds for g in split) == [[0], [1]]
    assert {g.actors[0].dir for g in split} == {a.dir for a in fixed[0].actors}


def test_the_registry_owns_every_caption_and_exhibit_script():
    """Adding an exhibit is one registry entry: a caption or a script that no entry names is an exhibit
    the workflow would never build or show; every name follows the one naming rule."""
    captions = {caption for _, _, caption in EXHIBIT_FILES if caption}
    assert captions == {p.stem for p in (REPO / "workflow" / "report").glob("*.rst")} - {"workflow"}
    scripts = {ex.script_path() for ex in exhibits.EXHIBITS if not ex.from_actors}
    assert all(p.exists() for p in scripts)
    folder = REPO / "workflow" / "scripts"
    assert scripts == set(folder.glob("*.py")) - {folder / "aggregate_runs.py"}
    assert exhibits.naming_problems() == []
    bad = [exhibits.Exhibit("poi", ("ablations",), "x", figures=("fig_poi",), script="shared")]
    assert exhibits.naming_problems(bad) == [
        "poi: file fig_poi.png is not named poi[_<part>]",
        "poi: file fig_poi.pdf is not named poi[_<part>]",
        "poi: script shared.py serves it alone; name the script after it",
    ]
    # Its shared code is what the script imports, through helpers too: value figures rerun on
    # valuestats.py (through valueplots), Table 3 not on plotting.py.
    code = {
        ex.name: {Path(p).name for p in exhibits.shared_code(ex.script_path())}
        for ex in exhibits.EXHIBITS
        if not ex.from_actors
    }
    assert {"valueplots.py", "valuestats.py", "plotting.py", "joblog.py"} <= code["fig4_target_fixed_policy"]
    assert "plotting.py" not in code["table3_returns"] and "comparison_tables.py" in code["table3_returns"]
