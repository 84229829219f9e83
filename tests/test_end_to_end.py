"""The smoke scale end to end, run once by its fixture (tests/conftest.py; a few minutes on 2 cores):
every exhibit, what the figures draw, Table 3 against the run folders, the cost said before the first
job, the report; and a Hopper experiment end to end."""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest
import yaml
from workflow_support import EXHIBIT_FILES, REPO, smoke_config, smoke_study, snakemake

from td3workflow import study_grid


@pytest.mark.xdist_group("smoke")
@pytest.mark.slow
def test_smoke_produces_every_figure_and_table(smoke):
    assert len(EXHIBIT_FILES) >= 30  # the study's 17 exhibits, not an empty registry
    for folder, name, _ in EXHIBIT_FILES:
        assert (smoke / "results" / folder / name).stat().st_size > 0, name
    t1 = pd.read_csv(smoke / "results/tables/table1_hyperparameters.csv")
    assert set(t1.columns) >= set(study_grid.METHOD_ORDER)


@pytest.mark.xdist_group("smoke")
@pytest.mark.slow
def test_smoke_figures_draw_each_experiments_series(smoke):
    """What the figures draw (plotting.drawn, stored in each PNG): one band per method, with its seeds."""
    from td3workflow import plotting

    cfg = smoke_study(smoke)

    def drawn(name):
        return plotting.read_drawn(str(smoke / "results/figures" / f"{name}.png"))

    def methods(experiment):
        return cfg["experiments"][experiment]["methods"]

    def seeds(experiment):
        return cfg["experiments"][experiment]["seeds"]["smoke"]

    for name, exp in [
        ("fig7_learning_curve", "learning_curve"),
        ("fig8_ablations", "ablations"),
        ("fig9_ddpg", "ddpg_baseline"),
    ]:
        (ax,) = drawn(name)
        ours = [f"{plotting.METHOD_LABELS[m]} (n={seeds(exp)} seeds)" for m in methods(exp)]
        assert ax["legend"][: len(ours)] == ours, name
        rest = ax["legend"][len(ours) :]
        if name == "fig7_learning_curve":  # the study's reported number, a labelled line, last
            assert rest[-1] == "the study's Table 3, TD3: -6.4 (Reacher-v2, 0.5M)", name
            rest = rest[:-1]
        assert rest and all(label.endswith("(published)") for label in rest), name
    (ax,) = drawn("fig6_policy_delay")
    n = seeds("policy_delay")
    assert ax["legend"][:3] == [
        f"d = 1 (no delay) (n={n} seeds)",
        f"d = 2 (TD3 default) (n={n} seeds)",
        f"d = 4 (n={n} seeds)",
    ]
    left, right = drawn("paired_comparisons")
    assert sorted(left["yticklabels"]) == sorted(
        f"TD3 − {plotting.METHOD_SHORT[m]}" for m in methods("returns_table") if m != "td3"
    )
    assert any("paired" in e for e in right["legend"]) and any("unpaired" in e for e in right["legend"])
    titles = [ax["title"] for ax in drawn("fig3_overestimation")]
    assert titles[:-1] == [plotting.METHOD_SHORT[m] for m in methods("overestimation")]
    for name in ("fig3_overestimation", "fig4_target_fixed_policy", "fig5_target_learned_policy"):
        assert all(ax["lines"] > 0 and ax["legend"] for ax in drawn(name)), name
    assert sum(ax["images"] for ax in drawn("delay_tau_grid")) == 2  # return and error heat maps


@pytest.mark.xdist_group("smoke")
@pytest.mark.slow
def test_smoke_table3_matches_the_run_outputs(smoke, presets):
    """Recompute Table 3 from the run folders, independently of the workflow's scripts."""
    cfg = smoke_study(smoke)
    table = pd.read_csv(smoke / "results/tables/table3_returns.csv").set_index("method")
    members = study_grid.experiment_cells(cfg, "returns_table", presets)
    assert set(table.index) == {m.method for m in members}
    for method in table.index:
        curves = np.stack(
            [
                pd.read_csv(smoke / m.run.dir / "evaluations.csv")["mean_return"].to_numpy()
                for m in members
                if m.method == method
            ]
        )  # seeds x evaluations
        mean = curves.mean(axis=0)
        best = int(np.argmax(mean))
        row = table.loc[method]
        assert row["max_avg"] == pytest.approx(mean[best])
        assert row["max_avg_std"] == pytest.approx(curves[:, best].std())
        last = curves[:, -10:].mean(axis=1)
        assert row["last10_mean"] == pytest.approx(last.mean())
        assert row["last10_std"] == pytest.approx(last.std())
        assert row["n_seeds"] == len(curves)


@pytest.mark.xdist_group("smoke")
@pytest.mark.slow
def test_the_cost_is_said_before_the_first_job(smoke, presets):
    out = (smoke / "snakemake.out").read_text()
    cfg = smoke_study(smoke)
    n = len(study_grid.study_runs(cfg, presets)) + len(study_grid.study_runs(cfg, presets, kind="fixed_policy"))
    said = out.index(f"td3-reacher: the study at scale smoke: {n} training runs")
    assert f"0 finished, {n} to train" in out and "wall on 2 parallel job(s)" in out
    assert re.search(
        r"core-hours: [\d.]+ training at .*; [\d.]+ value measurements at \d+ us per Reacher copy-step", out
    )
    assert said < out.index("rule train_"), "the cost comes after the first job"


@pytest.mark.xdist_group("smoke")
@pytest.mark.slow
def test_report_has_every_exhibit(smoke):
    snakemake("--report", "report.html", *smoke_config(smoke), workdir=smoke)
    html = (smoke / "report.html").read_text()
    shown = [name for _, name, caption in EXHIBIT_FILES if caption]
    assert len(shown) >= 20
    for name in shown:
        assert name in html, name
    assert "System Message" not in html  # docutils' error box (tests/test_report_captions.py)


@pytest.mark.slow
def test_a_hopper_experiment_runs_end_to_end_with_its_own_title_and_curves(tmp_path):
    from td3workflow import plotting

    overlay = tmp_path / "hopper.yaml"
    # envs per scale: the overlay adds smoke's tasks to config.yaml's locomotion ones (a merge).
    smoke_envs = {"envs": {"smoke": ["Reacher-v5", "Hopper-v5"]}}
    overlay.write_text(yaml.safe_dump({"experiments": {"learning_curve": smoke_envs}}))
    config = ["--configfile", str(REPO / "config.yaml"), str(overlay), "--config", "scale=smoke"]
    targets = [f"results/figures/Hopper-v5/{f}" for f in ("fig7_learning_curve.png", "fig1_filmstrip.png")]
    snakemake("--cores", "2", *config, "--", *targets, workdir=tmp_path / "wd")
    wd = tmp_path / "wd"
    drawn = plotting.read_drawn(wd / targets[0])
    assert drawn[0]["title"] == "Learning curve of TD3 on Hopper-v5"
    published = [e for e in drawn[0]["legend"] if "published" in e]
    assert published == ["TD3, TD3 authors, Hopper-v1 (published)"]  # its own task's curve; Reacher's stay off
    ev = pd.read_csv(wd / "results/tables/Hopper-v5/learning_curve_evaluations.csv")
    assert set(ev["env"]) == {"Hopper-v5"} and ev["seed"].nunique() == 2
    assert not (wd / "results/runs/td3").exists()  # nothing of Reacher was asked for, nothing trained
