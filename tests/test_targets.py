"""The files of the plan (td3workflow.targets) and the words of a command line
(td3workflow.invocation), read without Snakemake; tests/test_user_inputs.py runs the same refusals
through the workflow."""

from __future__ import annotations

from pathlib import Path

from workflow_support import REPO

from td3workflow import invocation, plan, study_config, study_grid, targets

SNAKEMAKE = "/work/.venv/bin/snakemake"  # argv[0]: never part of a rebuilt command


def test_report_is_requested_only_for_the_exhibits_that_are_built():
    assert invocation.report_requested([SNAKEMAKE, "--report", "r.html"])
    assert invocation.report_requested([SNAKEMAKE, "--cores", "2", "--report=r.html"])
    assert not invocation.report_requested([SNAKEMAKE, "--report-after-run", "--report", "r.html"])
    assert not invocation.report_requested([SNAKEMAKE, "--report", "r.html", "results/figures/fig5_a.png"])
    assert not invocation.report_requested([SNAKEMAKE, "--cores", "2", "--reporter", "x"])


def test_the_build_command_drops_the_report_and_its_file_alone():
    argv = [SNAKEMAKE, "--cores", "2", "--report", "r.html", "--config", "scale=smoke"]
    assert invocation.build_command(argv) == ".venv/bin/snakemake --cores 2 --config scale=smoke"
    # --report without a file (Snakemake's default report.html) before another option
    argv = [SNAKEMAKE, "--report", "--cores", "2", "--report=x.zip"]
    assert invocation.build_command(argv) == ".venv/bin/snakemake --cores 2"
    argv = [SNAKEMAKE, "--configfile", "my config.yaml", "--report", "r.html"]
    assert invocation.build_command(argv) == ".venv/bin/snakemake --configfile 'my config.yaml'"


def test_a_report_over_nothing_built_is_refused_and_over_some_names_the_rest():
    argv = [SNAKEMAKE, "--report", "r.html"]
    wanted = {("fig5_a", "Reacher-v5"): [], ("table3_returns", "Reacher-v5"): [], ("fig7", "Hopper-v5"): []}
    error, note = invocation.report_check(wanted, {}, argv)
    assert note is None and error.startswith("--report: none of the 3 exhibits of this build is there yet")
    assert "build them first with `.venv/bin/snakemake`" in error
    built = {k: v for k, v in wanted.items() if k[0] != "table3_returns"}
    error, note = invocation.report_check(wanted, built, argv)
    assert error is None
    assert "the report shows the 2 of 3 exhibits that are built; not yet built: table3_returns (" in note
    assert invocation.report_check(wanted, wanted, argv) == (None, None)


def test_a_cpu_device_needs_no_check():
    assert invocation.device_problem("cpu") is None and invocation.gpu_problem("cpu") is None


def smoke_plan():
    return plan.build(study_config.load_config(scale="smoke"), study_grid.load_presets())


def test_a_target_that_no_exhibit_writes_is_refused_with_what_was_meant():
    p = smoke_plan()
    problem = targets.unknown_target(p, ["--cores", "2", "results/figures/fig7_learning_curv.png"])
    assert problem.startswith("target results/figures/fig7_learning_curv.png: no exhibit or tidy table writes it;")
    assert "did you mean results/figures/fig7_learning_curve.png" in problem
    assert "the exhibits: fig1, " in problem
    assert targets.unknown_target(p, ["results/figures/fig7_learning_curve.png"]) is None
    assert targets.unknown_target(p, ["results/tables/learning_curve_runs.csv"]) is None  # a tidy table
    assert targets.unknown_target(p, ["fig7_learning_curve.png"]) is None  # not ours to judge: Snakemake's
    # of several targets, the first that no exhibit writes
    two = ["results/figures/fig7_learning_curve.png", "results/tables/table3_return.csv"]
    assert targets.unknown_target(p, two).startswith("target results/tables/table3_return.csv: ")


def test_the_final_targets_are_every_run_table_and_exhibit(tmp_path, monkeypatch):
    """The smoke scale as config.yaml writes it: its runs' files, four tidy tables per experiment, and the
    exhibits; with every run shipped (tables_from) the exhibits alone, and no Figure 1 (no actors)."""
    monkeypatch.chdir(tmp_path)
    p = smoke_plan()
    files = targets.final_targets(p)
    run_files = [f for f in files if f.startswith("results/runs/")]
    assert run_files == [f for g in p.groups for f in g.files()]
    # the five files of each of smoke's 39 runs, counted by hand from config.yaml: 2 seeds of Table 3's
    # 7 cells at 2,000 steps (TD3-DP is TD3 at d=1, policy delay's d=1 too; d=4 beside it), 2 of target
    # smoothing's noise beyond TD3's own 0.2, 4 fixed-policy tau, 3 learned-policy tau, 16 of the d x tau grid
    assert len(run_files) == 5 * 39 and len(set(run_files)) == len(run_files)
    tidy = [f for f in files if f.startswith("results/tables/") and f.endswith(("_evaluations.csv", "_final.csv"))]
    experiments = [e for e, env in p.enabled_tasks()]
    assert "results/tables/learning_curve_final.csv" in tidy and len(experiments) > 3
    assert "results/figures/fig1_scene.png" in files and "results/figures/fig7_learning_curve.png" in files
    assert targets.final_targets(p, report=True) == []  # nothing built here

    verify = study_config.load_config(scale="verify")
    shipped = plan.build(verify, study_grid.load_presets(), tables_from=str(REPO / "docs/results/verify/tables"))
    assert shipped.groups == []
    exhibit_files = targets.final_targets(shipped)
    assert all(f.startswith(("results/figures/", "results/tables/")) for f in exhibit_files)
    assert not any("fig1_" in f for f in exhibit_files) and "results/tables/table3_returns.csv" in exhibit_files


def test_an_exhibit_reads_its_experiments_tables_and_the_tasks_published_curves():
    p = smoke_plan()
    from td3workflow import exhibits

    csvs = sorted(str(f) for f in (REPO / "workflow/resources/reference").glob("*.csv"))
    inputs = targets.exhibit_inputs(p, exhibits.BY_NAME["fig7_learning_curve"], "Reacher-v5", csvs)
    assert inputs["evaluations"] == "results/tables/learning_curve_evaluations.csv"
    names = sorted(Path(f).name for f in inputs["references"])  # Reacher's, of any version; no other task's
    assert names == [
        "sfujim_td3_reacher_v1.csv",
        "tianshou_ddpg_reacher_v2.csv",
        "tianshou_sac_reacher_v2.csv",
        "tianshou_td3_reacher_v2.csv",
    ]
    assert targets.render_run(p, "Reacher-v5").dir.startswith("results/runs/td3/")
