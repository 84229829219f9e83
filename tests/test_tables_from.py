"""The aggregation into tidy tables, and a scale extended from shipped tidy tables (tables_from): the
runs they hold count as finished, only the others train, and the union keeps every shipped row."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from workflow_support import HORIZON, REPO, planned_rules, planned_train_dirs, script, snakemake

from td3workflow import study_config, study_grid


def _fake_run(run_dir: Path, method: str, seed: int, returns):
    run_dir.mkdir(parents=True)
    steps = np.arange(len(returns)) * 1000
    pd.DataFrame(
        {"step": steps, "mean_return": returns, "std_return": 0.1, "episode_returns": "1;2", "elapsed_s": 1.0}
    ).to_csv(run_dir / "evaluations.csv", index=False)
    pd.DataFrame({"step": [1000], "kind": ["true_value"], "value": [-3.0]}).to_csv(run_dir / "values.csv", index=False)
    (run_dir / "run.json").write_text(
        json.dumps(
            {"method": method, "seed": seed, "config": {"tau": 0.005, "hidden": [256, 256]}, "steps_per_second": 200.0}
        )
    )


def test_aggregate_labels_rows_by_the_experiments_method(tmp_path, monkeypatch):
    aggregate_runs = script("aggregate_runs")

    monkeypatch.chdir(tmp_path)
    members = []
    for method, run_method, d in [("td3", "td3", 2), ("td3-dp", "td3", 1)]:
        run_dir = f"results/runs/{run_method}/tau0.005_d{d}/steps2000/seed0"
        _fake_run(tmp_path / run_dir, run_method, 0, [-40.0, -10.0, -5.0])
        members.append(
            {
                "experiment": "ablations",
                "env": "Reacher-v5",
                "method": method,
                "run_method": run_method,
                "tau": 0.005,
                "d": d,
                "steps": 2000,
                "seed": 0,
                "run_dir": run_dir,
            }
        )
    tidy = aggregate_runs.aggregate(members)
    ev, va, runs = tidy["evaluations"], tidy["values"], tidy["runs"]
    assert list(ev.columns[:11]) == [
        "experiment",
        "env",
        "method",
        "run_method",
        "tau",
        "d",
        "steps",
        "seed",
        "step",
        "mean_return",
        "std_return",
    ]
    assert len(ev) == 6 and list(dict.fromkeys(ev["method"])) == ["td3", "td3-dp"]
    assert set(va["kind"]) == {"true_value"} and len(va) == 2
    assert list(runs["method"]) == ["td3", "td3-dp"] and list(runs["run_method"]) == ["td3", "td3"]
    assert runs["config.hidden"].iloc[0] == "256,256"


def test_a_run_another_experiments_tables_hold_aggregates_as_from_its_folder(tmp_path, monkeypatch):
    """An experiment asking for a run that only another experiment's shipped tables hold (the policy
    delay figure's TD3 at d = 2, shipped with Table 3) reads it from those tables: its tables come out
    byte for byte as aggregated from the run's folder, relabelled with its own method and grid fields."""
    aggregate_runs = script("aggregate_runs")
    monkeypatch.chdir(tmp_path)
    folders = {}
    for run_method, d, seed, returns in [("td3", 2, 0, [-40.0, -9.5, -4.25]), ("td3", 2, 1, [-30.0, -7.0, -3.5])]:
        folders[seed] = f"results/runs/{run_method}/tau0.005_d{d}/steps2000/seed{seed}"
        _fake_run(tmp_path / folders[seed], run_method, seed, returns)
        pd.DataFrame({"episode": [0, 1], "reset_seed": [7, 8], "return": [-3.25 - seed, -4.0], "length": 50}).to_csv(
            tmp_path / folders[seed] / aggregate_runs.FINAL_FILE, index=False
        )

    def member(experiment, method, seed, **grid):
        ids = {"experiment": experiment, "env": "Reacher-v5", "method": method, "run_method": "td3"}
        return ids | {"tau": 0.005, "d": 2, **grid, "steps": 2000, "seed": seed, "run_dir": folders[seed]}

    # The holder shows seed 0 under two names (as ddpg_baseline and returns_table could): read once.
    holder = [member("returns_table", name, s) for name in ("td3", "td3-copy") for s in (0, 1)]
    shipped = {}
    for kind, df in aggregate_runs.aggregate(holder).items():
        shipped[kind] = str(tmp_path / f"returns_table_{kind}.csv")
        df.to_csv(shipped[kind], index=False)

    asking = [member("smoothing_noise", "td3", s, policy_noise=0.2) for s in (0, 1)]
    fresh = aggregate_runs.aggregate(asking)
    borrowed = aggregate_runs.aggregate([m | {"shipped_from": shipped} for m in asking])
    for kind in aggregate_runs.KINDS:
        assert len(fresh[kind]) > 0, kind
        assert borrowed[kind].to_csv(index=False) == fresh[kind].to_csv(index=False), kind
    assert set(borrowed["evaluations"]["experiment"]) == {"smoothing_noise"}
    assert list(borrowed["runs"]["policy_noise"]) == [0.2, 0.2]
    # Each member gets its own run's rows, once: seed 1's returns are not seed 0's.
    ev = borrowed["evaluations"]
    assert list(ev.loc[ev["seed"] == 1, "mean_return"].astype(float)) == [-30.0, -7.0, -3.5]
    assert list(borrowed["final"]["return"].astype(float)) == [-3.25, -4.0, -4.25, -4.0]


def test_horizon_extended_from_its_first_ten_seeds_plans_seeds_10_to_19_alone(tmp_path):
    """The replication's plan: with the shipped tables of seeds 0-9 alone (the shipped ones, less the
    later seeds) and the config's 20 seeds, the dry run trains exactly the 40 runs of seeds 10-19."""
    assert study_grid.seed_list(
        study_config.load_config(scale="horizon")["experiments"]["ablations"]["seeds"]["horizon"]
    ) == list(range(20))
    shipped = REPO / "docs" / "results" / "horizon" / "tables"
    first = tmp_path / "first"
    first.mkdir()
    for f in shipped.glob("ablations_*.csv"):
        t = pd.read_csv(f, dtype=str, keep_default_na=False)
        (first / f.name).write_text(t[pd.to_numeric(t["seed"]) < 10].to_csv(index=False))
    _, out = snakemake("-n", "--config", "scale=horizon", f"tables_from={first}", workdir=tmp_path / "wd")
    dirs = planned_train_dirs(out)
    assert sorted(dirs) == sorted(f"results/runs/{c}/steps45000/seed{s}" for c in HORIZON for s in range(10, 20))
    assert planned_rules(out).get("final_evaluation", 0) == 40  # and each new run's final evaluation


# The ablations' tidy tables, one per kind (tables_from reads these; index 2 is the runs table).
ABLATION_TABLES = [f"results/tables/ablations_{k}.csv" for k in ("evaluations", "values", "runs", "final")]


@pytest.mark.slow
def test_a_scale_extended_from_shipped_tables_trains_only_the_runs_they_lack(tmp_path):
    """Ship one seed of the ablations, ask for two with tables_from: only seed 1 trains; the union holds
    both, every shipped row byte for byte (the runs table's old rows gain empty cells for the new
    columns alone); a rebuild from the union trains nothing; a shipped run under other steps is refused."""
    tables = ABLATION_TABLES

    others = [e for e in yaml.safe_load((REPO / "config.yaml").read_text())["experiments"] if e != "ablations"]

    def config(seeds, steps=None, tables_from=None):
        exp = {"seeds": {"smoke": seeds}} | ({"steps": {"smoke": steps}} if steps else {})
        overlay = tmp_path / f"ablations-{seeds}-{steps}.yaml"
        # The ablations alone: the other experiments share its runs, and their tables are not shipped here.
        experiments = {"ablations": exp} | {e: {"enabled": False} for e in others}
        overlay.write_text(yaml.safe_dump({"experiments": experiments}))
        extra = [f"tables_from={tables_from}"] if tables_from else []
        return ["--configfile", str(REPO / "config.yaml"), str(overlay), "--config", "scale=smoke", *extra]

    first = tmp_path / "first"
    snakemake("--cores", "2", *config(1), "--", *tables, workdir=first)
    shipped = tmp_path / "shipped"
    shipped.mkdir()
    for t in tables:
        (shipped / Path(t).name).write_bytes((first / t).read_bytes())
    # As shipped before runs recorded when they ran: the runs table without started_at and finished_at.
    with open(first / tables[2], newline="") as f:
        rows = list(csv.reader(f))
    keep = [i for i, c in enumerate(rows[0]) if c not in ("started_at", "finished_at")]
    assert len(keep) == len(rows[0]) - 2, rows[0]
    with open(shipped / Path(tables[2]).name, "w", newline="") as f:
        csv.writer(f, lineterminator="\n").writerows([[r[i] for i in keep] for r in rows])

    second = tmp_path / "second"
    _, plan = snakemake("-n", "--cores", "2", *config(2, tables_from=shipped), "--", *tables, workdir=second)
    assert sorted(Path(d).name for d in planned_train_dirs(plan)) == ["seed1"] * 4, plan[-3000:]
    snakemake("--cores", "2", *config(2, tables_from=shipped), "--", *tables, workdir=second)
    assert not list((second / "results" / "runs").glob("**/seed0"))  # the shipped seed was not retrained
    for t in tables:
        old = (shipped / Path(t).name).read_text().splitlines()
        union = (second / t).read_text().splitlines()
        frame = pd.read_csv(second / t)
        assert sorted(frame["seed"].unique()) == [0, 1], t
        if t.endswith("_runs.csv"):  # new runs record more (started_at, ...): old rows keep their cells
            assert union[0].startswith(old[0]) and len(union[0]) > len(old[0])
            assert all(any(u.startswith(o) for u in union[1:]) for o in old[1:])
        else:
            assert union[0] == old[0] and set(old[1:]) <= set(union[1:]), t
        assert len(union) == 2 * len(old) - 1, t  # as many rows of seed 1 as of seed 0
    new = pd.read_csv(second / tables[2])
    started = new.loc[new["seed"] == 1, "started_at"]
    assert started.notna().all() and new.loc[new["seed"] == 0, "started_at"].isna().all()

    # The union as shipped tables: everything is there, nothing trains, the tables come back as they are.
    third = tmp_path / "third"
    _, out = snakemake(
        "--cores", "2", *config(2, tables_from=second / "results" / "tables"), "--", *tables, workdir=third
    )
    assert "td3core train" not in out and not (third / "results" / "runs").exists()
    assert all((third / t).read_bytes() == (second / t).read_bytes() for t in tables)

    code, out = snakemake("-n", *config(2, steps=3000, tables_from=shipped), workdir=tmp_path / "fourth", check=False)
    assert code != 0 and "shipped run results/runs/td3/tau0.005_d2/steps2000/seed0" in out
    assert "steps 2000 shipped, 3000 now" in out


def test_tables_from_without_shipped_tables_is_refused(tmp_path):
    """A tables_from folder with no shipped tables (a relative path seen from --directory, a typo) is an
    error naming it, not a scale with nothing shipped: that would train every run again."""
    code, out = snakemake(
        "-n", "--config", "scale=horizon", f"tables_from={tmp_path / 'nope'}", workdir=tmp_path / "wd", check=False
    )
    assert code != 0 and f"tables_from={tmp_path / 'nope'}: no such folder" in out
    assert "rule train_" not in out


# The ablations ship; the policy delay figure, asking for two of their runs, extends from them.
EXPERIMENTS = ("ablations", "policy_delay")


@pytest.mark.slow
def test_an_experiment_extends_from_runs_another_experiments_tables_hold(tmp_path):
    """Ship the ablations (seed 0), then ask for the policy delay figure too: its TD3 at d = 1 and 2
    are the ablations' runs and are not trained again; only d = 4 trains, and its tables are byte for
    byte those of a build that trained all three here (the runs table: the shared runs' rows)."""
    others = [e for e in yaml.safe_load((REPO / "config.yaml").read_text())["experiments"] if e not in EXPERIMENTS]

    def config(*enabled, tables_from=None):
        experiments = {e: {"seeds": {"smoke": 1}} if e in enabled else {"enabled": False} for e in EXPERIMENTS}
        overlay = tmp_path / f"{'-'.join(enabled)}.yaml"
        overlay.write_text(yaml.safe_dump({"experiments": experiments | {e: {"enabled": False} for e in others}}))
        extra = [f"tables_from={tables_from}"] if tables_from else []
        return ["--configfile", str(REPO / "config.yaml"), str(overlay), "--config", "scale=smoke", *extra]

    delay = [t.replace("ablations_", "policy_delay_") for t in ABLATION_TABLES]
    first = tmp_path / "first"
    snakemake("--cores", "2", *config("ablations"), "--", *ABLATION_TABLES, workdir=first)
    shipped = tmp_path / "shipped"
    shipped.mkdir()
    for t in ABLATION_TABLES:
        (shipped / Path(t).name).write_bytes((first / t).read_bytes())
    snakemake("--cores", "2", *config(*EXPERIMENTS), "--", *delay, workdir=first)

    second = tmp_path / "second"
    both = config(*EXPERIMENTS, tables_from=shipped)
    _, plan = snakemake("-n", "--cores", "2", *both, "--", *delay, workdir=second)
    assert planned_train_dirs(plan) == ["results/runs/td3/tau0.005_d4/steps2000/seed0"], plan[-3000:]
    snakemake("--cores", "2", *both, "--", *delay, workdir=second)
    runs = second / "results" / "runs"
    assert [str(p.relative_to(runs)) for p in runs.glob("*/*")] == ["td3/tau0.005_d4"]
    for t in delay[:2] + delay[3:]:  # evaluations, values, final
        assert (second / t).read_bytes() == (first / t).read_bytes(), t
    fresh, extended = ((w / delay[2]).read_text().splitlines() for w in (first, second))
    assert extended[0] == fresh[0]
    shared = [r for r in fresh[1:] if "_d4/" not in r]
    assert len(shared) == 2 and set(shared) <= set(extended[1:])
    log = (second / "results" / "logs" / "aggregate" / "policy_delay.log").read_text()
    assert "2 from other experiments' shipped tables" in log, log


@pytest.mark.parametrize(
    "scale, experiment, every",
    [("verify", "overestimation", 5000), ("horizon", "ablations", 15000), ("locomotion", "overestimation", 12500)],
)
def test_each_shipped_scale_holds_the_value_measurements_its_config_reads(scale, experiment, every):
    """Every run a shipped scale's tables hold was measured at every step its experiments read, the runs
    that diverged (verify's and locomotion's tau = 1 and 0.1 learners) up to their divergence; the verify
    tables predate run.json's measure_final. One experiment read more often names the steps its runs lack."""
    from td3workflow import shipped_runs

    presets, tables = study_grid.load_presets(), str(REPO / "docs" / "results" / scale / "tables")

    def lacking(cfg):
        members = {e: study_grid.experiment_cells(cfg, e, presets) for e in study_grid.experiment_names(cfg)}
        shipped, problems = shipped_runs.shipped(tables, members, cfg["scales"][scale], study_grid.load_presets)
        assert problems == [] and set().union(*shipped.values()) == {m.run.dir for ms in members.values() for m in ms}
        return shipped_runs.missing_measurements(tables, shipped, study_grid.run_periods(cfg, presets))

    cfg = study_config.load_config(scale=scale)
    assert lacking(cfg) == {}
    measured = cfg["experiments"][experiment].get("measure_every", {}).get(scale)  # None: the last step alone
    cfg["experiments"][experiment].setdefault("measure_every", {})[scale] = every
    runs = {m.run for m in study_grid.experiment_cells(cfg, experiment, presets)}
    missing = lacking(cfg)
    assert set(missing) == runs
    for r, steps in missing.items():
        assert steps == [s for s in range(every, r.steps, every) if not measured or s % measured], r.dir
