"""The Snakemake workflow: config validation, run de-duplication, the DAG, and the smoke scale end to end.

Workflow runs use `--directory` into a temporary folder, so the repository's results/ is never
touched. The slow tests train the whole smoke scale (a few minutes on 2 cores).
"""

from __future__ import annotations

import csv
import json
import os
import re
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
import exhibits  # noqa: E402
import study_config  # noqa: E402
import study_grid  # noqa: E402
import study_paths  # noqa: E402
import td3core.config  # noqa: E402

# Every exhibit's files (folder, file, caption stem), from the registry the workflow builds them from.
EXHIBIT_FILES = [f for ex in exhibits.EXHIBITS for f in ex.files()]


def wrong_python_first(workdir: Path) -> dict:
    """An environment whose PATH starts with a `python`/`python3` that fails loudly: every job
    of the workflow must use the interpreter running snakemake, never the first one on PATH."""
    fake = workdir.parent / f"{workdir.name}-wrong-python"
    fake.mkdir(parents=True, exist_ok=True)
    for name in ("python", "python3"):
        (fake / name).write_text("#!/bin/sh\necho 'a job ran the python3 first on PATH' >&2\nexit 97\n")
        (fake / name).chmod(0o755)
    return {**os.environ, "PATH": f"{fake}{os.pathsep}{os.environ.get('PATH', '')}"}


def snakemake(*args, workdir: Path, check=True, timeout=3600):
    cmd = [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "--directory", str(workdir), *args]
    proc = subprocess.run(
        cmd, cwd=REPO, capture_output=True, text=True, timeout=timeout, env=wrong_python_first(workdir)
    )
    out = proc.stdout + proc.stderr
    if check and proc.returncode != 0:
        raise AssertionError(f"{' '.join(cmd)} failed ({proc.returncode}):\n{out[-6000:]}")
    return proc.returncode, out


def planned_train_dirs(dry_run_output: str) -> list[str]:
    """The run folders of every `python -m td3core train --seeds S --out DIR/seed{seed}` a dry run
    would execute (printshellcmds): one group job trains several runs."""
    from td3core.config import parse_seeds

    jobs = re.findall(r"python -m td3core train .*?--seeds (\S+) --out (\S+)", dry_run_output)
    return [out.replace("{seed}", str(s)) for seeds, out in jobs for s in parse_seeds(seeds)]


def train_jobs(rules: dict) -> dict:
    """The training rules (one per group, train_<group>) among a dry run's planned rules."""
    return {r: n for r, n in rules.items() if r.startswith("train_")}


def planned_rules(dry_run_output: str) -> dict:
    """{rule: count} from the dry run's job-stats table."""
    table = dry_run_output.split("Job stats:")[-1]
    rows = re.findall(r"^(\w+)\s+(\d+)$", table, flags=re.M)
    return {r: int(n) for r, n in rows if r != "total"}


@pytest.fixture(scope="module")
def presets():
    return study_grid.load_presets()


# ----------------------------------------------------------------------------- study grid


def test_runs_are_named_by_parameters_and_deduplicated(presets):
    cfg = study_config.load_config(scale="paper")
    members = study_grid.experiment_members(cfg, "ablations", presets)
    by_method = {m.method: m.run for m in members if m.seed == 0}
    # td3-dp is td3 with d = 1; the others keep their own name.
    assert by_method["td3-dp"] == study_grid.Run("td3", 0.005, 1, 500000, 0)
    assert by_method["td3-dp"].dir == "results/runs/td3/tau0.005_d1/steps500000/seed0"
    assert by_method["td3-cdq"].method == "td3-cdq"
    # The policy-delay figure's d = 1 curve is the same run as the ablation's td3-dp.
    delay = {m.d: m.run for m in study_grid.experiment_members(cfg, "policy_delay", presets) if m.seed == 0}
    assert delay[1] == by_method["td3-dp"]
    # DDPG at its own default tau.
    ddpg = [m.run for m in study_grid.experiment_members(cfg, "ddpg_baseline", presets) if m.method == "ddpg"]
    assert ddpg[0].dir.startswith("results/runs/ddpg/tau0.001_d1/")
    # No two runs compute the same thing.
    runs = study_grid.study_runs(cfg, presets)
    resolved = [
        json.dumps(study_grid.resolve(presets, r.method, r.tau, r.d, r.steps, r.params), sort_keys=True) + str(r.seed)
        for r in runs
    ]
    assert len(set(resolved)) == len(runs)


def test_seeds_may_be_a_number_a_range_or_a_list(presets):
    """seeds: n is 0 .. n-1; '10-19' and [3, 1] are those seeds; a seed named twice is an error."""
    cfg = study_config.load_config(scale="horizon")
    for spec, want in ((3, [0, 1, 2]), ("10-12,15", [10, 11, 12, 15]), ([3, 1], [1, 3])):
        cfg["experiments"]["ablations"]["seeds"]["horizon"] = spec
        assert sorted({m.seed for m in study_grid.experiment_members(cfg, "ablations", presets)}) == want
    with pytest.raises(td3core.config.ConfigError, match="names a seed twice"):
        study_grid.seed_list([1, 1])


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
        (m.method, dict(m.axes)["batch_size"]): m.run for m in study_grid.experiment_members(cfg, "ablations", presets)
    }
    assert runs[("td3", 64)].dir == "results/runs/td3/tau0.005_d2_batch_size64/steps2000/seed1"
    assert runs[("td3", 64)].params == (("batch_size", 64),)
    assert runs[("td3", 256)] == study_grid.Run("td3", 0.005, 2, 2000, 1)  # the shared default run
    assert runs[("td3-dp", 64)].dir == "results/runs/td3/tau0.005_d1_batch_size64/steps2000/seed1"
    ddpg = {m.method: m.run for m in study_grid.experiment_members(cfg, "ddpg_baseline", presets) if m.seed == 0}
    assert ddpg["td3"] == study_grid.Run("td3-cdq", 0.005, 2, 2000, 0)
    assert ddpg["ddpg"] == study_grid.Run("ddpg", 0.001, 1, 2000, 0)  # DDPG has one critic already
    # The grid's column labels every row of the experiment's tables; other experiments keep theirs.
    rows = [m.row() for m in study_grid.experiment_members(cfg, "ablations", presets)]
    assert list(rows[0])[-2:] == ["batch_size", "run_dir"] and {r["batch_size"] for r in rows} == {64, 256}
    assert "batch_size" not in study_grid.experiment_members(cfg, "learning_curve", presets)[0].row()
    path = tmp_path / "grid.yaml"
    path.write_text(yaml.safe_dump(cfg))
    _, out = snakemake("-n", "--configfile", str(path), "--config", "scale=smoke", workdir=tmp_path / "wd")
    cmd = re.search(r"python -m td3core train [^\n]*--out results/runs/td3/tau0.005_d2_batch_size64/[^\n]*", out)
    assert cmd and "--batch-size 64 " in cmd.group(0)
    assert out.count("--batch-size") == 4  # td3, td3-cdq, td3-dp (td3 at d = 1), td3-tps at 64
    assert "--clipped-double-q" not in out


def test_every_method_of_the_registry_has_a_colour_and_labels():
    import plotting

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


@pytest.mark.parametrize(
    "mutate, needle",
    [
        (lambda c: c.update(colour="red"), "colour"),
        (lambda c: c["experiments"]["ablations"].update(seed=3), "experiments.ablations.seed"),
        (lambda c: c["budgets"]["table3"]["seeds"].update(paper="ten"), "budgets.table3.seeds.paper"),
        (
            lambda c: c["experiments"]["ddpg_baseline"].update(seeds={"paper": "ten"}),
            "experiments.ddpg_baseline.seeds.paper",
        ),
        (
            lambda c: c["experiments"]["ablations"].update(budget="table4"),
            "experiments.ablations.budget: unknown budget 'table4' (budgets: table3)",
        ),
        (
            lambda c: c["experiments"]["ablations"]["methods"].append("td4"),
            "experiments.ablations.methods[4]: unknown method 'td4' (methods: td3, td3-cdq,",
        ),
        (lambda c: c["scales"]["quick"].update(eval_every=1.5), "scales.quick.eval_every"),
        (lambda c: c["experiments"]["policy_delay"].update(tau=[2]), "experiments.policy_delay.tau[0]"),
        (lambda c: c.update(scale="huge"), "scale"),
        # options that would be accepted and then ignored, or fail late
        (
            lambda c: c["experiments"]["ablations"].update(actor_from="learning_curve"),
            "experiments.ablations.actor_from: only for kind: fixed_policy",
        ),
        (
            lambda c: c["experiments"]["ablations"]["seeds"].update(horizon="19-10"),
            "experiments.ablations.seeds.horizon: cannot read '19-10'",
        ),
        (
            lambda c: c["experiments"]["target_fixed_policy"]["seeds"].update(smoke=5),
            "experiments.target_fixed_policy.seeds.smoke: actor_from 'learning_curve' has no seed 2-4 at that scale",
        ),
        # the locomotion scale: optional per experiment, but seeds, steps and envs must agree
        (
            lambda c: c["experiments"]["overestimation"]["steps"].pop("locomotion"),
            "experiments.overestimation.steps.locomotion: missing (seeds names the scale 'locomotion')",
        ),
        (
            lambda c: c["experiments"]["ablations"].update(envs={"locomotion": ["Hopper-v5"]}),
            "experiments.ablations.envs.locomotion: the experiment does not run at 'locomotion' (no seeds)",
        ),
        (
            lambda c: c["experiments"]["overestimation"]["envs"].update(locomotion=["Hoper-v5"]),
            "experiments.overestimation.envs.locomotion[0]: unknown task 'Hoper-v5'",
        ),
        (
            lambda c: c["experiments"]["learning_curve"]["seeds"].pop("locomotion"),
            "experiments.target_fixed_policy.seeds.locomotion: actor_from 'learning_curve' does not run at "
            "'locomotion'",
        ),
        (
            lambda c: c["experiments"]["target_fixed_policy"]["envs"].update(locomotion=["HalfCheetah-v5"]),
            "experiments.target_fixed_policy.envs: 'HalfCheetah-v5' is not a task of actor_from 'learning_curve' at "
            "scale 'locomotion'",
        ),
        # when to measure: per experiment, at scales it runs at, within its runs
        (
            lambda c: c["scales"]["verify"]["measurement"].update(measure_every=10000),
            "scales.verify.measurement.measure_every: unknown key 'measure_every' (allowed here: true_value_horizon, "
            "true_value_rollouts, value_states) (when to measure is per experiment",
        ),
        (
            lambda c: c["experiments"]["ablations"].update(measure_every={"locomotion": 5000}),
            "experiments.ablations.measure_every.locomotion: the experiment does not run at 'locomotion'",
        ),
        (
            lambda c: c["experiments"]["overestimation"]["measure_every"].update(smoke=5000),
            "experiments.overestimation.measure_every.smoke: 5000 is more than the 2000 steps of its runs",
        ),
        (
            lambda c: c["experiments"]["overestimation"]["measure_every"].update(quick=0),
            "experiments.overestimation.measure_every.quick: 0 is less than the minimum of 1",
        ),
        # a grid sweeps TD3Config fields, with values of their type, and not those with a key of their own
        (
            lambda c: c["experiments"]["ablations"].update(grid={"batch_sz": [64]}),
            "experiments.ablations.grid.batch_sz: unknown hyper-parameter 'batch_sz' (TD3Config fields: actor_lr,",
        ),
        (
            lambda c: c["experiments"]["ablations"].update(grid={"batch_size": [64, 100.5]}),
            "experiments.ablations.grid.batch_size[1]: batch_size: cannot read 100.5 as int",
        ),
        (
            lambda c: c["experiments"]["ablations"].update(grid={"policy_noise": []}),
            "experiments.ablations.grid.policy_noise: [] should be non-empty",
        ),
        (
            lambda c: c["experiments"]["ablations"].update(grid={"tau": [0.1]}),
            "experiments.ablations.grid.tau: tau has its own key (experiments.ablations.tau)",
        ),
        (
            lambda c: c["experiments"]["ablations"].update(grid={"eval_every": [100]}),
            "experiments.ablations.grid.eval_every: eval_every is a setting of every run at a scale",
        ),
    ],
)
def test_check_config_names_the_key(mutate, needle):
    cfg = yaml.safe_load((REPO / "config.yaml").read_text())
    mutate(cfg)
    with pytest.raises(study_config.ConfigError, match=re.escape(needle)):
        study_config.check_config(cfg)


def test_a_budget_is_written_once_and_each_scale_default_once(presets, tmp_path):
    """Experiments that name a budget take its seeds and steps (their own scales added on top), and a
    scale's protocol settings that config.yaml leaves out are TD3Config's defaults."""
    raw = yaml.safe_load((REPO / "config.yaml").read_text())
    assert "eval_every" not in raw["scales"]["paper"] and "measurement" not in raw["scales"]["paper"]
    raw["budgets"]["table3"]["steps"]["smoke"] = 3000
    raw["budgets"]["table3"]["seeds"]["smoke"] = 3
    path = tmp_path / "config.yaml"
    path.write_text(yaml.safe_dump(raw))
    cfg = study_config.load_config(path, scale="smoke")
    sharing = [n for n, e in raw["experiments"].items() if e.get("budget") == "table3"]
    assert {"ablations", "returns_table", "overestimation", "smoothing_noise"} <= set(sharing)
    for name in sharing:
        members = study_grid.experiment_members(cfg, name, presets)
        assert {m.steps for m in members} == {3000}, name
    assert {m.seed for m in study_grid.experiment_members(cfg, "ablations", presets)} == {0, 1, 2}
    # smoothing_noise's own seeds replace the budget's; learning_curve's locomotion scale is its own
    assert {m.seed for m in study_grid.experiment_members(cfg, "smoothing_noise", presets)} == {0}
    assert cfg["experiments"]["learning_curve"]["steps"] == {**raw["budgets"]["table3"]["steps"], "locomotion": 125000}
    paper = cfg["scales"]["paper"]
    for field in study_config.PROTOCOL_FIELDS:
        if field not in raw["scales"]["paper"]:
            assert paper[field] == td3core.config.FIELDS[field].default, field
    assert paper["measurement"] == {f: td3core.config.FIELDS[f].default for f in study_config.MEASUREMENT_FIELDS}
    assert cfg["scales"]["verify"]["eval_every"] == raw["scales"]["verify"]["eval_every"] != paper["eval_every"]


def test_cost_command(presets):
    cfg = study_config.load_config(scale="paper")
    n = len(study_grid.study_runs(cfg, presets)) + len(study_grid.study_runs(cfg, presets, kind="fixed_policy"))
    out = subprocess.run(
        [sys.executable, "workflow/tools/study_cost.py", "--scale", "paper", "--results", "/nonexistent"],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert f"scale paper: {n} runs after de-duplication" in out
    assert "core-hours" in out and "default" in out


def test_the_scales_tables_state_the_runs_the_config_expands_to(presets):
    """README's and docs/workflow.md's tables of scales: each scale's run count is the cost model's."""
    import cost

    for doc in ("README.md", "docs/workflow.md"):  # | `scale` | what | runs | ...
        rows = re.findall(r"^\| `(\w+)`(?: \(default\))? \|(.*)$", (REPO / doc).read_text(), flags=re.M)
        stated = {name: int(cells.split("|")[1]) for name, cells in rows if name in study_config.SCALES}
        assert len(stated) >= 6, (doc, stated)
        for scale, n in stated.items():
            runs = cost.cost(study_config.load_config(scale=scale), presets, scale)["runs"]
            assert n == runs, f"{doc}: scale {scale} has {runs} runs, the table says {n}"


def test_the_docs_list_every_exhibit_of_the_registry():
    """docs/workflow.md's table of exhibits names exactly the registry's, and the README's table of what
    it reproduces names each exhibit (by a file of its, or its name)."""
    text = (REPO / "docs" / "workflow.md").read_text()
    table = text.split("## The exhibits", 1)[1].split("\n\n", 2)[1]
    listed = {n for line in table.splitlines()[2:] for n in re.findall(r"`(\w+)`", line.split("|")[1])}
    assert listed == {ex.name for ex in exhibits.EXHIBITS}
    readme = (REPO / "README.md").read_text().split("## What it reproduces", 1)[1].split("\n## ", 1)[0]
    assert [ex.name for ex in exhibits.EXHIBITS if ex.name not in readme] == []


DURATION = re.compile(r"about (\d[\d.,]*) ?(core-hours|hours|h|min)\b")
SCALE_NAMED = re.compile(
    r"\b(" + "|".join(study_config.SCALES) + r") scale\b|`(" + "|".join(study_config.SCALES) + ")`"
)


def _durations(text: str) -> dict[tuple[str, str], set[str]]:
    """{(scale, unit): values}: the 'about N h' a sentence states where it names one scale alone."""
    found: dict[tuple[str, str], set[str]] = {}
    for sentence in re.split(r"(?<=[.!?])\s+", " ".join(text.split())):
        scales = {a or b for a, b in SCALE_NAMED.findall(sentence)}
        if len(scales) == 1:
            for value, unit in DURATION.findall(sentence):
                unit = {"hours": "h"}.get(unit, unit)
                found.setdefault((next(iter(scales)), unit), set()).add(value)
    return found


def test_a_scales_duration_is_stated_in_one_place():
    """docs/workflow.md states what a scale costs; the README, config.yaml and the other docs may quote
    it, not state it otherwise."""
    source = _durations((REPO / "docs" / "workflow.md").read_text())
    assert source[("paper", "core-hours")] and source[("quick", "h")], source  # the cost model's own examples
    others = [REPO / "README.md", REPO / "config.yaml", *sorted((REPO / "docs").glob("*.md"))]
    for doc in others:
        if doc.name == "workflow.md":
            continue
        for key, values in _durations(doc.read_text()).items():
            assert values <= source.get(key, set()), (
                f"{doc.relative_to(REPO)}: {key} {values}, workflow.md {source.get(key)}"
            )
    assert _durations("The `quick` scale is about 2 h here.") == {("quick", "h"): {"2"}}  # the reader itself


def test_cost_counts_learning_steps_not_the_start_steps(presets, tmp_path):
    """The start steps (no update) are free: locomotion's 25,000 per run are a quarter of a 100k run."""
    import cost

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


def test_finished_runs_lacking_measurements_are_named_not_retrained(presets, tmp_path, monkeypatch):
    """A finished run measured at its last step alone, then an experiment that reads it every 500
    steps: the workflow names the run and the steps it lacks; a diverged run owes nothing after it stopped."""
    import cost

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
    text = cost.announcement(cfg, presets, 2)
    assert "WARNING: 1 finished run(s) lack value measurements" in text
    assert f"{cdq.dir} (steps 500, 1000, 1500)" in text and "not retrained" in text


def test_the_start_up_message_costs_the_groups_this_invocation_runs(presets, tmp_path, monkeypatch):
    """Naming one figure plans a few groups: the message counts their runs, beside the scale's."""
    import cost

    monkeypatch.chdir(tmp_path)
    cfg = study_config.load_config(scale="smoke")
    groups = study_grid.study_groups(cfg, presets)
    whole = cost.announcement(cfg, presets, 2)
    n = sum(len(g.runs) for g in groups)
    assert f"{n} training runs in {len(groups)} groups" in whole and f"0 finished, {n} to train: about" in whole
    cdq = [g for g in groups if g.method == "td3-cdq"]
    some = cost.announcement(cfg, presets, 2, planned={g.rule_name for g in cdq} | {"fig8_ablations"})
    k = sum(len(g.runs) for g in cdq)
    assert f"{n} training runs in {len(groups)} groups" in some
    assert f"0 finished, {k} to train for this invocation's targets ({len(cdq)} group(s)): about" in some
    assert cost.announcement(cfg, presets, 2, planned={g.rule_name for g in groups}) == whole


def test_cost_counts_each_runs_measurements_at_their_measured_cost(presets, tmp_path):
    """Measurements are counted per run at its schedule (the last step's twice: the smoothed-policy
    rollouts), in simulator copy-steps, at the seconds per copy-step finished runs measured."""
    import cost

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
    assert cost.measurement_rate(tmp_path, True) == (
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
    assert cost.measurement_rate(tmp_path, True) == (5.0 / 250_000, "measured in 1 finished run(s)")
    # Training throughput counts a member's share of the process less its measurements.
    assert cost.measured_throughput(tmp_path) == (1000 / (15.0 - 5.0), 1)


# ----------------------------------------------------------------------------- aggregation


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
    import aggregate_runs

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


# ----------------------------------------------------------------------------- the DAG


def test_the_registry_owns_every_caption_and_exhibit_script():
    """Adding an exhibit is one registry entry: a caption or a script that no entry names is an exhibit
    the workflow would never build or show; every name follows the one naming rule."""
    captions = {caption for _, _, caption in EXHIBIT_FILES if caption}
    assert captions == {p.stem for p in (REPO / "workflow" / "report").glob("*.rst")} - {"workflow"}
    scripts = {ex.script_path() for ex in exhibits.EXHIBITS if not ex.from_actors}
    assert all(p.exists() for p in scripts)
    folder = REPO / "workflow" / "scripts"
    assert scripts == set(folder.glob("*.py")) - {folder / "aggregate_runs.py", folder / "lib_path.py"}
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


def test_lint_reports_nothing(tmp_path):
    code, out = snakemake("--lint", workdir=tmp_path, check=False)
    assert code == 0, out
    assert "Lints for" not in out, out


def test_paper_dry_run_schedules_each_run_once(tmp_path, presets):
    cfg = study_config.load_config(scale="paper")
    train = {r.dir for r in study_grid.study_runs(cfg, presets)}
    # The critic-only runs of the fixed-policy figure (Figure 4) train as groups of their own.
    fixed = {r.dir for r in study_grid.study_runs(cfg, presets, kind="fixed_policy")}
    _, out = snakemake("-n", "--config", "scale=paper", workdir=tmp_path)
    assert "td3-reacher: the study" not in out  # the cost is said before real runs only
    dirs = planned_train_dirs(out)
    assert len(dirs) == len(set(dirs)), "a run is scheduled twice"
    assert set(dirs) == train | fixed
    # One job per group: the seeds of one configuration together (10 at the paper scale).
    groups = study_grid.study_groups(cfg, presets)
    assert train_jobs(planned_rules(out)) == {g.rule_name: 1 for g in groups}
    assert len(groups) < len(dirs) and {len(g.runs) for g in groups} <= {3, 10}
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


# The ablations' tidy tables, one per kind (tables_from reads these; index 2 is the runs table).
ABLATION_TABLES = [f"results/tables/ablations_{k}.csv" for k in ("evaluations", "values", "runs", "final")]
HORIZON = ["td3/tau0.005_d2", "td3/tau0.005_d1", "td3-cdq/tau0.005_d2", "td3-tps/tau0.005_d2"]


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
    assert study_grid.experiment_members(cfg, "ablations", presets) == []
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


def dry_run_jobs(out: str) -> dict:
    """{output file of a job: its shell command or rule} from a dry run with printshellcmds."""
    jobs = {}
    for block in out.split("\n\n"):
        outputs = re.search(r"^\s+output: (.+)$", block, flags=re.M)
        command = re.search(r"^Shell command: (python -m td3core .+)$", block, flags=re.M)
        rule = re.search(r"^(?:local)?rule (\w+):", block, flags=re.M)
        if outputs and rule:
            for f in outputs.group(1).split(", "):
                jobs[f.removesuffix(" (update)")] = command.group(1) if command else rule.group(1)
    return jobs


def test_a_task_added_to_experiments_adds_its_runs_and_exhibits_and_changes_nothing_of_reacher(tmp_path):
    """envs: [Reacher-v5] (the default) plans exactly the jobs it planned before tasks were a dimension;
    adding Hopper-v5 and Walker2d-v5 adds their runs and exhibits under their own folders."""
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


@pytest.mark.slow
def test_a_hopper_experiment_runs_end_to_end_with_its_own_title_and_curves(tmp_path):
    import plotting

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
    assert published == ["TD3 authors TD3 Hopper-v1 (published)"]  # its own task's curve; Reacher's stay off
    ev = pd.read_csv(wd / "results/tables/Hopper-v5/learning_curve_evaluations.csv")
    assert set(ev["env"]) == {"Hopper-v5"} and ev["seed"].nunique() == 2
    assert not (wd / "results/runs/td3").exists()  # nothing of Reacher was asked for, nothing trained


@pytest.mark.parametrize(
    "bad, needle",
    [
        ({"colour": "red"}, "colour"),
        ({"experiments": {"ablations": {"seeds": {"paper": "ten"}}}}, "experiments.ablations.seeds.paper"),
        ({"experiments": {"ablations": {"methods": ["td3", "td4"]}}}, "unknown method 'td4'"),
        (
            {"experiments": {"ablations": {"envs": ["Hoper-v5"]}}},
            "experiments.ablations.envs[0]: unknown task 'Hoper-v5'",
        ),
    ],
)
def test_invalid_config_stops_before_any_job(tmp_path, bad, needle):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(bad))
    code, out = snakemake("--cores", "1", "--configfile", str(path), workdir=tmp_path / "wd", check=False)
    assert code != 0
    assert needle in out, out
    assert "rule train_" not in out and not (tmp_path / "wd" / "results").exists()


# ----------------------------------------------------------------------------- smoke, end to end


def smoke_config(workdir: Path) -> list[str]:
    """--configfile with config.yaml as it was when the smoke run started (then scale=smoke), so
    that an edit of config.yaml while the tests run does not look like a parameter change."""
    return ["--configfile", str(workdir / "config.snapshot.yaml"), "--config", "scale=smoke"]


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    """The whole smoke scale, run once for the tests below."""
    workdir = tmp_path_factory.mktemp("smoke")
    (workdir / "config.snapshot.yaml").write_text((REPO / "config.yaml").read_text())
    t0 = time.time()
    _, out = snakemake("--cores", "2", *smoke_config(workdir), workdir=workdir)
    print(f"smoke scale end to end: {time.time() - t0:.0f} s")
    (workdir / "snakemake.out").write_text(out)
    return workdir


def smoke_study(workdir: Path) -> dict:
    return study_config.load_config(workdir / "config.snapshot.yaml", scale="smoke")


@pytest.mark.slow
def test_smoke_produces_every_figure_and_table(smoke):
    assert len(EXHIBIT_FILES) >= 30  # the study's 17 exhibits, not an empty registry
    for folder, name, _ in EXHIBIT_FILES:
        assert (smoke / "results" / folder / name).stat().st_size > 0, name
    t1 = pd.read_csv(smoke / "results/tables/table1_hyperparameters.csv")
    assert set(t1.columns) >= set(study_grid.METHOD_ORDER)


@pytest.mark.slow
def test_smoke_figures_draw_each_experiments_series(smoke):
    """What the figures draw (plotting.drawn, stored in each PNG): one band per method, with its seeds."""
    import plotting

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
        assert all("(published)" in label for label in ax["legend"][len(ours) :]), name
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


@pytest.mark.slow
def test_smoke_table3_matches_the_run_outputs(smoke, presets):
    """Recompute Table 3 from the run folders, independently of the workflow's scripts."""
    cfg = smoke_study(smoke)
    table = pd.read_csv(smoke / "results/tables/table3_returns.csv").set_index("method")
    members = study_grid.experiment_members(cfg, "returns_table", presets)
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


@pytest.mark.slow
def test_smoke_second_invocation_has_nothing_to_do(smoke):
    _, out = snakemake("-n", *smoke_config(smoke), workdir=smoke)
    assert "Nothing to be done" in out, out


@pytest.mark.slow
def test_deleting_one_run_retrains_that_run_alone(smoke, presets):
    """One run's files deleted: its group's job and the run's dependants are planned; when they run,
    only that run trains (its group's job skips the finished member: its files keep their bytes;
    snakemake touches a finished job's outputs, so their times change), no other group's file is
    touched, and the run gets its numbers back."""
    cfg = smoke_study(smoke)
    group = next(g for g in study_grid.study_groups(cfg, presets) if g.runs[0].method == "td3-cdq")
    run, companion = group.runs[1], group.runs[0]
    original = (smoke / run.dir / "evaluations.csv").read_bytes()
    files = [p for p in (smoke / "results/runs").rglob("*") if p.is_file() and run.dir not in str(p)]
    others = {p: p.stat().st_mtime_ns for p in files if group.dir not in str(p)}
    kept = {p: p.read_bytes() for p in files if companion.dir in str(p)}
    assert others and kept
    for f in study_paths.RUN_FILES:
        (smoke / run.dir / f).unlink()
    _, out = snakemake("-n", *smoke_config(smoke), workdir=smoke)
    rules = planned_rules(out)
    assert train_jobs(rules) == {group.rule_name: 1}, out
    # td3-cdq is in the ablations (Figure 8, PoI against steps) and the returns table (and its value
    # error exhibit), nowhere else. Snakemake sees every output of the group's job as updated, so each
    # member's final evaluation runs again: deterministic, its companion's comes back byte for byte.
    assert {r: n for r, n in rules.items() if not r.startswith("train_")} == {
        "final_evaluation": len(group.runs),
        "aggregate": 2,
        "fig8_ablations": 1,
        "poi_steps": 1,
        "table3_returns": 1,
        "table3_extended": 1,
        "paired_comparisons": 1,
        "reference_comparison": 1,
        "table1_hyperparameters": 1,
        "table2_architecture": 1,
        "value_error_methods": 1,
        "all": 1,
    }, out
    _, out = snakemake("--cores", "2", *smoke_config(smoke), workdir=smoke)
    # The start-up message costs what this invocation trains, not the scale.
    assert "finished, 1 to train for this invocation's targets (1 group(s)): about" in out
    from td3core.runtime import cpu_kind  # torch: only where a test needs it

    assert (smoke / run.dir / "evaluations.csv").read_bytes() == original, f"retrained alone on {cpu_kind()}"
    assert json.loads((smoke / run.dir / "run.json").read_text())["group"]["seeds"] == [run.seed]
    assert {p: p.stat().st_mtime_ns for p in others} == others
    assert {p: p.read_bytes() for p in kept} == kept
    assert (
        "seeds 0: finished runs of this configuration found; not retrained"
        in (smoke / "results/logs/train" / f"{group.id}.log").read_text()
    )
    _, out = snakemake("-n", *smoke_config(smoke), workdir=smoke)
    assert "Nothing to be done" in out


@pytest.mark.slow
def test_changing_plot_code_reruns_only_plots(smoke):
    """Editing the shared plotting module reruns the figures, no training or aggregation.

    (A mere touch is not a change: snakemake compares the checksums of small inputs.)
    """
    plotting = REPO / "workflow" / "lib" / "plotting.py"
    original, st = plotting.read_bytes(), plotting.stat()
    try:
        plotting.write_bytes(original + b"\n# a change to the plotting code\n")
        _, out = snakemake("-n", *smoke_config(smoke), workdir=smoke)
        rules = planned_rules(out)
        assert not train_jobs(rules) and "aggregate" not in rules, out
        assert {"fig7_learning_curve", "fig8_ablations", "fig9_ddpg", "fig6_policy_delay"} <= set(rules), out
    finally:
        plotting.write_bytes(original)
        os.utime(plotting, ns=(st.st_atime_ns, st.st_mtime_ns))


@pytest.mark.slow
def test_killed_run_resumes_from_its_checkpoint(tmp_path, presets):
    """Kill the workflow in the middle of a run; the rerun continues from the checkpoint."""
    cfg = study_config.load_config(scale="smoke")
    run = next(m.run for m in study_grid.experiment_members(cfg, "learning_curve", presets))
    group = next(g for g in study_grid.study_groups(cfg, presets) if run in g.runs)
    target = f"{run.dir}/run.json"
    cmd = [
        sys.executable,
        "-m",
        "snakemake",
        "-s",
        str(REPO / "Snakefile"),
        "--directory",
        str(tmp_path),
        target,
        "--cores",
        "1",
        "--config",
        "scale=smoke",
    ]  # targets before --config (nargs=*)
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    checkpoint = tmp_path / group.dir / f"checkpoint-seeds{td3core.config.seed_spec(group.seeds)}.pt"
    deadline = time.time() + 600
    while not checkpoint.exists() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.2)
    if proc.poll() is not None:
        pytest.skip("the run finished before it could be interrupted")
    assert checkpoint.exists()
    os.killpg(proc.pid, signal.SIGKILL)  # snakemake and its training job, as a crash would
    proc.wait()
    assert checkpoint.exists()
    snakemake("--unlock", workdir=tmp_path)  # a killed snakemake leaves its lock
    snakemake(target, "--cores", "1", "--config", "scale=smoke", workdir=tmp_path)
    info = json.loads((tmp_path / target).read_text())
    assert info["resumed_from"] is not None and info["completed_steps"] == run.steps


@pytest.mark.slow
def test_report_has_every_exhibit(smoke):
    snakemake("--report", "report.html", *smoke_config(smoke), workdir=smoke)
    html = (smoke / "report.html").read_text()
    shown = [name for _, name, caption in EXHIBIT_FILES if caption]
    assert len(shown) >= 20
    for name in shown:
        assert name in html, name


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
    assert code != 0 and f"tables_from={tmp_path / 'nope'}: no shipped tidy tables" in out
    assert "rule train_" not in out
