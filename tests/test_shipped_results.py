"""Shipped results (docs/results/verify, docs/results/locomotion): the tidy tables rebuild every
shipped figure and table, and the value-error exhibit's decomposition checked by hand."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from PIL import Image
from workflow_support import is_shallow, repo_git, script, snakemake_command, tool, utc

from td3workflow import plotting, valuestats

ship_results = tool("ship_results")
value_error_methods = script("value_error_methods")

REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / "docs" / "results"
# The shipped scales, and their runs (what tests/test_dry_runs.py's dry runs of each scale plan).
SHIPPED_RUNS = {"verify": 113, "locomotion": 34, "horizon": 80, "paper": 46}
# A scale shipped in parts names the config files of its runs so far (docs/results/paper/README.md).
CONFIGFILES = {"paper": ["table3.yaml", "runs_in.yaml"]}
TIDY = ("_evaluations.csv", "_values.csv", "_runs.csv", "_final.csv")
RENDERS = {"fig1_scene.png", "fig1_filmstrip.png"}  # drawn from a run's actor, not from tables


def png_content(path: Path):
    """Pixels and what the figure drew (plotting.DRAWN_KEY): equal files draw equal figures."""
    with Image.open(path) as im:
        return np.asarray(im.convert("RGBA")), im.text.get(plotting.DRAWN_KEY)


@pytest.mark.slow  # runs the workflow: every exhibit of the scale
@pytest.mark.parametrize("scale", sorted(SHIPPED_RUNS))
def test_shipped_tables_rebuild_the_shipped_exhibits(tmp_path, scale):
    """`snakemake --config scale=S tables_from=docs/results/S/tables` trains nothing and gives
    back every shipped table byte for byte and every shipped figure pixel for pixel (each task's
    in its own folder), none with text cut off at its edge or two legend entries of one label."""
    shipped = RESULTS / scale
    tables = shipped / "tables"
    assert tables.is_dir(), f"{tables}: nothing shipped"
    cmd = snakemake_command(tmp_path)
    if scale in CONFIGFILES:
        cmd += ["--configfile", str(REPO / "config.yaml"), *(str(shipped / f) for f in CONFIGFILES[scale])]
    cmd += ["--cores", "2", "--config", f"scale={scale}", f"tables_from={tables}"]
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}:{os.environ['PATH']}"}
    p = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=1800, env=env)
    out = p.stdout + p.stderr
    assert p.returncode == 0, out[-4000:]
    assert "td3core train" not in out and not (tmp_path / "results" / "runs").exists()
    built = tmp_path / "results"

    def files(folder: Path, pattern: str) -> set[str]:
        return {str(f.relative_to(folder)) for f in folder.glob(f"**/{pattern}") if not f.name.endswith(TIDY)}

    shipped_tables = files(tables, "*.*")
    assert shipped_tables and shipped_tables == files(built / "tables", "*.*")
    for name in sorted(shipped_tables):
        assert (built / "tables" / name).read_bytes() == (tables / name).read_bytes(), name
    figures = {f for f in files(shipped / "figures", "*.png") if Path(f).name not in RENDERS}
    assert figures and figures == files(built / "figures", "*.png")
    for name in sorted(figures):
        (got_px, got_drawn), (want_px, want_drawn) = (
            png_content(built / "figures" / name),
            png_content(shipped / "figures" / name),
        )
        assert got_drawn == want_drawn, name
        assert got_px.shape == want_px.shape and np.array_equal(got_px, want_px), name
    # Nothing a reader could misread: no text past a figure's edge, no two legend entries alike.
    layout = {name: plotting.read_drawn(built / "figures" / name, plotting.LAYOUT_KEY) for name in sorted(figures)}
    assert {name: problems for name, problems in layout.items() if problems} == {}


@pytest.mark.parametrize("scale", sorted(SHIPPED_RUNS))
def test_provenance_agrees_with_the_shipped_runs(scale):
    shipped = RESULTS / scale
    info = json.loads((shipped / "provenance.json").read_text())
    assert info["scale"] == scale and info["wall_seconds"] > 0
    assert ship_results.cost(shipped / "tables") == {k: info[k] for k in ship_results.cost(shipped / "tables")}
    runs = pd.concat([pd.read_csv(p) for p in (shipped / "tables").glob("**/*_runs.csv")]).drop_duplicates("run_dir")
    assert info["runs"] == len(runs) == SHIPPED_RUNS[scale]  # every run of the scale
    # The machines the runs record (ships since run.json's trained_on): what their tables say.
    if "trained_on" in info:
        assert info["machine"]["matrix_engine"] and info["trained_on"] == ship_results.trained_on(shipped / "tables")
    # Experiments retrained later (ship_results --retrained): their runs' own cost, machine and commit.
    for entry in info.get("retrained", []):
        # A clean commit: the shipped files must not make the checkout "-dirty" before it is read.
        assert entry["wall_seconds"] > 0 and entry["machine"]["cpu"] and len(entry["commit"]) == 40
        assert ship_results.cost(shipped / "tables", entry["experiments"]) == {
            k: entry[k] for k in ship_results.cost(shipped / "tables")
        }
        if "trained_on" in entry:
            assert entry["trained_on"] == ship_results.trained_on(shipped / "tables", entry["experiments"])
        if "actors" in entry:  # source runs trained again for their actors: the ones the retrained runs fix
            fixed = ship_results._runs(shipped / "tables", entry["experiments"])["fixed_actor"]
            assert set(entry["actors"]["run_dirs"]) == {str(Path(f).parent) for f in fixed}
            assert entry["actors"]["runs"] == len(entry["actors"]["run_dirs"]) and entry["actors"]["core_hours"] > 0


# The pre-registered replication (docs/results/horizon/PLAN.md): seeds 10-19 of the horizon scale,
# trained after the plan's commit, each with its final evaluation and its actor (HORIZON/actors).
HORIZON = RESULTS / "horizon"
ABLATIONS = {"td3", "td3-cdq", "td3-tps", "td3-dp"}
REPLICATION_SEEDS = set(range(10, 20))


def test_the_replications_plan_was_committed_before_its_runs_started():
    """docs/results/horizon/PLAN.md: committed once, never edited since, and before the start time that
    every replication run records (run.json's started_at and each trained_on entry's); every method has
    seeds 0-19 at the plan's steps, and each replication run has its actor shipped."""
    if is_shallow():
        pytest.skip("a shallow clone has no history to date the plan by")
    plan = "docs/results/horizon/PLAN.md"
    commits = repo_git("log", "--format=%H %cI", "--", plan).splitlines()
    assert len(commits) == 1, f"{plan} was edited after it was committed: {commits}"
    committed = utc(commits[0].split()[1])
    runs = pd.read_csv(HORIZON / "tables" / "ablations_runs.csv")
    assert {m: set(g["seed"]) for m, g in runs.groupby("method")} == {m: set(range(20)) for m in ABLATIONS}
    assert set(runs["completed_steps"]) == {45_000}
    new = runs[runs["seed"].isin(REPLICATION_SEEDS)]
    assert len(new) == 40
    for _, run in new.iterrows():
        starts = [run["started_at"]] + [seg["started_at"] for seg in json.loads(run["trained_on"])]
        assert all(utc(t) > committed for t in starts), run["run_dir"]
        actor = HORIZON / "actors" / Path(run["run_dir"]).relative_to("results/runs") / "actor.pt"
        assert actor.is_file(), actor
    # The replication's parts, as they were staged and shipped one after another, in the provenance.
    (extension,) = [p for p in json.loads((HORIZON / "provenance.json").read_text())["parts"] if p["seeds"] == "10-19"]
    staged = [m for part in extension["staged"] for m in part["methods"]]
    assert sorted(staged) == sorted(ABLATIONS) and extension["runs"] == 40


def test_the_horizon_reading_states_the_plans_verdicts():
    """docs/results/horizon/README.md's table of the plan's verdicts: per hypothesis, the verdict that
    replication_verdicts.py gives on the shipped paired comparisons, the primary numbers (seeds 10-19,
    final evaluation) and the pooled estimate (seeds 0-19, last 10 evaluations) as the table has them."""
    pc = script("paired_comparisons")
    rv = tool("replication_verdicts")

    table = pd.read_csv(HORIZON / "tables" / "paired_comparisons.csv")
    pooled = table[(table["score"] == "last10") & (table["seed_set"] == "all pairs")].set_index("method_b")
    reading = (HORIZON / "README.md").read_text()
    for v in rv.verdicts(table):
        row = re.search(rf"^\| {v['hypothesis']} [^\n]*$", reading, flags=re.M)
        assert row, f"README.md has no row for {v['hypothesis']}"
        cells = [c.strip() for c in row.group(0).strip("|").split("|")]
        p = pooled.loc[v["ablation"]]
        assert cells[2:] == [
            pc.ci(v["diff"], v["diff_lo"], v["diff_hi"]),
            f"{v['won']}/{v['n']}",
            pc.p_text(v["holm_p"]),
            f"**{v['verdict']}**",
            pc.ci(p["diff"], p["diff_lo"], p["diff_hi"]),
            f"{p['won']}/{p['n']}",
        ], v["hypothesis"]
        assert v["seeds"] == "10-19" and p["seeds"] == "0-19"


def test_a_shipped_actor_gives_back_its_final_evaluation(tmp_path):
    """The shipped actors are what the final evaluation scored: evaluating one again (python -m td3core
    evaluate) gives its shipped episodes' returns on the same targets."""
    final = pd.read_csv(HORIZON / "tables" / "ablations_final.csv")
    assert set(final.groupby("run_dir")["episode"].count()) == {100}  # the plan's 100 episodes, every run
    assert set(final["seed"]) == REPLICATION_SEEDS  # seeds 0-9 shipped no actors: no final evaluation
    run_dir = sorted(final["run_dir"].unique())[0]
    actor = HORIZON / "actors" / Path(run_dir).relative_to("results/runs")
    out = tmp_path / "final.csv"
    cmd = [sys.executable, "-m", "td3core", "evaluate", "--run", str(actor), "--episodes", "5", "--out", str(out)]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    again = pd.read_csv(out)
    shipped = final[final["run_dir"] == run_dir].sort_values("episode").head(5)
    assert list(again["reset_seed"]) == list(shipped["reset_seed"]) == [1_000_000 + i for i in range(5)]
    # Identical on the machine that shipped them; another CPU kind's fp32 kernels differ in the last bits,
    # which 50 steps carry into a return far below 1e-3 (another actor's returns differ by tenths).
    np.testing.assert_allclose(again["return"], shipped["return"], rtol=0, atol=1e-3)


def test_ship_copies_exhibits_and_tables_but_no_run_files(tmp_path):
    results = tmp_path / "results"
    files = ("figures/a.png", "figures/a.pdf", "figures/fig1_reach.gif", "tables/t.csv", "tables/t.md")
    for f in files + ("figures/Hopper-v5/b.png", "tables/Hopper-v5/t.csv", "figures/Hopper-v5/fig1_reach.gif"):
        (results / f).parent.mkdir(parents=True, exist_ok=True)
        (results / f).write_text(f)
    (results / "runs/td3/seed0").mkdir(parents=True)
    (results / "runs/td3/seed0/actor.pt").write_text("weights")
    dest = tmp_path / "dest"
    (dest / "figures").mkdir(parents=True)
    (dest / "figures" / "stale.png").write_text("from an older run")
    written = ship_results.ship(results, dest)
    assert sorted(str(f.relative_to(dest)) for f in written) == [
        "figures/Hopper-v5/b.png",
        "figures/a.png",
        "tables/Hopper-v5/t.csv",
        "tables/t.csv",
        "tables/t.md",
    ]
    assert not (dest / "figures" / "stale.png").exists() and not (dest / "runs").exists()


def test_provenance_names_the_commit_the_runs_record(tmp_path):
    """trained_commit: --trained-commit, else what the runs' trained_on records, not the ship's commit."""
    results, dest = tmp_path / "results", tmp_path / "dest"
    (results / "figures").mkdir(parents=True)
    (results / "figures" / "a.png").write_text("png")
    (results / "tables").mkdir()
    segment = {"machine": "CPU A", "commit": "c1", "from_step": 0, "from_seconds": 0.0}
    run = {"total_seconds": 7200.0, "completed_steps": 1000, "diverged": False, "precision": "fp32"}
    rows = [{**run, "run_dir": f"r{i}", "group.members": 2, "trained_on": json.dumps([segment])} for i in range(2)]
    pd.DataFrame(rows).to_csv(results / "tables" / "ablations_runs.csv", index=False)
    args = ["--results", str(results), "--dest", str(dest), "--wall-s", "3600"]
    assert ship_results.main(args) == 0
    info = json.loads((dest / "provenance.json").read_text())
    assert info["trained_commit"] == "c1" and info["commit"] != "c1"
    assert info["trained_on"] == [
        {"machine": "CPU A", "runs": 2, "resumed_here": 0, "core_hours": 2.0, "precision": ["fp32"], "commits": ["c1"]}
    ]
    assert ship_results.main([*args, "--trained-commit", "abc"]) == 0
    assert json.loads((dest / "provenance.json").read_text())["trained_commit"] == "abc"


def test_a_retrained_fixed_policy_entry_records_its_retrained_actors(tmp_path):
    """--retrained with --actors-runs: the entry costs the retrained experiment's runs from the shipped
    tables, and the actors' source runs (not shipped) from their own runs table; other tables stay."""
    results, dest = tmp_path / "results", tmp_path / "dest"
    for d in (results / "figures", results / "tables", dest / "tables"):
        d.mkdir(parents=True)
    (results / "figures" / "fig4.png").write_text("png")
    segment = json.dumps([{"machine": "CPU B", "commit": "c2", "from_step": 0, "from_seconds": 0.0}])
    run = {"completed_steps": 1000, "diverged": False, "precision": "fp32", "trained_on": segment}
    actors = [{**run, "run_dir": f"runs/td3/seed{i}", "total_seconds": 3600.0, "group.members": 1} for i in (0, 1)]
    fixed = [
        {**run, "run_dir": f"runs/fixed-td3/seed{i}", "total_seconds": 1800.0, "group.members": 2}
        | {"fixed_actor": f"runs/td3/seed{i}/actor.pt"}
        for i in (0, 1)
    ]
    pd.DataFrame(actors).to_csv(tmp_path / "learning_curve_runs.csv", index=False)
    pd.DataFrame(fixed).to_csv(results / "tables" / "target_fixed_policy_runs.csv", index=False)
    kept = pd.DataFrame([{**run, "run_dir": "runs/ddpg/seed0", "total_seconds": 7200.0}])
    kept.to_csv(dest / "tables" / "ablations_runs.csv", index=False)
    (dest / "provenance.json").write_text(json.dumps({"scale": "s", "wall_seconds": 1}))
    (dest / "figures" / "Walker2d-v5").mkdir(parents=True)  # a render: a rebuild from tables has none
    (dest / "figures" / "Walker2d-v5" / "fig1_scene.png").write_text("render")
    (dest / "figures" / "fig4.png").write_text("stale")
    args = ["--results", str(results), "--dest", str(dest), "--wall-s", "100", "--retrained", "target_fixed_policy"]
    with pytest.raises(SystemExit, match="--actors-runs .*missing.csv: no such file"):
        ship_results.main([*args, "--actors-runs", str(tmp_path / "missing.csv")])
    assert ship_results.main([*args, "--actors-runs", str(tmp_path / "learning_curve_runs.csv")]) == 0
    info = json.loads((dest / "provenance.json").read_text())
    assert (dest / "tables" / "ablations_runs.csv").exists() and info["runs"] == 3
    assert (dest / "figures" / "Walker2d-v5" / "fig1_scene.png").read_text() == "render"
    assert (dest / "figures" / "fig4.png").read_text() == "png"  # the retrained exhibit replaces the shipped one
    (entry,) = info["retrained"]
    assert entry["runs"] == 2 and entry["core_hours"] == 0.5  # two members of one group, 1800 s each
    assert entry["actors"]["run_dirs"] == ["runs/td3/seed0", "runs/td3/seed1"]
    assert entry["actors"]["core_hours"] == 2.0 and entry["actors"]["trained_on"][0]["machine"] == "CPU B"


# ----------------------------------------------------------------------------- value error exhibit


def final_rows(method, seed, estimate, q1, true, smoothed, ctrl, smoothed_ctrl, step=3000):
    kinds = {
        valuestats.ESTIMATE: estimate,
        valuestats.ESTIMATE_Q1: q1,
        valuestats.TRUE: true,
        valuestats.SMOOTHED: smoothed,
        valuestats.CTRL: ctrl,
        valuestats.SMOOTHED_CTRL: smoothed_ctrl,
    }
    ids = dict(experiment="returns_table", method=method, run_method=method, tau=0.005, d=2, steps=step, seed=seed)
    # An earlier measurement without the final kinds: the decomposition reads the last one.
    early = [dict(ids, step=step // 2, kind=valuestats.TRUE, value=-100.0)]
    return early + [dict(ids, step=step, kind=k, value=v) for k, v in kinds.items()]


def test_smoothing_decomposition_by_hand():
    rows = []
    for seed in range(4):
        # td3-cdq: its estimate is the smoothed policy's value (residual 0), 1.5 of its 2.0 gap is control cost.
        rows += final_rows("td3-cdq", seed, -12.0 - seed, -12.0 - seed, -10.0 - seed, -12.0 - seed, -3.0, -4.5)
        # td3: min(Q1, Q2) sits 0.5 below Q1 and below the smoothed value.
        rows += final_rows("td3", seed, -12.5, -12.0, -10.0, -12.0, -3.0, -4.5)
    values = pd.DataFrame(rows)
    runs = pd.DataFrame(
        [
            {
                "experiment": "returns_table",
                "method": m,
                "tau": 0.005,
                "d": 2,
                "seed": s,
                "steps": 3000,
                "diverged": False,
                "config.target_policy_smoothing": True,
                "config.clipped_double_q": m == "td3",
            }
            for m in ("td3-cdq", "td3")
            for s in range(4)
        ]
    )
    t = value_error_methods.table(values, runs).set_index("method")
    cdq, td3 = t.loc["td3-cdq"], t.loc["td3"]
    assert cdq["bias"] == pytest.approx(-2.0) and cdq["smoothing_gap"] == pytest.approx(-2.0)
    assert cdq["smoothing_gap_ctrl"] == pytest.approx(-1.5) and cdq["smoothing_gap_dist"] == pytest.approx(-0.5)
    assert cdq["residual"] == pytest.approx(0.0) and cdq["cdq_min"] == 0.0
    assert td3["bias"] == pytest.approx(-2.5) and td3["residual"] == pytest.approx(-0.5)
    assert td3["cdq_min"] == pytest.approx(-0.5) and td3["n_measured"] == 4
    assert bool(td3["clipped_double_q"]) and not bool(cdq["clipped_double_q"])
    text = "\n".join(value_error_methods.readings(t.reset_index()))
    assert "TD3-CDQ: bias -2.00" in text and "residual +0.00" in text
    assert "min(Q1, Q2) − Q1 = -0.50" in text  # TD3's minimum, beside its bias


def test_an_extended_scale_lists_both_parts_and_ships_the_new_actors(tmp_path):
    """--extended: provenance keeps what DEST shipped as its first part and adds the runs trained now
    (their seeds, cost, machines, commit and UTC span); --actors ships the new runs' actor.pt and
    run.json; --rebuilt refuses results that hold other runs than DEST."""
    results, dest = tmp_path / "results", tmp_path / "dest"
    for d in (results / "figures", results / "tables", dest / "tables"):
        d.mkdir(parents=True)
    (results / "figures" / "fig8_ablations.png").write_text("png")
    old_seg = json.dumps([{"machine": "CPU A", "commit": "c1", "from_step": 0, "from_seconds": 0.0}])

    def row(seed, **extra):
        base = {"method": "td3", "seed": seed, "run_dir": f"results/runs/td3/tau0.005_d2/steps100/seed{seed}"}
        return base | {"completed_steps": 100, "total_seconds": 360.0, "diverged": False, "precision": "fp32"} | extra

    old = [row(s, trained_on=old_seg, **{"group.members": 2}) for s in (0, 1)]
    pd.DataFrame(old).to_csv(dest / "tables" / "ablations_runs.csv", index=False)
    (dest / "provenance.json").write_text(
        json.dumps({"scale": "s", "command": "first", "commit": "c1", "wall_seconds": 10, "runs": 2})
    )
    new_seg = [{"machine": "CPU B", "commit": "c2", "from_step": 0, "from_seconds": 0.0}]
    new = [
        row(
            s, **{"group.members": 2, "started_at": f"2026-01-0{s}T00:00:00Z", "finished_at": f"2026-01-0{s}T01:00:00Z"}
        )
        | {"trained_on": json.dumps([dict(new_seg[0], started_at=f"2026-01-0{s}T00:00:00Z")])}
        for s in (2, 3)
    ]
    pd.DataFrame(old + new).to_csv(results / "tables" / "ablations_runs.csv", index=False)
    for r in new:
        folder = results / "runs" / Path(r["run_dir"]).relative_to("results/runs")
        folder.mkdir(parents=True)
        (folder / "actor.pt").write_bytes(b"weights" + bytes([r["seed"]]))
        (folder / "run.json").write_text("{}")
    args = ["--results", str(results), "--dest", str(dest), "--wall-s", "7200", "--scale", "s"]
    with pytest.raises(SystemExit, match="--rebuilt: .* holds other runs"):
        ship_results.main([*args, "--rebuilt"])
    # The new runs staged first, in two parts: the staging folder's tables must hold exactly them.
    stage = tmp_path / "stage"
    (stage / "tables").mkdir(parents=True)
    staged_parts = [{"part": "shipped", "command": "part a"}, {"part": "extension", "command": "part b"}]
    (stage / "provenance.json").write_text(json.dumps({"scale": "s", "parts": staged_parts}))
    pd.DataFrame(new[:1]).to_csv(stage / "tables" / "ablations_runs.csv", index=False)
    before = (dest / "provenance.json").read_text()
    with pytest.raises(SystemExit, match="--staged .* other runs than the ones trained now"):
        ship_results.main([*args, "--extended", "--staged", str(stage / "provenance.json")])
    assert (dest / "provenance.json").read_text() == before and not (dest / "figures").exists()  # nothing written
    pd.DataFrame(new).to_csv(stage / "tables" / "ablations_runs.csv", index=False)
    extend = [*args, "--extended", "--actors", "--command", "second", "--staged", str(stage / "provenance.json")]
    assert ship_results.main(extend) == 0
    info = json.loads((dest / "provenance.json").read_text())
    first, second = info["parts"]
    assert second["staged"] == staged_parts
    assert (first["part"], first["seeds"], first["runs"], first["command"], first["commit"]) == (
        "shipped",
        "0-1",
        2,
        "first",
        "c1",
    )
    assert (second["part"], second["seeds"], second["runs"], second["command"]) == ("extension", "2-3", 2, "second")
    assert second["trained_commit"] == "c2" and second["trained_on"][0]["machine"] == "CPU B"
    assert (second["first_started_at"], second["last_finished_at"]) == ("2026-01-02T00:00:00Z", "2026-01-03T01:00:00Z")
    assert info["runs"] == 4 and info["wall_seconds"] == 10 + 7200 and info["trained_commit"] == ["c1", "c2"]
    assert second["core_hours"] == 0.1  # two members of one group, 360 s each
    for r in new:
        shipped = dest / "actors" / Path(r["run_dir"]).relative_to("results/runs")
        assert (shipped / "actor.pt").read_bytes() == b"weights" + bytes([r["seed"]]) and (
            shipped / "run.json"
        ).exists()
    assert not (dest / "actors" / "td3" / "tau0.005_d2" / "steps100" / "seed0").exists()  # shipped before: none


def test_a_first_ship_with_actors_ships_every_runs_actor_and_its_span(tmp_path):
    """A first ship (no --extended) with --actors: every run's actor.pt and run.json, and the UTC span
    the runs record; --actors with --rebuilt (nothing trained now) is refused by name."""
    results, dest = tmp_path / "results", tmp_path / "dest"
    (results / "figures").mkdir(parents=True)
    (results / "tables").mkdir()
    rows = []
    for seed in (10, 11):
        run_dir = f"results/runs/td3/tau0.005_d2/steps100/seed{seed}"
        rows.append(
            {"method": "td3", "seed": seed, "run_dir": run_dir, "completed_steps": 100, "total_seconds": 100.0}
            | {"diverged": False, "precision": "fp32", "started_at": f"2026-02-{seed}T00:00:00Z"}
            | {"finished_at": f"2026-02-{seed}T02:00:00Z"}
        )
        folder = results / "runs" / Path(run_dir).relative_to("results/runs")
        folder.mkdir(parents=True)
        (folder / "actor.pt").write_bytes(bytes([seed]))
        (folder / "run.json").write_text("{}")
    pd.DataFrame(rows).to_csv(results / "tables" / "ablations_runs.csv", index=False)
    args = ["--results", str(results), "--dest", str(dest), "--wall-s", "60", "--scale", "s", "--actors"]
    assert ship_results.main(args) == 0
    info = json.loads((dest / "provenance.json").read_text())
    assert (info["runs"], info["first_started_at"], info["last_finished_at"]) == (
        2,
        "2026-02-10T00:00:00Z",
        "2026-02-11T02:00:00Z",
    )
    shipped = sorted(p.relative_to(dest).as_posix() for p in (dest / "actors").rglob("*") if p.is_file())
    run_files = ("actor.pt", "run.json")
    assert shipped == [f"actors/td3/tau0.005_d2/steps100/seed{s}/{f}" for s in (10, 11) for f in run_files]
    assert (dest / "actors/td3/tau0.005_d2/steps100/seed11/actor.pt").read_bytes() == bytes([11])
    with pytest.raises(SystemExit, match="--actors: with --rebuilt or --retrained"):
        ship_results.main([*args, "--rebuilt"])
