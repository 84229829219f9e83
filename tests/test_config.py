"""config.yaml checked and prepared (study_config): each problem named by its key; seeds as a number,
a range or a list; budgets and each scale's defaults written once; an invalid config stops the
workflow before any job."""

from __future__ import annotations

import re

import pytest
import yaml
from workflow_support import REPO, snakemake

import td3core.config
from td3workflow import study_config, study_grid


def test_seeds_may_be_a_number_a_range_or_a_list(presets):
    """seeds: n is 0 .. n-1; '10-19' and [3, 1] are those seeds; a seed named twice is an error."""
    cfg = study_config.load_config(scale="horizon")
    for spec, want in ((3, [0, 1, 2]), ("10-12,15", [10, 11, 12, 15]), ([3, 1], [1, 3])):
        cfg["experiments"]["ablations"]["seeds"]["horizon"] = spec
        assert sorted({m.seed for m in study_grid.experiment_cells(cfg, "ablations", presets)}) == want
    with pytest.raises(td3core.config.ConfigError, match="names a seed twice"):
        study_grid.seed_list([1, 1])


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
        # a scale's pre-registered family: known methods, readable seeds, its file named
        (
            lambda c: c["scales"]["paper"]["plan"]["compare"].append("td3-xyz"),
            "scales.paper.plan.compare[4]: unknown method 'td3-xyz' (methods: td3,",
        ),
        (
            lambda c: c["scales"]["horizon"]["plan"].update(seeds="19-10"),
            "scales.horizon.plan.seeds: cannot read '19-10'",
        ),
        (lambda c: c["scales"]["paper"]["plan"].pop("file"), "scales.paper.plan: 'file' is a required property"),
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
        members = study_grid.experiment_cells(cfg, name, presets)
        assert {m.steps for m in members} == {3000}, name
    assert {m.seed for m in study_grid.experiment_cells(cfg, "ablations", presets)} == {0, 1, 2}
    # smoothing_noise's own seeds replace the budget's; learning_curve's locomotion scale is its own
    assert {m.seed for m in study_grid.experiment_cells(cfg, "smoothing_noise", presets)} == {0}
    assert cfg["experiments"]["learning_curve"]["steps"] == {**raw["budgets"]["table3"]["steps"], "locomotion": 125000}
    paper = cfg["scales"]["paper"]
    for field in study_config.PROTOCOL_FIELDS:
        if field not in raw["scales"]["paper"]:
            assert paper[field] == td3core.config.FIELDS[field].default, field
    assert paper["measurement"] == {f: td3core.config.FIELDS[f].default for f in study_config.MEASUREMENT_FIELDS}
    assert cfg["scales"]["verify"]["eval_every"] == raw["scales"]["verify"]["eval_every"] != paper["eval_every"]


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
