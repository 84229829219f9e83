"""Known-answer tests for studystats and comparison_tables on synthetic curves."""

import numpy as np
import pandas as pd
import pytest
from scipy import stats
from workflow_support import tool

from td3workflow import comparison_tables, final_scores, studystats, table_text


def curves_from(matrix, steps=None):
    """Tidy curves from a seeds x evaluations matrix."""
    matrix = np.asarray(matrix, dtype=float)
    steps = np.arange(matrix.shape[1]) * 5000 if steps is None else np.asarray(steps)
    return pd.DataFrame(
        [(s, int(steps[j]), matrix[s, j]) for s in range(matrix.shape[0]) for j in range(matrix.shape[1])],
        columns=["seed", "step", "mean_return"],
    )


# --------------------------------------------------------------------- max average return


def test_max_average_return_picks_best_mean_step_and_population_std():
    # Seed means per step: -10, -4, -6. Step 5000 wins; a single seed's higher peak at
    # 10000 (-1) must not decide it.
    m = [[-10, -3, -1], [-10, -5, -11]]
    r = studystats.max_average_return(curves_from(m))
    assert r.step == 5000
    assert r.mean == pytest.approx(-4.0)
    assert r.std == pytest.approx(1.0)  # population std of (-3, -5); ddof=1 would be 1.414
    assert r.n_seeds == 2


def test_max_average_return_ignores_steps_not_reached_by_every_seed():
    full = curves_from([[-9, -8, -7], [-9, -8, -7]])
    # seed 2 stopped after step 5000 yet has a great value at 10000 for the others to use
    extra = pd.DataFrame({"seed": [2, 2], "step": [0, 5000], "mean_return": [-9, -8]})
    c = pd.concat([full, extra], ignore_index=True)
    c.loc[(c.seed == 0) & (c.step == 10000), "mean_return"] = 0.0
    r = studystats.max_average_return(c)
    assert r.step == 5000
    assert r.n_seeds == 3


def test_the_mean_at_a_step_needs_every_seed_there():
    c = curves_from([[-10, -3, -1], [-10, -5, -11]])
    assert studystats.mean_at_step(c, 10000) == studystats.StepMean(10000, -6.0, 5.0, 2)
    assert studystats.mean_at_step(c, 15000) is None  # no seed reached it
    c.loc[(c.seed == 1) & (c.step == 10000), "mean_return"] = np.nan  # seed 1 has none there
    assert studystats.mean_at_step(c, 10000) is None


def test_max_average_return_rejects_duplicates():
    c = curves_from([[1, 2]])
    with pytest.raises(ValueError, match="duplicate"):
        studystats.max_average_return(pd.concat([c, c]))


def test_final_score_of_each_kind():
    """Last k evaluations: each seed's own last k; final evaluation: each seed's mean return over its
    episodes; last fraction of steps: each run's evaluations from (1 - fraction) x its own last step."""
    m = [[0, 0, 1, 3], [0, 0, 5, 7]]
    last = final_scores.final_score(curves_from(m), final_scores.LAST_K, k=2)
    assert last.to_dict() == {0: 2.0, 1: 6.0}
    episodes = pd.DataFrame({"seed": [3, 3, 1], "episode": [0, 1, 0], "return": [-2.0, -4.0, -1.0]})
    assert final_scores.final_score(episodes, final_scores.FINAL_EVALUATION).to_dict() == {1: -1.0, 3: -3.0}
    # Seed 1 stopped at step 10000: its last half starts at 5000, seed 0's at 10000.
    ev = curves_from([[0, 1, 2, 3, 4], [5, 6, 7, 8, 9]], steps=[0, 5000, 10000, 15000, 20000])
    ev = ev[~((ev.seed == 1) & (ev.step > 10000))]
    frac = final_scores.final_score(ev, final_scores.LAST_FRACTION, fraction=0.5)
    assert frac.to_dict() == {0: 3.0, 1: 6.5}
    with pytest.raises(ValueError, match="no final score of kind"):
        final_scores.final_score(ev, "best evaluation")


# --------------------------------------------------------------------- IQM


def test_iqm_equals_hand_trimmed_mean():
    x = np.array([9.0, -100.0, 3.0, 4.0, 1.0, 2.0, 50.0, 5.0])
    s = np.sort(x)  # -100 1 2 3 4 5 9 50
    q = len(s) // 4  # drop two from each end
    hand = s[q : len(s) - q].mean()  # (2 + 3 + 4 + 5) / 4
    assert hand == pytest.approx(3.5)
    assert studystats.iqm(x) == pytest.approx(hand)


def test_iqm_ci_brackets_estimate_and_handles_tiny_samples():
    x = np.random.default_rng(3).normal(size=20)
    ci = studystats.iqm_ci(x)
    assert isinstance(ci, studystats.Interval) and ci.low < ci.point < ci.high
    assert ci.what == "IQM over seeds, 95% CI: bootstrap over seeds (BCa; percentile where BCa is undefined)"
    assert studystats.iqm_ci(x) == ci  # deterministic with the default seed
    assert tuple(ci) == (ci.point, ci.low, ci.high)  # unpacks as the tuple it replaced
    one = studystats.iqm_ci([2.5])
    assert one.point == 2.5 and np.isnan(one.low) and np.isnan(one.high)
    assert np.isnan(studystats.iqm_ci([]).point)


def test_ci_width_shrinks_with_more_seeds():
    rng = np.random.default_rng(7)
    small, large = rng.normal(size=5), rng.normal(size=50)
    ci5, ci50 = studystats.iqm_ci(small, n_resamples=2000), studystats.iqm_ci(large, n_resamples=2000)
    assert ci50.high - ci50.low < ci5.high - ci5.low
    c5 = curves_from(rng.normal(size=(5, 3)))
    c50 = curves_from(rng.normal(size=(50, 3)))
    w5 = studystats.mean_ci_band(c5).eval("mean_hi - mean_lo")
    w50 = studystats.mean_ci_band(c50).eval("mean_hi - mean_lo")
    assert (w50 < w5).all()


# --------------------------------------------------------------------- PoI


def test_poi_dominated_identical_and_reversed():
    a, b = [5.0, 6.0, 7.0], [1.0, 2.0, 3.0]
    assert studystats.probability_of_improvement(a, b) == 1.0
    assert studystats.probability_of_improvement(b, a) == 0.0
    assert studystats.probability_of_improvement(a, a) == 0.5


def test_poi_matches_mann_whitney_u_with_ties():
    rng = np.random.default_rng(11)
    a = rng.integers(0, 5, size=9).astype(float)  # small integers: many ties
    b = rng.integers(0, 5, size=7).astype(float)
    u = stats.mannwhitneyu(a, b).statistic
    assert studystats.probability_of_improvement(a, b) == pytest.approx(u / (len(a) * len(b)))


def test_poi_ci_degenerate_and_overlapping():
    p, lo, hi = studystats.poi_ci([5, 6, 7, 8], [1, 2, 3, 4])
    assert (p, lo, hi) == (1.0, 1.0, 1.0)  # percentile fallback, not NaN
    rng = np.random.default_rng(5)
    ci = studystats.poi_ci(rng.normal(0.5, 1, 10), rng.normal(0, 1, 10))
    assert 0.0 <= ci.low < ci.point < ci.high <= 1.0
    assert np.isnan(studystats.poi_ci([1.0], [0.0, 2.0]).low)
    none = studystats.poi_ci([], [1.0, 2.0])  # no runs: nothing to estimate
    assert np.isnan(none.point) and np.isnan(none.low) and np.isnan(none.high)


# --------------------------------------------------------------------- bands


def test_mean_ci_band_contains_mean():
    rng = np.random.default_rng(2)
    c = curves_from(rng.normal(-5, 1, size=(10, 100)))
    band = studystats.mean_ci_band(c)
    assert list(band.columns) == list(studystats.BAND_COLUMNS) == ["step", "mean", "mean_lo", "mean_hi", "n_seeds"]
    assert len(band) == 100 and (band["n_seeds"] == 10).all()
    expected = c.groupby("step")["mean_return"].mean().to_numpy()
    np.testing.assert_allclose(band["mean"], expected)
    assert ((band["mean_lo"] < band["mean"]) & (band["mean"] < band["mean_hi"])).all()
    pd.testing.assert_frame_equal(band, studystats.mean_ci_band(c))  # reproducible


def test_mean_ci_band_one_seed_collapses_and_counts_seeds_per_step():
    one = studystats.mean_ci_band(curves_from([[1.0, 2.0, 3.0]]))
    np.testing.assert_array_equal(one["mean_lo"], one["mean"])
    np.testing.assert_array_equal(one["mean_hi"], one["mean"])
    # seed 1 only reached the first two steps: the last step has one seed and collapses
    c = curves_from([[1.0, 2.0, 3.0], [3.0, 4.0, 5.0]])
    c = c[~((c.seed == 1) & (c.step == 10000))]
    band = studystats.mean_ci_band(c)
    assert band["n_seeds"].tolist() == [2, 2, 1]
    assert band["mean"].tolist() == [2.0, 3.0, 3.0]
    assert band["mean_lo"].iloc[2] == band["mean_hi"].iloc[2] == 3.0
    assert band["mean_lo"].iloc[0] < band["mean_hi"].iloc[0]


# --------------------------------------------------------------------- tables


def study(rng, methods):
    frames = []
    for method, mu in methods.items():
        c = curves_from(rng.normal(mu, 0.3, size=(5, 21)))
        c.insert(0, "method", method)
        frames.append(c)
    return pd.concat(frames, ignore_index=True)


def test_returns_table_and_pairwise_poi():
    curves = study(np.random.default_rng(0), {"ddpg": -8.0, "td3": -4.0, "td3-cdq": -6.0})
    table = comparison_tables.returns_table(curves, n_resamples=1000)
    assert table["method"].tolist() == ["td3", "td3-cdq", "ddpg"]  # study order
    td3 = table.set_index("method").loc["td3"]
    sub = curves[curves.method == "td3"]
    assert td3["max_avg"] == pytest.approx(studystats.max_average_return(sub).mean)
    assert td3["last10_mean"] == pytest.approx(final_scores.final_score(sub, final_scores.LAST_K).mean())
    assert td3["iqm_last10_lo"] <= td3["iqm_last10"] <= td3["iqm_last10_hi"]
    assert (table["n_seeds"] == 5).all()
    poi = comparison_tables.pairwise_poi(curves, n_resamples=1000)
    assert poi["method_b"].tolist() == ["td3-cdq", "ddpg"]
    assert (poi["poi"] == 1.0).all() and (poi["n_a"] == 5).all()
    with pytest.raises(ValueError, match="sac"):
        comparison_tables.pairwise_poi(curves, reference_method="sac")


def test_poi_over_steps_on_running_final_scores():
    """TD3 climbs past a flat ablation: with running final scores over the last 2 evaluations its PoI is
    0 while the mean is below the ablation's and 1 from step 3, where its CI leaves 0.5 for good; a step
    that a seed has not reached is not compared."""
    steps = [0, 1, 2, 3, 4]
    td3 = curves_from([[t + 0.1 * s for t in steps] for s in range(4)], steps=steps).assign(method="td3")
    flat = curves_from([[2.0] * 5 for _ in range(4)], steps=steps).assign(method="td3-cdq")
    curves = pd.concat([td3, flat], ignore_index=True)
    scores = comparison_tables.running_final_scores(curves, "td3", k=2)
    assert scores[2].tolist() == pytest.approx([1.5, 1.6, 1.7, 1.8])  # mean of steps 1 and 2
    assert scores[0].tolist() == pytest.approx([0.0, 0.1, 0.2, 0.3])  # one evaluation so far
    poi = comparison_tables.poi_over_steps(curves, "td3", k=2, n_resamples=500)
    assert poi["step"].tolist() == steps and poi["window"].tolist() == [1, 2, 2, 2, 2]
    assert poi["poi"].tolist() == [0.0, 0.0, 0.0, 1.0, 1.0]
    summary = comparison_tables.resolved_from(poi).iloc[0]
    assert (summary["resolved_from"], summary["direction"], summary["final_step"]) == (3, "better", 4)
    # A seed of the ablation stops at step 3: step 4 is not compared; unresolved at the end if it sways.
    short = curves[~((curves.method == "td3-cdq") & (curves.seed == 3) & (curves.step == 4))]
    assert comparison_tables.poi_over_steps(short, "td3", k=2, n_resamples=500)["step"].max() == 3
    sways = poi.assign(poi_lo=[0.1, 0.6, 0.2, 0.3, 0.3], poi_hi=[0.9, 0.9, 0.8, 0.7, 0.7])
    assert comparison_tables.resolved_from(sways).iloc[0]["direction"] == "unresolved"


def test_poi_over_steps_ends_at_the_pairwise_poi():
    curves = study(np.random.default_rng(1), {"td3": -4.0, "td3-cdq": -4.2, "td3-tps": -3.9})
    over = comparison_tables.poi_over_steps(curves, n_resamples=1000)
    last = over[over.step == over.step.max()].reset_index(drop=True)
    pairwise = comparison_tables.pairwise_poi(curves, n_resamples=1000)
    cols = ["method_b", "poi", "poi_lo", "poi_hi"]
    pd.testing.assert_frame_equal(last[cols], pairwise[cols])


def test_reference_comparison_only_at_reached_steps():
    ours = pd.concat(
        [
            curves_from([[-5.0, -4.0, -3.0], [-7.0, -6.0, -5.0]], steps=[0, 100000, 200000]).assign(method="td3"),
            curves_from([[-9.0, -9.0]], steps=[0, 100000]).assign(method="ourddpg"),
        ],
        ignore_index=True,
    )
    refs = pd.DataFrame(
        {
            "source": "pub",
            "algorithm": ["td3"] * 4 + ["ddpg"] * 2,
            "env": "Reacher-v2",
            "seed": [0, 1, 0, 1, 0, 0],
            "step": [100000, 100000, 200000, 200000, 100000, 200000],
            "mean_return": [-4.0, -2.0, -3.0, -3.0, -8.0, -7.0],
        }
    )
    out = comparison_tables.reference_comparison(ours, refs, steps=(100000, 200000, 500000))
    got = out.set_index(["method", "step"])
    assert sorted(got.index) == [("ourddpg", 100000), ("td3", 100000), ("td3", 200000)]
    row = got.loc[("td3", 100000)]
    assert row["ours_mean"] == pytest.approx(-5.0) and row["ours_std"] == pytest.approx(1.0)
    assert row["ref_mean"] == pytest.approx(-3.0) and row["ref_std"] == pytest.approx(1.0)
    assert row["diff"] == pytest.approx(-2.0)
    assert got.loc[("ourddpg", 100000), "ref_algorithm"] == "ddpg"


def test_to_markdown_header_alignment_and_rows(tmp_path):
    df = pd.DataFrame({"method": ["td3", "a|b"], "value": [-3.6049, np.nan], "n": [10, 3]})
    path = tmp_path / "t.md"
    text = table_text.to_markdown(df, path=path)
    lines = text.strip().split("\n")
    assert lines[0] == "| method | value | n |"
    assert lines[1] == "|---|---:|---:|"
    assert len(lines) == 2 + len(df)
    assert lines[2] == "| td3 | -3.60 | 10 |"
    assert lines[3] == "| a\\|b |  | 3 |"
    assert path.read_text() == text


# --------------------------------------------------------------------- paired by seed


def correlated_study(rng, n=10, effect=0.3, seed_sd=1.0, noise_sd=0.15):
    """Final scores of two methods whose seeds share most of their spread (as Reacher's targets do):
    seed s's own level, plus a small independent part per run; method a is `effect` better."""
    level = rng.normal(-5.0, seed_sd, n)
    a = level + effect + rng.normal(0.0, noise_sd, n)
    b = level + rng.normal(0.0, noise_sd, n)
    return a, b


def test_paired_difference_resolves_what_the_unpaired_poi_cannot():
    """Seeds that share their spread: the paired CI of a - b excludes 0 and a wins on most seeds, while
    the unpaired PoI's CI, blind to the pairing, contains 0.5."""
    a, b = correlated_study(np.random.default_rng(3))
    d = studystats.paired_difference(a, b, n_resamples=4000)
    assert d.n == 10 and d.won >= 9 and d.diff.low > 0 and d.diff.point == pytest.approx(np.mean(a - b))
    assert d.wilcoxon_p == pytest.approx(stats.wilcoxon(a - b).pvalue) and d.wilcoxon_p < 0.01
    assert d.poi.point == pytest.approx(np.mean(a > b)) and d.poi.low > 0.5
    unpaired = studystats.poi_ci(a, b, n_resamples=4000)
    assert unpaired.low < 0.5 < unpaired.high
    # Shuffling the pairing destroys what it gains: the same numbers, paired with other seeds.
    shuffled = studystats.paired_difference(a, np.random.default_rng(0).permutation(b), n_resamples=4000)
    assert shuffled.diff.low < 0 < shuffled.diff.high


def test_paired_difference_edge_cases():
    same = studystats.paired_difference([1.0, 2.0, 3.0], [1.0, 2.0, 3.0])
    assert same.diff.point == 0.0 and same.wilcoxon_p == 1.0 and same.tied == 3 and same.poi.point == 0.5
    one = studystats.paired_difference([2.0], [1.0])
    assert one.diff.point == 1.0 and np.isnan(one.diff.low) and np.isnan(one.wilcoxon_p)
    with pytest.raises(ValueError, match="differ in length"):
        studystats.paired_difference([1.0, 2.0], [1.0])


def test_holm_by_hand():
    # p sorted: 0.01 (x3 = 0.03), 0.02 (x2 = 0.04), 0.04 (x1 = 0.04, kept monotone); NaN is no test.
    np.testing.assert_allclose(studystats.holm([0.04, 0.01, np.nan, 0.02]), [0.04, 0.03, np.nan, 0.04])
    np.testing.assert_allclose(studystats.holm([0.5, 0.001]), [0.5, 0.002])


def runs_table(methods, seeds, overrides=None):
    """A runs table (aggregate_runs.py's columns that pairing reads): one row per method x seed."""
    rows = []
    for m in methods:
        for s in seeds:
            row = {"method": m, "seed": s, "env": "Reacher-v5", "steps": 45000, "config.eval_every": 2500}
            row |= {"config.eval_episodes": 10, "config.start_steps": 1000, "precision": "fp32", "cpu": "CPU A"}
            rows.append(row | (overrides or {}).get((m, s), {}))
    return pd.DataFrame(rows)


def test_pairs_are_checked_and_what_is_left_out_is_named():
    """A seed one method lacks and a run evaluated under another protocol are named and left out of the
    pairs; a pair trained in another precision still pairs, and is noted."""
    from td3workflow import pairing

    runs = runs_table(["td3", "td3-tps"], range(5), {("td3-tps", 2): {"config.eval_every": 1000}})
    runs = runs[~((runs["method"] == "td3-tps") & (runs["seed"] == 4))]
    runs.loc[(runs["method"] == "td3-tps") & (runs["seed"] == 1), "precision"] = "bf16"
    p = pairing.pair(runs, "td3", "td3-tps")
    assert p.seeds == [0, 1, 3] and p.only_a == [4] and list(p.mismatched) == [2]
    assert "td3-tps lacks seed 4" in p.left_out() and "seed 2: eval_every 2500 (td3) vs 1000 (td3-tps)" in p.left_out()
    assert p.notes() == "seed 1: precision fp32 (td3) vs bf16 (td3-tps)"

    rng = np.random.default_rng(5)
    curves = []
    for m, shift in (("td3", 0.0), ("td3-tps", 0.4)):
        for s in range(5):
            curves.append(curves_from([rng.normal(-5 + shift + 0.2 * s, 0.05, 12)]).assign(seed=s, method=m))
    ev = pd.concat(curves, ignore_index=True)
    ev = ev[~((ev["method"] == "td3-tps") & (ev["seed"] == 4))]
    t = comparison_tables.paired_comparisons(ev, runs, None, n_resamples=500).iloc[0]
    assert (t["score"], t["seeds"], t["n"]) == ("last10", "0-1,3", 3)
    assert "lacks seed 4" in t["left_out"] and "seed 2" in t["left_out"] and "bf16" in t["noted"]


def test_paired_comparisons_use_the_final_evaluation_where_both_runs_have_it():
    """Seeds 2-4 have a final evaluation on the same episodes: the final score is compared on them, the
    last 10 evaluations on those same seeds and on all five; Holm runs within each score's family."""
    rng = np.random.default_rng(7)
    runs = runs_table(["td3", "td3-cdq", "td3-dp"], range(5))
    ev = pd.concat(
        [
            curves_from([rng.normal(-5 + 0.1 * s, 0.05, 12)]).assign(seed=s, method=m)
            for m in ("td3", "td3-cdq", "td3-dp")
            for s in range(5)
        ],
        ignore_index=True,
    )
    final = pd.DataFrame(
        [
            {"method": m, "seed": s, "episode": e, "reset_seed": 1_000_000 + e, "return": -4.0 - (m != "td3")}
            for m in ("td3", "td3-cdq", "td3-dp")
            for s in (2, 3, 4)
            for e in range(4)
        ]
    )
    final.loc[(final["method"] == "td3-dp") & (final["seed"] == 4), "reset_seed"] += 7  # other episodes
    t = comparison_tables.paired_comparisons(ev, runs, final, n_resamples=500)
    cdq = t[t["method_b"] == "td3-cdq"].set_index(["score", "seed_set"])
    assert cdq.loc[("final", "final"), "seeds"] == "2-4" and cdq.loc[("final", "final"), "diff"] == pytest.approx(1.0)
    assert cdq.loc[("last10", "final's seeds"), "seeds"] == "2-4" and cdq.loc[("last10", "all pairs"), "n"] == 5
    assert cdq.loc[("last10", "other seeds"), "seeds"] == "0-1"
    dp = t[(t["method_b"] == "td3-dp") & (t["score"] == "final")].iloc[0]
    assert dp["seeds"] == "2-3" and "no shared final evaluation: seed 0-1,4" in dp["left_out"]
    fam = t[t["score"] == "final"]
    np.testing.assert_allclose(fam["holm_p"], studystats.holm(fam["wilcoxon_p"]))


def test_the_shipped_horizon_runs_give_the_paired_numbers_known_from_them():
    """Known answer: paired by seed, TD3 − ablation on the shipped horizon seeds 0-9 (last 10
    evaluations) is +0.09 [-0.08, +0.26] (CDQ), +0.42 [+0.19, +0.68] (DP, 7/10, Wilcoxon p 0.027),
    -0.38 [-0.56, -0.20] (TPS, 1/10, p 0.006), where the unpaired PoI read 0.59, 0.74 and 0.31."""
    from pathlib import Path

    tables = Path(__file__).resolve().parents[1] / "docs" / "results" / "horizon" / "tables"
    ev, runs = (pd.read_csv(tables / f"ablations_{k}.csv") for k in ("evaluations", "runs"))
    old = runs["seed"] < 10  # the scale's first ten seeds (more may have been added since)
    ev, runs = ev[ev["seed"] < 10], runs[old]
    t = comparison_tables.paired_comparisons(ev, runs, None).set_index("method_b").round(2)
    want = {
        "td3-cdq": (0.09, -0.08, 0.26, 7, 0.28, 0.59),
        "td3-dp": (0.42, 0.19, 0.68, 7, 0.03, 0.74),
        "td3-tps": (-0.38, -0.56, -0.20, 1, 0.01, 0.31),
    }
    for m, w in want.items():
        r = t.loc[m]
        assert (r["diff"], r["diff_lo"], r["diff_hi"], r["won"], r["wilcoxon_p"], r["unpaired_poi"]) == w, m
    # And at verify, on other runs (another CPU, bf16): TD3 − TD3-TPS -0.55, TD3 ahead on 1 of 10, p 0.004.
    verify = tables.parents[1] / "verify" / "tables"
    ev, runs = (pd.read_csv(verify / f"ablations_{k}.csv") for k in ("evaluations", "runs"))
    tps = comparison_tables.paired_comparisons(ev, runs, None).set_index("method_b").loc["td3-tps"]
    assert (round(tps["diff"], 2), tps["won"], round(tps["wilcoxon_p"], 3), round(tps["unpaired_poi"], 2)) == (
        -0.55,
        1,
        0.004,
        0.29,
    )


def test_the_replications_verdicts_follow_the_plans_rules(tmp_path):
    """PLAN.md's rules on synthetic primary rows: significance after Holm and the predicted sign confirm;
    the opposite sign reverses; no effect with a CI inside ±0.3 confirms H-CDQ, a wider one is
    inconclusive, a significant one refutes it. Rows of other scores are not the primary analysis."""
    rv = tool("replication_verdicts")

    def rows(dp, tps, cdq):
        base = {"method_a": "td3", "score": "final", "seed_set": "final", "seeds": "10-19", "n": 10, "won": 5}
        base |= {"wilcoxon_p": 0.01}
        made = [
            base | {"method_b": m, "diff": d, "diff_lo": lo, "diff_hi": hi, "holm_p": p}
            for m, (d, lo, hi, p) in (("td3-dp", dp), ("td3-tps", tps), ("td3-cdq", cdq))
        ]
        other = base | {"score": "last10", "seed_set": "all pairs", "method_b": "td3-dp", "diff": -9, "diff_lo": -10}
        return pd.DataFrame([*made, other | {"diff_hi": -8, "holm_p": 0.001}])

    got = {
        r["hypothesis"]: r["verdict"]
        for r in rv.verdicts(rows((0.4, 0.1, 0.7, 0.01), (-0.4, -0.6, -0.2, 0.02), (0.05, -0.1, 0.2, 0.5)))
    }
    assert got == {"H-DP": "confirmed", "H-TPS": "confirmed", "H-CDQ": "confirmed"}
    got = {
        r["hypothesis"]: r["verdict"]
        for r in rv.verdicts(rows((-0.4, -0.7, -0.1, 0.01), (-0.4, -0.6, -0.2, 0.06), (0.05, -0.35, 0.4, 0.5)))
    }
    assert got == {"H-DP": "reversed", "H-TPS": "not confirmed", "H-CDQ": "inconclusive"}
    got = {
        r["hypothesis"]: r["verdict"]
        for r in rv.verdicts(rows((0.4, 0.1, 0.7, 0.2), (0.4, 0.2, 0.6, 0.01), (0.5, 0.3, 0.7, 0.03)))
    }
    assert got == {"H-DP": "not confirmed", "H-TPS": "reversed", "H-CDQ": "refuted"}
    table = tmp_path / "paired.csv"
    rows((0.4, 0.1, 0.7, 0.01), (-0.4, -0.6, -0.2, 0.02), (0.05, -0.1, 0.2, 0.5)).iloc[1:].to_csv(table, index=False)
    assert rv.main([str(table)]) == 2  # TD3-DP's final-evaluation row is missing: the runs are not all in


def test_the_replications_final_iqm_is_the_iqm_of_each_seeds_mean_return():
    """--final: per method, the IQM over seeds of each seed's mean final-evaluation return (the middle
    half of 8 seeds: the 3rd to 6th), in the table's method order, with a CI around it."""
    rv = tool("replication_verdicts")

    rows = [
        {"method": m, "seed": s, "episode": e, "return": base + s + (0.5 if e else -0.5)}
        for m, base in (("td3", -5.0), ("td3-dp", -6.0))
        for s in range(10, 18)
        for e in range(2)
    ]
    rows[0]["return"] -= 100.0  # one bad episode of seed 10: its seed mean is -55, trimmed by the IQM
    got = rv.final_iqm(pd.DataFrame(rows))
    assert [r["method"] for r in got] == ["td3", "td3-dp"] and all(r["seeds"] == "10-17" for r in got)
    assert got[0]["iqm"] == pytest.approx(-5.0 + np.mean([12, 13, 14, 15]))
    assert got[1]["iqm"] == pytest.approx(-6.0 + np.mean([12, 13, 14, 15]))
    assert all(r["iqm_lo"] <= r["iqm"] <= r["iqm_hi"] for r in got)
