"""What each scale plans (`snakemake -n` in a temporary --directory): every run once, in groups of
seeds, with the commands, exhibits and tasks that config.yaml asks for; and the workflow lints clean."""

from __future__ import annotations

import re
from collections import Counter
from pathlib import Path

import yaml
from workflow_support import HORIZON, REPO, dry_run_jobs, planned_rules, planned_train_dirs, snakemake, train_jobs

from td3workflow import study_config, study_grid


def test_lint_reports_nothing(tmp_path):
    code, out = snakemake("--lint", workdir=tmp_path, check=False)
    assert code == 0, out
    assert "Lints for" not in out, out


def paper_runs_by_hand() -> set[str]:
    """config.yaml's paper scale de-duplicated by hand (166 runs): Table 3's six methods and Figure 6's
    d = 4 at 10 seeds x 500k (td3-dp is td3 at d = 1, Figures 3 and 7 reuse td3 and ourddpg; 70), the
    learned-policy tau runs (ourddpg, 3 tau x 10 seeds x 200k; 30), the d x tau grid (16 cells x 3
    seeds x 200k; 48), the sigma sweep's 0.1 and 0.4 (3 seeds x 500k; sigma 0.2 is td3's seeds 0-2; 6)
    and the fixed-policy critics (4 tau x 3 seeds x 500k; 12)."""
    cells = {f"{c}/steps500000": 10 for c in ("td3/tau0.005_d2", "td3/tau0.005_d1", "td3/tau0.005_d4")}
    cells |= {f"{c}/steps500000": 10 for c in ("td3-cdq/tau0.005_d2", "td3-tps/tau0.005_d2")}
    cells |= {"ourddpg/tau0.005_d1/steps500000": 10, "ddpg/tau0.001_d1/steps500000": 10}
    cells |= {f"ourddpg/tau{t}_d1/steps200000": 10 for t in ("1", "0.1", "0.01")}
    cells |= {f"td3/tau{t}_d{d}/steps200000": 3 for t in ("0.001", "0.005", "0.01", "0.1") for d in (1, 2, 4, 8)}
    cells |= {f"td3/tau0.005_d2_policy_noise{s}/steps500000": 3 for s in ("0.1", "0.4")}
    cells |= {f"fixed-td3/tau{t}_d2/steps500000": 3 for t in ("1", "0.1", "0.01", "0.005")}
    return {f"results/runs/{c}/seed{seed}" for c, n in cells.items() for seed in range(n)}


def test_paper_dry_run_schedules_each_run_once(tmp_path):
    _, out = snakemake("-n", "--config", "scale=paper", workdir=tmp_path)
    assert "td3-reacher: the study" not in out  # the cost is said before real runs only
    dirs = planned_train_dirs(out)
    assert len(dirs) == len(set(dirs)), "a run is scheduled twice"
    assert set(dirs) == paper_runs_by_hand() and len(dirs) == 166
    # One job per run at the paper scale (group_seeds: 1, its parts hold whole runs): 166 train rules,
    # each planned once, each with one run.
    jobs = train_jobs(planned_rules(out))
    assert len(jobs) == 166 and set(jobs.values()) == {1}
    assert all(re.search(r"_seeds\d+$", rule) for rule in jobs), sorted(jobs)[:3]
    assert not (tmp_path / "results").exists()


def test_verify_dry_run_plans_ten_seeds_of_every_table3_method(tmp_path):
    """The verify scale (docs/results/verify): what config.yaml asks for, de-duplicated by hand here."""
    _, out = snakemake("-n", "--config", "scale=verify", workdir=tmp_path)
    dirs = planned_train_dirs(out)
    assert len(dirs) == len(set(dirs)) == 113
    seeds = Counter(d.rsplit("/seed", 1)[0] for d in dirs)
    # Table 3's six methods and Figure 6's d = 4: td3-dp is td3 at d = 1, Figure 3 reuses td3 and ourddpg.
    ten = ["td3/tau0.005_d2", "td3/tau0.005_d1", "td3/tau0.005_d4", "td3-cdq/tau0.005_d2", "td3-tps/tau0.005_d2"]
    ten += ["ourddpg/tau0.005_d1", "ddpg/tau0.001_d1"]
    assert {c: n for c, n in seeds.items() if n == 10} == {f"results/runs/{c}/steps30000": 10 for c in ten}
    # Reduced seeds: target networks with a learned (3) and a fixed policy (2), the d x tau grid (1).
    learned = {f"results/runs/ourddpg/tau{t}_d1/steps20000": 3 for t in ("1", "0.1", "0.01")}
    fixed = {f"results/runs/fixed-td3/tau{t}_d2/steps40000": 2 for t in ("1", "0.1", "0.01", "0.005")}
    grid = {
        f"results/runs/td3/tau{t}_d{d}/steps10000": 1 for t in ("0.001", "0.005", "0.01", "0.1") for d in (1, 2, 4, 8)
    }
    # The sigma sweep: td3 at policy_noise 0.1 and 0.4 (5 seeds); 0.2 is td3's own run.
    sigma = {f"results/runs/td3/tau0.005_d2_policy_noise{s}/steps30000": 5 for s in ("0.1", "0.4")}
    assert dict(seeds) == {**{f"results/runs/{c}/steps30000": 10 for c in ten}, **learned, **fixed, **grid, **sigma}
    # Groups of at most 5 seeds: two jobs per 10-seed configuration.
    groups = re.findall(r"--seeds (\S+) --out results/runs/\S+/steps30000/", out)
    assert sorted(groups) == sorted(["0-4", "5-9"] * len(ten) + ["0-4"] * len(sigma))
    n_jobs = 2 * len(ten) + len(learned) + len(fixed) + len(grid) + len(sigma)
    assert len(train_jobs(planned_rules(out))) == n_jobs == 39
    assert "--policy-noise 0.4" in out and out.count("--policy-noise") == 2
    assert "--total-steps 30000" in out and "--precision auto" in out


def test_horizon_dry_run_plans_td3_and_its_ablations_at_45k(tmp_path):
    """The horizon scale: every seed of TD3, TD3-CDQ, TD3-DP (td3 at d = 1) and TD3-TPS at 45k in groups
    of 5, evaluated every 2,500 steps, measured at the last step only; the ablation exhibits alone."""
    seeds = study_grid.seed_list(
        study_config.load_config(scale="horizon")["experiments"]["ablations"]["seeds"]["horizon"]
    )
    assert seeds == list(range(len(seeds))) and len(seeds) % 5 == 0 and len(seeds) >= 10
    _, out = snakemake("-n", "--config", "scale=horizon", workdir=tmp_path)
    dirs = planned_train_dirs(out)
    assert Counter(d.rsplit("/seed", 1)[0] for d in dirs) == {
        f"results/runs/{c}/steps45000": len(seeds) for c in HORIZON
    }
    groups = re.findall(r"--seeds (\S+) --out results/runs/\S+/steps45000/", out)
    chunks = [f"{s}-{s + 4}" for s in seeds[::5]]
    assert sorted(groups) == sorted(chunks * 4)
    assert out.count("--eval-every 2500 --measure-every 0 --measure-final true") == 4 * len(chunks)
    exhibits = {Path(f).name for f in dry_run_jobs(out) if f.startswith(("results/figures/", "results/tables/"))}
    assert {
        "fig8_ablations.png",
        "poi_steps.png",
        "poi_steps.md",
        "paired_comparisons.png",
        "table3_returns.md",
    } <= exhibits
    assert not exhibits & {
        "fig7_learning_curve.png",
        "fig9_ddpg.png",
        "fig3_overestimation.png",
        "table1_hyperparameters.md",
    }


def test_locomotion_scale_runs_the_task_experiments_alone(presets):
    """The locomotion scale plans only the experiments that name it, on their own tasks; every other
    scale keeps the study's task (the tests of the paper, verify and quick dry runs hold them)."""
    cfg = study_config.load_config(scale="locomotion")
    assert study_grid.experiment_names(cfg) == [
        "learning_curve",
        "overestimation",
        "target_fixed_policy",
        "target_learned_policy",
    ]
    assert study_grid.experiment_envs(cfg, "overestimation") == ["Hopper-v5", "Walker2d-v5"]
    assert study_grid.experiment_envs(cfg, "overestimation", scale="quick") == ["Reacher-v5"]
    assert study_grid.experiment_cells(cfg, "ablations", presets) == []
    for scale in ("paper", "verify", "quick", "smoke"):
        runs = study_grid.study_runs(cfg, presets, scale=scale) + study_grid.study_runs(
            cfg, presets, scale=scale, kind="fixed_policy"
        )
        assert {r.env for r in runs} == {"Reacher-v5"}


def test_locomotion_dry_run_plans_the_td3_papers_value_experiments(tmp_path):
    """Hopper-v5 and Walker2d-v5 (the TD3 paper's Figures 1 and 3): what config.yaml asks for,
    de-duplicated by hand here; no Reacher run, no Reacher exhibit."""
    _, out = snakemake("-n", "--config", "scale=locomotion", workdir=tmp_path)
    dirs = planned_train_dirs(out)
    assert len(dirs) == len(set(dirs)) == 34
    seeds = Counter(d.rsplit("/seed", 1)[0] for d in dirs)
    # TD3 (learning curve and Figure 1 share it) and OurDDPG, 5 seeds x 125k on both tasks.
    main = {
        f"results/runs/{t}/{m}/steps125000": 5
        for t in ("Hopper-v5", "Walker2d-v5")
        for m in ("td3/tau0.005_d2", "ourddpg/tau0.005_d1")
    }
    learned = {f"results/runs/Walker2d-v5/ourddpg/tau{t}_d1/steps100000": 2 for t in ("1", "0.1", "0.01")}
    fixed = {f"results/runs/Walker2d-v5/fixed-td3/tau{t}_d2/steps150000": 2 for t in ("1", "0.1", "0.01", "0.005")}
    assert dict(seeds) == {**main, **learned, **fixed}
    jobs = dry_run_jobs(out)
    # The fixed actors are the Walker2d learning curve's own.
    fixed_cmds = {c for f, c in jobs.items() if "/fixed-td3/" in f and f.endswith("run.json")}
    assert fixed_cmds and all(
        "--fixed-actor results/runs/Walker2d-v5/td3/tau0.005_d2/steps125000/seed{seed}/actor.pt" in c
        and "--env-id Walker2d-v5" in c
        for c in fixed_cmds
    )
    exhibits = {
        f for f in jobs if f.startswith(("results/figures/", "results/tables/")) and f.endswith((".png", ".md"))
    }
    per_task = {"fig7_learning_curve.png", "fig3_overestimation.png", "fig1_filmstrip.png", "value_findings.md"}
    per_task |= {"reference_comparison.md"}
    walker = {"fig4_target_fixed_policy.png", "fig5_target_learned_policy.png"}
    expected = {
        f"results/figures/{t}/{f}" for t in ("Hopper-v5", "Walker2d-v5") for f in per_task if f.endswith(".png")
    }
    expected |= {f"results/tables/{t}/{f}" for t in ("Hopper-v5", "Walker2d-v5") for f in per_task if f.endswith(".md")}
    expected |= {f"results/figures/Walker2d-v5/{f}" for f in walker}
    expected |= {f for f in exhibits if f.endswith("fig1_scene.png")}
    assert exhibits == expected
    assert "--total-steps 125000" in out and "--precision auto" in out and "--true-value-rollouts 200" in out


def test_a_task_added_to_experiments_adds_its_runs_and_exhibits_and_changes_nothing_of_reacher(tmp_path):
    """envs: [Reacher-v5] (the default) plans the study's task alone; adding Hopper-v5 and Walker2d-v5
    plans each of its jobs again with the same command, and adds their runs and exhibits under their own
    folders."""
    _, plain = snakemake("-n", "--config", "scale=quick", workdir=tmp_path / "plain")
    overlay = tmp_path / "tasks.yaml"
    envs = {"envs": ["Reacher-v5", "Hopper-v5", "Walker2d-v5"]}
    overlay.write_text(yaml.safe_dump({"experiments": {"learning_curve": envs, "overestimation": envs}}))
    config = ["--configfile", str(REPO / "config.yaml"), str(overlay), "--config", "scale=quick"]
    _, tasks = snakemake("-n", *config, workdir=tmp_path / "tasks")
    before, after = dry_run_jobs(plain), dry_run_jobs(tasks)
    assert sum(c.startswith("python -m td3core train") for c in before.values()) > 100  # the parse found them
    assert all("Hopper" not in f and "Walker" not in f for f in before)
    assert all("--env-id" not in c for c in before.values())
    # Every job of before is planned again, with the same command.
    assert {f: c for f, c in after.items() if f in before} == before
    new = set(after) - set(before)
    assert new and all("/Hopper-v5/" in f or "/Walker2d-v5/" in f for f in new), sorted(new)[:5]
    for task in ("Hopper-v5", "Walker2d-v5"):
        runs = [c for f, c in after.items() if f.startswith(f"results/runs/{task}/") and f.endswith("run.json")]
        assert runs and all(f"--env-id {task}" in c for c in runs)
        for exhibit in ("fig7_learning_curve.png", "fig3_overestimation.png", "fig1_filmstrip.png"):
            assert f"results/figures/{task}/{exhibit}" in after
        assert f"results/tables/{task}/value_findings.md" in after
        assert f"results/figures/{task}/fig8_ablations.png" not in after  # not an experiment of the task
    hopper = [f for f in new if f.startswith("results/runs/Hopper-v5/") and f.endswith("/run.json")]
    assert len(hopper) == 2 * 3  # td3 (learning curve and Figure 3 share it) and ourddpg, 3 seeds each
