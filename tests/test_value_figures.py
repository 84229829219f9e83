"""Value-estimate exhibits: figure scripts, grid aggregation and the findings table.

The figure scripts run on small synthetic tidy tables (as aggregate_runs.py writes them), with
diverged runs (huge and non-finite values); the grid and the findings table are checked against
numbers computed here by hand. One test trains a tiny run that diverges (--divergence-bound
1e-3) and feeds its folder through the aggregation, Figure 5 and the findings table.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from workflow_support import script, snakemake_command

import td3core.config
from td3workflow import plotting, valuestats

aggregate_runs = script("aggregate_runs")
delay_tau_grid = script("delay_tau_grid")
fig3_overestimation = script("fig3_overestimation")
fig4_target_fixed_policy = script("fig4_target_fixed_policy")
fig5_target_learned_policy = script("fig5_target_learned_policy")
value_findings = script("value_findings")

REPO = Path(__file__).resolve().parents[1]
KINDS = ["estimate_q1", "estimate_min", "estimate_q1_paired", "estimate_min_paired", "true_value", "true_value_episode"]
MEASURE = [1000, 2000, 3000, 4000]


def cell_rows(experiment, method, tau, d, seed, steps=4000, true=-10.0, bias=2.0, diverge_at=None, blowup=False):
    """values rows of one run: true value `true`, estimates true + bias (q1 a bit higher)."""
    rows = []
    steps_measured = [s for s in MEASURE if diverge_at is None or s < diverge_at]
    for step in steps_measured:
        tv = true + 0.1 * seed + step / 4000
        est = tv + bias
        vals = {
            "estimate_q1": est + 0.5,
            "estimate_min": est,
            "estimate_q1_paired": est + 0.5,
            "estimate_min_paired": est,
            "true_value": tv,
            "true_value_episode": tv / 5,
        }
        if blowup and step == steps_measured[-1]:  # the blow-up just before the run stopped
            vals.update(estimate_q1=float("inf"), estimate_min=1e9, estimate_q1_paired=1e9, estimate_min_paired=1e9)
        rows += [
            dict(
                experiment=experiment,
                method=method,
                run_method=method,
                tau=tau,
                d=d,
                steps=steps,
                seed=seed,
                step=step,
                kind=k,
                value=vals[k],
            )
            for k in KINDS
        ]
    return rows


def run_row(experiment, method, tau, d, seed, steps=4000, diverge_at=None):
    return {
        "experiment": experiment,
        "method": method,
        "run_method": method,
        "tau": tau,
        "d": d,
        "steps": steps,
        "seed": seed,
        "run_dir": f"results/runs/{method}/tau{tau}_d{d}/steps{steps}/seed{seed}",
        "diverged": diverge_at is not None,
        "diverged_step": diverge_at,
        "completed_steps": diverge_at or steps,
        # as aggregate_runs.py flattens run.json's config
        "config.clipped_double_q": td3core.config.resolve(method).clipped_double_q,
    }


def tables(experiment, cells):
    """cells: [(method, tau, d, seed, kwargs)] -> (values, runs) frames, via CSV as in the workflow."""
    values, runs = [], []
    for method, tau, d, seed, kw in cells:
        values += cell_rows(experiment, method, tau, d, seed, **kw)
        runs.append(run_row(experiment, method, tau, d, seed, diverge_at=kw.get("diverge_at")))
    return pd.DataFrame(values), pd.DataFrame(runs)


def roundtrip(df, path):
    df.to_csv(path, index=False)
    return pd.read_csv(path)


def assert_figure(tmp_path, name) -> list[dict]:
    """Both files written; returns what the figure draws, per axes (plotting.drawn)."""
    for ext in ("png", "pdf"):
        assert (tmp_path / f"{name}.{ext}").stat().st_size > 1000
    return plotting.read_drawn(str(tmp_path / f"{name}.png"))


# ----------------------------------------------------------------------------- figures


def test_fig3_with_a_diverged_single_critic_run(tmp_path):
    cells = [("td3", 0.005, 2, s, dict(bias=-1.0)) for s in range(3)]
    cells += [("ourddpg", 0.005, 1, s, dict(bias=3.0)) for s in range(2)]
    cells += [("ourddpg", 0.005, 1, 2, dict(bias=3.0, diverge_at=4000, blowup=True))]
    values, runs = tables("overestimation", cells)
    values, runs = roundtrip(values, tmp_path / "v.csv"), roundtrip(runs, tmp_path / "r.csv")
    fig3_overestimation.make_figure(values, runs, str(tmp_path / "f3.png"), str(tmp_path / "f3.pdf"))
    td3, ddpg, bias = assert_figure(tmp_path, "f3")
    assert (td3["title"], ddpg["title"]) == ("TD3", "OurDDPG")
    # Twin critics (TD3) show min(Q1, Q2) and Q1; the single critic Q; both the true value.
    assert td3["legend"][:3] == [
        "estimate: min(Q1, Q2) (CDQ target) (n=3 seeds)",
        "estimate: Q1 alone (n=3 seeds)",
        "true value (discounted MC return) (n=3 seeds)",
    ]
    assert ddpg["legend"][:2] == [
        "estimate: Q (single critic) (n=3 seeds)",
        "true value (discounted MC return) (n=3 seeds)",
    ]
    assert ddpg["legend"][-1].startswith("a run diverged here") and ddpg["legend"][-1].endswith("1 in all)")
    assert bias["legend"] == ["TD3: min(Q1, Q2) (n=3 seeds)", "TD3: Q1 alone (n=3 seeds)", "OurDDPG: Q (n=3 seeds)"]


def test_fig3_reads_twin_critics_from_the_runs_config_not_the_name(tmp_path):
    values, runs = tables("overestimation", [("td3", 0.005, 2, 0, {}), ("ourddpg", 0.005, 1, 0, {})])
    runs["config.clipped_double_q"] = [False, True]  # as if the presets were the other way round
    fig3_overestimation.make_figure(values, roundtrip(runs, tmp_path / "r.csv"), str(tmp_path / "f3.png"))
    td3, ddpg, _ = plotting.read_drawn(str(tmp_path / "f3.png"))
    assert td3["legend"][0] == "estimate: Q (single critic) (n=1 seeds)"
    assert ddpg["legend"][0] == "estimate: min(Q1, Q2) (CDQ target) (n=1 seeds)"
    with pytest.raises(ValueError, match=re.escape("'config.clipped_double_q'")):
        fig3_overestimation.make_figure(values, runs.drop(columns="config.clipped_double_q"), str(tmp_path / "x.png"))


def test_fig4_fixed_policy_per_tau(tmp_path):
    cells = [
        ("td3", tau, 2, s, dict(bias=b))
        for tau, b in [(1.0, 4.0), (0.1, 1.0), (0.01, 0.3), (0.005, 0.1)]
        for s in range(2)
    ]
    values, runs = tables("target_fixed_policy", cells)
    fig4_target_fixed_policy.make_figure(
        roundtrip(values, tmp_path / "v.csv"),
        roundtrip(runs, tmp_path / "r.csv"),
        str(tmp_path / "f4.png"),
        str(tmp_path / "f4.pdf"),
    )
    est, bias = assert_figure(tmp_path, "f4")
    taus = ["1", "0.1", "0.01", "0.005"]
    assert est["legend"] == [f"estimate, τ = {t} (n=2 seeds)" for t in taus] + [
        "true value of the fixed policy (n=2 seeds)"
    ]
    assert bias["legend"] == [f"τ = {t} (n=2 seeds)" for t in taus]


def test_fig5_marks_diverged_runs(tmp_path):
    cells = [
        ("ourddpg", 1.0, 1, 0, dict(bias=50.0, diverge_at=3000, blowup=True)),
        ("ourddpg", 1.0, 1, 1, dict(bias=5.0, diverge_at=1000)),  # diverged before any measurement
        ("ourddpg", 0.1, 1, 0, dict(bias=1.0)),
        ("ourddpg", 0.01, 1, 0, dict(bias=0.5)),
    ]
    values, runs = tables("target_learned_policy", cells)
    values, runs = roundtrip(values, tmp_path / "v.csv"), roundtrip(runs, tmp_path / "r.csv")
    assert not np.isfinite(values["value"]).all() and values["value"].abs().max() >= 1e9
    fig5_target_learned_policy.make_figure(values, runs, str(tmp_path / "f5.png"), str(tmp_path / "f5.pdf"))
    est, bias = assert_figure(tmp_path, "f5")
    assert est["legend"][0] == "estimate, τ = 1 (2 of 2 runs diverged) (n=1 seeds)"
    assert [t for t in est["legend"] if t.startswith("estimate")][1:] == [
        "estimate, τ = 0.1 (n=1 seeds)",
        "estimate, τ = 0.01 (n=1 seeds)",
    ]
    for ax in (est, bias):  # both runs of tau = 1 marked
        assert ax["legend"][-1].startswith("a run diverged here") and ax["legend"][-1].endswith("2 in all)")


# ----------------------------------------------------------------------------- grid


def grid_inputs():
    """2 x 2 grid, 2 seeds; cell (d=2, tau=0.01) seed 1 diverged at step 3000."""
    cells, evals = [], []
    for d in (1, 2):
        for tau in (0.005, 0.01):
            for seed in (0, 1):
                div = 3000 if (d, tau, seed) == (2, 0.01, 1) else None
                cells.append(("td3", tau, d, seed, dict(bias=d * 10 + tau * 100 + seed, diverge_at=div)))
                last = div or 10000
                for step in range(0, last + 1, 1000):
                    evals.append(
                        dict(
                            experiment="delay_tau_grid",
                            method="td3",
                            run_method="td3",
                            tau=tau,
                            d=d,
                            steps=10000,
                            seed=seed,
                            step=step,
                            mean_return=-(step / 1000) - d - seed,
                            std_return=0.0,
                        )
                    )
    values, runs = tables("delay_tau_grid", cells)
    return pd.DataFrame(evals), values, runs


def test_grid_picks_the_right_cells(tmp_path):
    ev, values, runs = grid_inputs()
    ev, values, runs = (roundtrip(df, tmp_path / f"{n}.csv") for df, n in ((ev, "e"), (values, "v"), (runs, "r")))
    g = valuestats.grid(ev, values, runs).set_index(["d", "tau"])
    assert len(g) == 4
    # (d=1, tau=0.005): both seeds end at 10000; last 10% = steps 9000, 10000.
    # seed 0: mean(-9-1, -10-1) = -10.5; seed 1: -11.5 -> -11.0. Error: bias = 10 + 0.5 + seed -> 11.0.
    c = g.loc[(1, 0.005)]
    assert c["final_return"] == pytest.approx(-11.0)
    assert c["final_error"] == pytest.approx(11.0)
    assert (c["n_seeds"], c["n_diverged"]) == (2, 0)
    # (d=2, tau=0.01): seed 0 as above, -(9+2) & -(10+2) -> -11.5; seed 1 stopped at 3000:
    # evaluations >= 2700 -> step 3000 only: -(3+2+1) = -6 -> mean -8.75.
    # Error: seed 0 bias 21, seed 1 bias 22 (its last measurement, at 2000) -> 21.5.
    c = g.loc[(2, 0.01)]
    assert c["final_return"] == pytest.approx((-11.5 - 6.0) / 2)
    assert c["final_error"] == pytest.approx(21.5)
    assert (c["n_seeds"], c["n_diverged"]) == (2, 1)
    assert c["return_steps"] == "9000-10000 (2 evals); 3000 (1 eval)"
    # The estimate is min(Q1, Q2) on the paired states: error = estimate - true value exactly.
    assert c["final_estimate"] - c["final_true_value"] == pytest.approx(c["final_error"])
    out = {k: str(tmp_path / f"grid.{k}") for k in ("png", "pdf", "csv", "md")}
    delay_tau_grid.make_outputs(ev, values, runs, out["png"], out["pdf"], out["csv"], out["md"])
    heat_maps = [ax for ax in assert_figure(tmp_path, "grid") if ax["images"]]
    assert [ax["title"].split(" (")[0].split(":")[0] for ax in heat_maps] == ["final return", "final estimation error"]
    assert len(pd.read_csv(out["csv"])) == 4 and "n_diverged" in Path(out["md"]).read_text()


# ----------------------------------------------------------------------------- findings


def test_findings_bias_is_estimate_minus_true_value(tmp_path):
    cells = [("td3", 0.005, 2, s, dict(bias=-0.5 + 0.2 * s)) for s in range(3)]
    cells += [("ourddpg", 0.005, 1, s, dict(bias=2.0 + s)) for s in range(2)]
    values, runs = tables("overestimation", cells)
    lp_values, lp_runs = tables(
        "target_learned_policy",
        [("ourddpg", 1.0, 1, 0, dict(bias=100.0, diverge_at=3000)), ("ourddpg", 0.01, 1, 0, dict(bias=1.0))],
    )
    t = value_findings.table([values, lp_values], [runs, lp_runs])
    for _, row in t.iterrows():
        raw = pd.concat([values, lp_values])
        raw = raw[
            (raw["experiment"] == row["experiment"])
            & (raw["method"] == row["method"])
            & np.isclose(raw["tau"], row["tau"])
        ]
        # Each seed's last measurement (diverged runs stop early), then the mean over seeds.
        last = raw[raw["step"] == raw.groupby("seed")["step"].transform("max")]
        est = last[last["kind"] == "estimate_min_paired"]["value"].mean()
        true = last[last["kind"] == "true_value"]["value"].mean()
        assert row["estimate"] == pytest.approx(est)
        assert row["true_value"] == pytest.approx(true)
        assert row["bias"] == pytest.approx(est - true)
    td3 = t[t["method"] == "td3"].iloc[0]
    assert td3["bias"] == pytest.approx(np.mean([-0.5, -0.3, -0.1]))
    assert td3["bias_q1"] == pytest.approx(td3["bias"] + 0.5)
    assert (td3["n_seeds"], td3["n_diverged"], td3["n_overestimating"]) == (3, 0, 0)
    fast = t[(t["experiment"] == "target_learned_policy") & (t["tau"] == 1.0)].iloc[0]
    assert (fast["n_diverged"], fast["step"]) == (1, 2000)
    value_findings.write(t, str(tmp_path / "f.csv"), str(tmp_path / "f.md"), "smoke")
    md = (tmp_path / "f.md").read_text()
    assert "Single critic overestimates (OurDDPG): holds" in md
    assert "Clipped double Q at or below the true value (TD3, min(Q1, Q2)): holds" in md
    assert "τ = 1 diverges with a learned policy: holds" in md
    assert "fixed policy converges for every τ: not measured" in md


def test_measurement_off_gives_empty_but_valid_exhibits(tmp_path):
    """values.csv with only its header (measure_every 0): figures drawn, tables say 'not measured'."""
    values, runs = tables("overestimation", [("td3", 0.005, 2, 0, {}), ("ourddpg", 0.005, 1, 0, {})])
    empty = values.iloc[0:0]
    fig3_overestimation.make_figure(empty, runs, str(tmp_path / "f3.png"), str(tmp_path / "f3.pdf"))
    assert [ax["lines"] for ax in assert_figure(tmp_path, "f3")] == [0, 0, 1]  # only the zero line
    t = value_findings.table([empty], [runs])
    assert list(t["n_measured"]) == [0, 0] and t["bias"].isna().all()
    value_findings.write(t, str(tmp_path / "f.csv"), str(tmp_path / "f.md"))
    assert "Single critic overestimates (OurDDPG): not measured" in (tmp_path / "f.md").read_text()
    ev, values, runs = grid_inputs()
    g = valuestats.grid(ev, values.iloc[0:0], runs)
    assert g["final_error"].isna().all() and g["final_return"].notna().all()


# ----------------------------------------------------------------------------- a real diverged run


def test_a_diverged_run_is_recorded_and_goes_through_figure_and_table(tmp_path, monkeypatch):
    """A tiny run with --divergence-bound 1e-3 diverges at its first check (step 1000 of 2000)."""
    monkeypatch.chdir(tmp_path)
    members = []
    for tau, bound in [(1.0, "1e-3"), (0.01, "1e6")]:
        run_dir = f"results/runs/ourddpg/tau{tau:g}_d1/steps2000/seed0"
        cmd = [
            sys.executable,
            "-m",
            "td3core",
            "train",
            "--method",
            "ourddpg",
            "--seed",
            "0",
            "--out",
            run_dir,
            "--total-steps",
            "2000",
            "--start-steps",
            "500",
            "--eval-every",
            "500",
            "--eval-episodes",
            "1",
            "--measure-every",
            "500",
            "--value-states",
            "100",
            "--true-value-rollouts",
            "5",
            "--true-value-horizon",
            "50",
            "--divergence-bound",
            bound,
            "--checkpoint-every",
            "0",
            "--hidden",
            "16,16",
            "--batch-size",
            "32",
            "--tau",
            str(tau),
            "--threads",
            "1",
        ]
        subprocess.run(cmd, check=True, capture_output=True)
        members.append(
            {
                "experiment": "target_learned_policy",
                "env": "Reacher-v5",
                "method": "ourddpg",
                "run_method": "ourddpg",
                "tau": tau,
                "d": 1,
                "steps": 2000,
                "seed": 0,
                "run_dir": run_dir,
            }
        )
    info = json.loads(Path(members[0]["run_dir"], "run.json").read_text())
    # A diverged run is a finished run: every declared output is there (the DAG goes on).
    for f in ("evaluations.csv", "values.csv", "run.json", "actor.pt", "critic.pt"):
        assert Path(members[0]["run_dir"], f).stat().st_size > 0, f
    assert info["diverged"] is True and info["diverged_step"] == 1000 and info["completed_steps"] == 1000
    tidy = aggregate_runs.aggregate(members)
    va, runs = tidy["values"], tidy["runs"]
    va, runs = roundtrip(va, tmp_path / "v.csv"), roundtrip(runs, tmp_path / "r.csv")
    fig5_target_learned_policy.make_figure(va, runs, str(tmp_path / "f5.png"), str(tmp_path / "f5.pdf"))
    est, _ = assert_figure(tmp_path, "f5")
    assert est["legend"][0] == "estimate, τ = 1 (1 of 1 runs diverged) (n=1 seeds)" and est["legend"][-1].endswith(
        "1 in all)"
    )
    t = value_findings.table([va], [runs]).set_index("tau")
    assert (t.loc[1.0, "n_diverged"], t.loc[0.01, "n_diverged"]) == (1, 0)
    assert t.loc[1.0, "step"] == 500 and t.loc[0.01, "step"] == 2000


# ----------------------------------------------------------------------------- the DAG

VALUE_TARGETS = [
    f"results/figures/{n}.{e}"
    for n in ("fig3_overestimation", "fig4_target_fixed_policy", "fig5_target_learned_policy", "delay_tau_grid")
    for e in ("png", "pdf")
]
VALUE_TARGETS += [f"results/tables/{n}.{e}" for n in ("delay_tau_grid", "value_findings") for e in ("csv", "md")]


@pytest.mark.parametrize("scale", ["smoke", "quick", "paper"])
def test_rule_all_builds_the_value_exhibits_and_fixed_policy_runs(tmp_path, scale):
    """At every scale, `rule all` asks for every value exhibit and trains each critic-only run once."""
    from td3workflow import study_config, study_grid

    cmd = snakemake_command(tmp_path, "-n", "--config", f"scale={scale}")
    out = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, check=True).stdout
    rule_all = out[out.rindex("rule all:") :]
    for target in VALUE_TARGETS:
        assert target in rule_all, target
    cfg = study_config.load_config(scale=scale)
    fixed = {r.dir for r in study_grid.study_runs(cfg, study_grid.load_presets(), kind="fixed_policy")}
    from td3core.config import parse_seeds

    # Critic-only runs train in groups: --seeds S --out DIR/seed{seed} --fixed-actor SRC/seed{seed}/actor.pt
    jobs = re.findall(r"python -m td3core train .*?--seeds (\S+) --out (\S+) .*?--fixed-actor (\S+)", out)
    planned = [
        (out.replace("{seed}", str(s)), actor.replace("{seed}", str(s)))
        for seeds, out, actor in jobs
        for s in parse_seeds(seeds)
    ]
    assert {d for d, _ in planned} == fixed and len(planned) == len(fixed)
    # Each critic-only run is trained towards the final actor of the same seed's learning-curve run.
    src = {m.seed: m.run.dir for m in study_grid.experiment_cells(cfg, "learning_curve", study_grid.load_presets())}
    for run_dir, actor in planned:
        assert actor == f"{src[int(run_dir.rsplit('seed', 1)[1])]}/actor.pt"


def test_a_fixed_policy_far_from_its_true_value_has_not_converged():
    """No run past the divergence bound, yet an estimate of -2.6e4 against a true value of -7.5 is
    not convergence (the verify scale's tau = 1 at 20k steps)."""
    rows = [
        dict(
            experiment="target_fixed_policy",
            method="td3",
            tau=tau,
            d=2,
            bias=bias,
            true_value=-7.5,
            n_diverged=0,
            n_seeds=2,
            n_measured=2,
            n_overestimating=0,
            estimate=-7.5 + bias,
            estimate_q1=-7.5 + bias,
            bias_q1=bias,
        )
        for tau, bias in ((0.005, 1.9), (0.1, -30.2), (1.0, -2.6e4))
    ]
    text = "\n".join(value_findings.verdicts(pd.DataFrame(rows)))
    assert "fixed policy converges for every τ (no divergence, |bias| ≤ |true value|, and settled" in text
    assert "does not hold at this scale (|bias| > |true value| at τ = 0.1, 1)" in text
    rows = [dict(r, bias=0.5) for r in rows]
    assert "of it on every seed): holds —" in "\n".join(value_findings.verdicts(pd.DataFrame(rows)))
    # Close to the true value but still moving over the last quarter of the run: not converged.
    settled = pd.DataFrame(
        [
            {"experiment": "target_fixed_policy", "method": "td3", "tau": t, "d": 2, "seed": s, "step": 40000}
            | {"from_step": 30000, "estimate": -20.0, "trend_change": c, "relative": abs(c) / 20.0}
            for t, c in ((0.005, 0.4), (0.1, -0.2), (1.0, 0.1), (0.01, -3.3))
            for s in (0, 1)
        ]
    )
    text = "\n".join(value_findings.verdicts(pd.DataFrame(rows), settled=settled))
    assert "does not hold at this scale (still moving at τ = 0.01)" in text
    assert "trend from step 30,000 to 40,000, per seed: τ=0.005: +0.4, +0.4" in text


def test_the_claims_are_read_on_the_experiments_their_exhibit_reads():
    """Each claim of the registry names an experiment the value_findings exhibit reads, and one name."""
    from td3workflow import claims, exhibits

    assert {c.experiment for c in claims.CLAIMS} <= set(exhibits.BY_NAME["value_findings"].experiments)
    assert [c.name for c in claims.CLAIMS] == list(claims.BY_NAME)
    empty = pd.DataFrame(columns=value_findings.COLUMNS)
    # Nothing measured: each claim but the paired one (silent without pairs) says so, by its name.
    assert value_findings.verdicts(empty) == [
        f"{c.name}: not measured." for c in claims.CLAIMS if c.say is not claims.paired_at_every_step
    ]


def test_a_claim_that_holds_at_the_last_measurement_only_says_so():
    """TD3 above its true value at 10k and 20k and below it at 30k: 'holds at step 30,000 only', with each
    step's bias; against OurDDPG paired by seed at every step."""
    by_step = pd.DataFrame(
        [
            {
                "method": m,
                "step": s,
                "bias": b,
                "bias_lo": b - 1,
                "bias_hi": b + 1,
                "n_measured": 10,
                "n_overestimating": n,
            }
            for m, s, b, n in (
                ("td3", 10000, 8.86, 10),
                ("td3", 20000, 2.6, 10),
                ("td3", 30000, -2.72, 0),
                ("ourddpg", 10000, 11.7, 10),
                ("ourddpg", 20000, 13.2, 10),
                ("ourddpg", 30000, 6.17, 10),
            )
        ]
    )
    empty = pd.DataFrame(columns=value_findings.COLUMNS)
    text = "\n".join(value_findings.verdicts(empty, by_step))
    assert "(TD3, min(Q1, Q2)): holds at step 30,000 only — 10,000: bias +8.86" in text
    assert "10/10 seeds above; 20,000: bias +2.6" in text
    assert "Single critic overestimates (OurDDPG): holds at every measured step" in text


def test_the_steps_table_names_every_interval_by_its_point():
    """value_findings_steps.csv: each method's bias by step and the paired difference below it, in the
    bias column, each with its bounds in bias_lo/bias_hi (no second pair of bound columns)."""
    by_step = pd.DataFrame(
        [{"method": "td3", "step": 10000, "bias": 2.0, "bias_lo": 1.0, "bias_hi": 3.0}]
        + [{"method": "ourddpg", "step": 10000, "bias": 5.0, "bias_lo": 4.0, "bias_hi": 7.0}]
    ).assign(n_measured=10, n_overestimating=10)
    paired = pd.DataFrame(
        [{"step": 10000, "n": 10, "diff": -3.0, "diff_lo": -4.5, "diff_hi": -1.5, "won": 9, "smaller_abs": 8}]
    ).assign(wilcoxon_p=0.01, holm_p=0.01, left_out="")
    t = value_findings.steps_table(by_step, paired)
    assert [c for c in t.columns if c.endswith(("_lo", "_hi"))] == ["bias_lo", "bias_hi"]
    row = t.set_index("method").loc["td3 - ourddpg (paired)"]
    assert (row["bias"], row["bias_lo"], row["bias_hi"], row["n_measured"]) == (-3.0, -4.5, -1.5, 10)
