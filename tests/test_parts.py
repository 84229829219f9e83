"""A scale trained in parts: the next part's plan (whole groups that fit, in the plan's order), the
tables config of the runs then in, and the command the planner prints against what `snakemake -n`
then plans. Also the inputs a part depends on: method_seeds, seeds as text, --config's types, the
tables_from folder.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import yaml
from workflow_support import snakemake_command

from td3workflow import parts, shipped_runs, study_config, study_grid

REPO = Path(__file__).resolve().parents[1]
PRESETS = study_grid.load_presets()


def smoke_config() -> dict:
    raw = yaml.safe_load((REPO / "config.yaml").read_text())
    raw["scale"] = "smoke"
    study_config.prepare(raw)
    return raw


def fake_group(method: str, seed: int) -> study_grid.RunGroup:
    run = study_grid.Run(method=method, tau=0.005, d=2, steps=1000, seed=seed)
    return study_grid.RunGroup((run,))


# --- the plan: whole groups, on the core that frees first, within the hours --------------------------


def test_plan_places_whole_groups_in_order_and_skips_what_does_not_fit():
    hour = 3600.0
    estimated = [
        ("td3", fake_group("td3", 0), 1.2 * hour),
        ("td3", fake_group("td3", 1), 1.2 * hour),
        ("td3", fake_group("td3", 2), 1.2 * hour),  # no core has 1.2 h left: skipped, never shortened
        ("ddpg", fake_group("ddpg", 0), 0.5 * hour),
        ("ddpg", fake_group("ddpg", 1), 0.5 * hour),
        ("ddpg", fake_group("ddpg", 2), 0.5 * hour),  # both cores at 1.7 h: does not fit
    ]
    part = parts.plan(estimated, hours=2.0, cores=2)
    assert [(p.label, p.group.seeds[0], p.core) for p in part] == [
        ("td3", 0, 0),
        ("td3", 1, 1),
        ("ddpg", 0, 0),
        ("ddpg", 1, 1),
    ]
    for core in (0, 1):
        assert sum(p.seconds for p in part if p.core == core) <= 2 * hour


def test_plan_is_empty_when_not_even_one_group_fits():
    assert parts.plan([("td3", fake_group("td3", 0), 3 * 3600.0)], hours=2.0, cores=2) == []


def test_a_run_is_planned_under_the_name_its_experiments_give_it():
    config = smoke_config()
    labels = parts.run_labels(config, PRESETS, "smoke")
    groups = study_grid.study_groups(config, PRESETS, "smoke")
    by_dir = {g.runs[0].dir: parts.label_of(g, labels, list(study_grid.METHOD_ORDER)) for g in groups}
    # TD3-DP is td3 at d = 1 (its folder), and policy_delay names the same run td3: planned as td3-dp.
    dp = next(d for d in by_dir if "/td3/" in d and "_d1/" in d and "steps2000" in d)
    assert by_dir[dp] == "td3-dp"
    td3 = next(d for d in by_dir if "/td3/tau0.005_d2/steps2000/" in d)
    assert by_dir[td3] == "td3"


# --- the tables config: exactly the runs in --------------------------------------------------------


def test_tables_config_holds_exactly_the_runs_in():
    config = smoke_config()
    members = {e: study_grid.experiment_cells(config, e, PRESETS, "smoke") for e in study_grid.experiment_names(config)}
    td3 = {m.run.dir for m in members["returns_table"] if m.method == "td3"}
    ddpg_seed0 = {m.run.dir for m in members["returns_table"] if m.method == "ddpg" and m.seed == 0}
    runs_in = td3 | ddpg_seed0
    overrides = parts.tables_config(config, PRESETS, "smoke", runs_in)
    raw = yaml.safe_load((REPO / "config.yaml").read_text())
    for name, entry in overrides["experiments"].items():
        raw["experiments"][name].update(entry)
    raw["scale"] = "smoke"
    study_config.prepare(raw)  # the written config is a valid one
    held = {
        e: {m.run.dir for m in study_grid.experiment_cells(raw, e, PRESETS, "smoke")}
        for e in study_grid.experiment_names(raw)
    }
    for name, cells in members.items():
        wanted = {m.run.dir for m in cells}
        # An experiment keeps the runs in that it asks for, unless one of its (method, seed)s lacks a
        # cell (several tau or d); no run that is not in.
        assert held.get(name, set()) <= runs_in & wanted
    assert held["returns_table"] == runs_in
    assert overrides["experiments"]["returns_table"]["methods"] == ["td3", "ddpg"]
    assert overrides["experiments"]["returns_table"]["method_seeds"] == {"smoke": {"ddpg": [0]}}
    assert overrides["experiments"]["target_learned_policy"] == {"enabled": False}  # ourddpg: none in


# --- inputs a part relies on ---------------------------------------------------------------------------


def test_method_seeds_give_a_method_fewer_seeds():
    raw = yaml.safe_load((REPO / "config.yaml").read_text())
    raw["experiments"]["ablations"]["method_seeds"] = {"smoke": {"td3-cdq": [1]}}
    raw["scale"] = "smoke"
    study_config.prepare(raw)
    seeds = {}
    for m in study_grid.experiment_cells(raw, "ablations", PRESETS, "smoke"):
        seeds.setdefault(m.method, []).append(m.seed)
    assert seeds == {"td3": [0, 1], "td3-cdq": [1], "td3-dp": [0, 1], "td3-tps": [0, 1]}


@pytest.mark.parametrize(
    "method_seeds, named",
    [
        ({"smoke": {"ddpg": [0]}}, "experiments.ablations.method_seeds.smoke.ddpg: not one of the experiment's"),
        ({"locomotion": {"td3": [0]}}, "experiments.ablations.method_seeds.locomotion: the experiment does not run"),
        ({"smoke": {"td3": "3"}}, "experiments.ablations.method_seeds.smoke.td3: '3' is text"),
    ],
)
def test_method_seeds_problems_are_named(method_seeds, named):
    raw = yaml.safe_load((REPO / "config.yaml").read_text())
    raw["experiments"]["ablations"]["method_seeds"] = method_seeds
    with pytest.raises(study_config.ConfigError, match=re.escape(named)):
        study_config.check_config(raw)


@pytest.mark.parametrize("text", ["5", "0", " 7 "])
def test_seeds_as_a_bare_number_in_text_are_refused(text):
    """'5' could be five seeds or seed 5 (and --config passes nested values as text): refused."""
    with pytest.raises(Exception, match="is text"):
        study_grid.seed_list(text)
    assert (
        study_grid.seed_list("5-5") == [5]
        and study_grid.seed_list([5]) == [5]
        and study_grid.seed_list(5)
        == [
            0,
            1,
            2,
            3,
            4,
        ]
    )


def test_config_values_mean_what_they_mean_in_a_config_file():
    """Snakemake's --config hands nested values over as text; they are read again as YAML would."""
    given = {"experiments": {"ablations": {"seeds": {"quick": "5", "horizon": "10-19"}, "tau": ["0.1", "1"]}}}
    typed = study_config.typed_overrides({**given, "scale": "quick", "tables_from": "docs/results/verify/tables"})
    assert typed["experiments"]["ablations"]["seeds"] == {"quick": 5, "horizon": "10-19"}
    assert typed["experiments"]["ablations"]["tau"] == [0.1, 1]
    assert typed["scale"] == "quick" and typed["tables_from"] == "docs/results/verify/tables"


def test_tables_from_must_hold_tables_at_its_own_level(tmp_path):
    assert shipped_runs.tables_folder_problem(REPO / "docs/results/verify/tables") is None
    assert shipped_runs.tables_folder_problem(REPO / "docs/results/locomotion/tables") is None  # task subfolders
    problem = shipped_runs.tables_folder_problem(REPO / "docs/results/verify")
    assert "no tidy tables at its own level" in problem
    assert f"give tables_from={REPO / 'docs/results/verify/tables'}" in problem
    assert "no such folder" in shipped_runs.tables_folder_problem(tmp_path / "nowhere")
    assert "no shipped tidy tables" in shipped_runs.tables_folder_problem(tmp_path)


# --- the next-part command against snakemake -n ----------------------------------------------------------


def write_shipped_tables(folder: Path, config: dict, runs_in: set[str]) -> None:
    """Tidy runs tables (the columns shipped_runs reads) of every experiment holding the runs in."""
    folder.mkdir(parents=True, exist_ok=True)
    for name in study_grid.experiment_names(config):
        rows = [
            {
                "experiment": name,
                "method": m.method,
                "seed": m.seed,
                "steps": m.steps,
                "tau": m.tau,
                "d": m.d,
                "env": m.env,
                "run_dir": m.run.dir,
            }
            for m in study_grid.experiment_cells(config, name, PRESETS, "smoke")
            if m.run.dir in runs_in
        ]
        if rows:
            pd.DataFrame(rows).to_csv(folder / f"{name}_runs.csv", index=False)


def study_cost(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "workflow/tools/study_cost.py", *args], cwd=REPO, capture_output=True, text=True, timeout=600
    )


@pytest.mark.slow
def test_next_part_plans_the_missing_groups_that_fit_and_snakemake_plans_the_same(tmp_path):
    config = smoke_config()
    groups = study_grid.study_groups(config, PRESETS, "smoke")
    # DDPG's runs shipped (no fixed-policy experiment takes its actors from them)
    shipped = {r.dir for g in groups if g.method == "ddpg" for r in g.runs}
    assert shipped
    tables = tmp_path / "shipped"
    write_shipped_tables(tables, config, shipped)
    part_config = tmp_path / "part.yaml"
    common = ["--scale", "smoke", "--tables-from", str(tables), "--next-part", "--cores", "2"]
    common += ["--steps-per-second", "1000", "--measurement-us", "30", "--part-config", str(part_config)]

    nothing = study_cost(*common, "--hours", "0.0001")
    assert nothing.returncode == 1 and "nothing is started" in nothing.stdout, nothing.stdout + nothing.stderr

    some = study_cost(*common, "--hours", "0.003", "--order", "td3-cdq,td3")
    assert some.returncode == 0, some.stdout + some.stderr
    planned = re.findall(r"core \d+  (train_\w+)", some.stdout)
    todo = {g.rule_name for g in study_grid.study_groups(config, PRESETS, "smoke", finished=shipped)}
    assert planned and set(planned) <= todo  # missing groups only: nothing shipped is retrained
    assert len(planned) < len(todo)  # the hours hold some of them
    assert not any(name.startswith("train_ddpg") for name in planned)
    first = re.search(r"^  (\S+)", some.stdout.split("the next part:")[1].split("\n", 1)[1], flags=re.M).group(1)
    assert first == "td3-cdq"  # the order asked for comes first

    command = re.search(r"1\. train it:\n   (.+)", some.stdout).group(1)
    words = command.split()
    assert words[0] == ".venv/bin/snakemake"
    workdir = tmp_path / "work"
    workdir.mkdir()
    dry = subprocess.run(
        snakemake_command(workdir, "-n", *words[1:]),
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert dry.returncode == 0, dry.stdout + dry.stderr
    stats = dry.stdout.split("Job stats:")[-1]
    dry_train = set(re.findall(r"^(train_\w+)\s+\d+$", stats, flags=re.M))
    assert dry_train == set(planned)

    written = yaml.safe_load(part_config.read_text())
    assert written["experiments"]  # the tables config of the runs in after the part


@pytest.mark.slow
def test_train_rules_start_in_the_order_named(tmp_path):
    """A part's command names its train rules in the order its plan placed them on the cores; on one core
    they start in that order (as a core frees, Snakemake starts the ready job of highest priority), not
    in the order Snakemake would pick among equals. Four 1,000-step groups of the smoke scale, named
    in an order that is neither their names' nor their definition's."""
    named = [
        "train_td3_tau0_1_d8_steps1000_seeds0",
        "train_ourddpg_tau1_d1_steps1000_seeds0",
        "train_td3_tau0_001_d1_steps1000_seeds0",
        "train_td3_tau0_01_d4_steps1000_seeds0",
    ]
    workdir = tmp_path / "work"
    workdir.mkdir()
    proc = subprocess.run(
        snakemake_command(workdir, *named, "--cores", "1", "--config", "scale=smoke"),
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=1800,
    )
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-4000:]
    started = re.findall(r"^localrule (train_\w+):$", out, flags=re.M)
    assert started == named, out[-4000:]
