"""Tables comparing methods with each other and with the published reference curves.

Input curves are tidy: ``method, seed, step, mean_return`` (one row per method x seed x
evaluation). The statistics are studystats', the final scores final_scores', the pairs by seed
pairing's; this module chooses which comparisons a table holds, runs them and writes the rows (with a
plan's partial-family note, plan_note). Writing them as Markdown is table_text.py's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from . import pairing, studystats
from .final_scores import FINAL_EVALUATION, LAST_K, K, final_score
from .study_grid import METHOD_ORDER  # display order: the registry, td3core.config.METHODS
from .study_paths import seed_spec, td3core

# Which published algorithm each of our methods is compared with.
REFERENCE_ALGORITHM = {"td3": "td3", "ddpg": "ddpg", "ourddpg": "ddpg"}


def _methods(curves: pd.DataFrame) -> list:
    if "method" not in curves.columns:
        raise ValueError("curves lack column 'method'")
    present = list(dict.fromkeys(curves["method"]))
    return [m for m in METHOD_ORDER if m in present] + [m for m in present if m not in METHOD_ORDER]


def _last_k_scores(curves: pd.DataFrame, method, k: int) -> np.ndarray:
    """Each seed's final score, ordered by seed: mean of its last k evaluations (final_scores.LAST_K)."""
    return final_score(curves[curves["method"] == method], LAST_K, k=k).to_numpy(dtype=float)


def returns_table(
    curves_by_method: pd.DataFrame,
    k: int = K,
    confidence: float = studystats.CONFIDENCE,
    n_resamples: int = studystats.RESAMPLES,
    seed: int = 0,
) -> pd.DataFrame:
    """One row per method: paper metric, last-k mean, and IQM (with CI) of final scores.

    max_avg / max_avg_std / max_avg_step: studystats.max_average_return (population std).
    last10_*: per seed the mean of its last k (default 10) evaluations, then mean and std.
    iqm_last10, iqm_last10_lo, iqm_last10_hi: IQM over seeds of those same per-seed last-k means, bootstrap CI.
    """
    rows = []
    for method in _methods(curves_by_method):
        c = curves_by_method[curves_by_method["method"] == method]
        mar = studystats.max_average_return(c)
        last = _last_k_scores(curves_by_method, method, k)
        iqm = studystats.iqm_ci(last, confidence=confidence, n_resamples=n_resamples, seed=seed)
        rows.append(
            {
                "method": method,
                "max_avg": mar.mean,
                "max_avg_std": mar.std,
                "max_avg_step": mar.step,
                "last10_mean": float(last.mean()),
                "last10_std": float(last.std(ddof=0)),  # population std, as the paper's
                "iqm_last10": iqm.point,
                "iqm_last10_lo": iqm.low,
                "iqm_last10_hi": iqm.high,
                "n_seeds": int(len(last)),
            }
        )
    return pd.DataFrame(rows)


def _others(curves: pd.DataFrame, reference_method: str) -> list:
    """The methods compared with the reference (display order); an error if it is not in the curves."""
    methods = _methods(curves)
    if reference_method not in methods:
        raise ValueError(f"reference method {reference_method!r} not in curves ({methods})")
    return [m for m in methods if m != reference_method]


def pairwise_poi(
    curves: pd.DataFrame,
    reference_method: str = "td3",
    k: int = K,
    confidence: float = studystats.CONFIDENCE,
    n_resamples: int = studystats.POI_RESAMPLES,
    seed: int = 0,
) -> pd.DataFrame:
    """PoI of ``reference_method`` over each other method, on per-seed final (last-k) scores.

    Rows: method_a (the reference), method_b, poi = P(final_a > final_b), poi_lo, poi_hi, n_a,
    n_b.
    """
    others = _others(curves, reference_method)
    a = _last_k_scores(curves, reference_method, k)
    rows = []
    for method in others:
        b = _last_k_scores(curves, method, k)
        poi = studystats.poi_ci(a, b, confidence=confidence, n_resamples=n_resamples, seed=seed)
        rows.append(
            {
                "method_a": reference_method,
                "method_b": method,
                "poi": poi.point,
                "poi_lo": poi.low,
                "poi_hi": poi.high,
                "n_a": len(a),
                "n_b": len(b),
            }
        )
    return pd.DataFrame(rows, columns=["method_a", "method_b", "poi", "poi_lo", "poi_hi", "n_a", "n_b"])


# The final scores a comparison can use, in the order tables list them (final_scores.FINAL_EVALUATION
# and final_scores.LAST_K).
SCORES = {
    "final": "final evaluation (the final actor on episodes every run shares)",
    "last10": "mean of the last 10 evaluations (the study's final score)",
}


def seed_scores(ev: pd.DataFrame, final: pd.DataFrame | None, method: str, k: int = K) -> dict[str, pd.Series]:
    """A method's final scores per seed: {'last10': mean of each seed's last k evaluations, 'final': mean
    return of its final evaluation (seeds that have one)}, each a Series indexed by seed."""
    last = final_score(ev[ev["method"] == method][["seed", "step", "mean_return"]], LAST_K, k=k)
    out = {"last10": pd.Series(last.to_numpy(dtype=float), index=last.index.to_numpy().astype(int))}
    mine = final[final["method"] == method] if final is not None and len(final) else None
    out["final"] = (
        final_score(mine, FINAL_EVALUATION).rename(index=int) if mine is not None and len(mine) else pd.Series()
    )
    return out


@dataclass(frozen=True)
class Family:
    """One family of paired comparisons: a score (SCORES) read on one set of seeds. Holm's adjustment
    runs within a family, over its comparisons."""

    score: str
    seed_set: str
    """Which seeds, in words: 'final' (those with a shared final evaluation), 'final's seeds', 'other
    seeds', 'all pairs'."""
    seeds: list[int]


def families(pairs: pairing.Pairs, with_final: list[int]) -> list[Family]:
    """The families one comparison is read in: the final evaluation on the pairs that both have one (on
    the same episodes); where those are not all the pairs, the last 10 evaluations on those same seeds
    (the two scores read on one set of seeds) and on the other seeds (two halves side by side); the
    last 10 evaluations on every pair."""
    out = [Family("final", "final", with_final)] if with_final else []
    if with_final and with_final != pairs.seeds:
        rest = [s for s in pairs.seeds if s not in with_final]
        out += [Family("last10", "final's seeds", with_final), Family("last10", "other seeds", rest)]
    return out + [Family("last10", "all pairs", pairs.seeds)]


def comparison_row(family: Family, ref: dict, mine: dict, pairs: pairing.Pairs, with_final: list[int], **ci) -> dict:
    """One row of paired_comparisons: pairs.a against pairs.b in one family. ref, mine: seed_scores of
    the two; with_final: the pairs that share a final evaluation."""
    a = ref[family.score].reindex(family.seeds).to_numpy(float)
    b = mine[family.score].reindex(family.seeds).to_numpy(float)
    d = studystats.paired_difference(a, b, **ci)
    unpaired = studystats.poi_ci(a, b, **ci)  # NaN on no seeds
    left = pairs.left_out()
    without_final = [s for s in pairs.seeds if s not in with_final] if family.score == "final" else []
    if without_final:
        left = "; ".join(x for x in (left, f"no shared final evaluation: seed {seed_spec(without_final)}") if x)
    return {
        "method_a": pairs.a,
        "method_b": pairs.b,
        "score": family.score,
        "seed_set": family.seed_set,
        "seeds": seed_spec(family.seeds),
        "n": d.n,
        "mean_a": d.mean_a,
        "mean_b": d.mean_b,
        "diff": d.diff.point,
        "diff_lo": d.diff.low,
        "diff_hi": d.diff.high,
        "won": d.won,
        "wilcoxon_p": d.wilcoxon_p,
        "paired_poi": d.poi.point,
        "paired_poi_lo": d.poi.low,
        "paired_poi_hi": d.poi.high,
        "unpaired_poi": unpaired.point,
        "unpaired_poi_lo": unpaired.low,
        "unpaired_poi_hi": unpaired.high,
        "left_out": left,
        "noted": pairs.notes(),
    }


def paired_comparisons(
    ev: pd.DataFrame,
    runs: pd.DataFrame,
    final: pd.DataFrame | None = None,
    reference_method: str = "td3",
    k: int = K,
    **ci,
) -> pd.DataFrame:
    """reference_method against each other method, paired by seed (studystats.paired_difference), beside
    the unpaired PoI of the same seeds' scores (rliable's, studystats.poi_ci): one row per comparison
    and family (families, comparison_row), Holm's adjustment within each family. Pairs are checked
    (pairing.pair): seeds left out are named in `left_out`, pairs trained differently in `noted`.
    ``ci``: confidence, n_resamples, seed of the bootstraps.
    """
    others = _others(ev, reference_method)  # first: an unknown reference is named as such
    ref = seed_scores(ev, final, reference_method, k)
    ref_final = pairing.final_protocol(final, reference_method) if final is not None else {}
    rows = []
    for method in others:
        pairs = pairing.pair(runs, reference_method, method)
        mine = seed_scores(ev, final, method, k)
        theirs_final = pairing.final_protocol(final, method) if final is not None else {}
        # Final evaluations compare where both runs have one, on the same episodes.
        with_final = [s for s in pairs.seeds if s in ref_final and ref_final[s] == theirs_final.get(s)]
        rows += [comparison_row(f, ref, mine, pairs, with_final, **ci) for f in families(pairs, with_final)]
    out = pd.DataFrame(rows)
    if len(out):
        family = out["score"] + "/" + out["seed_set"]
        out.insert(out.columns.get_loc("wilcoxon_p") + 1, "holm_p", np.nan)
        for _, idx in out.groupby(family, sort=False).groups.items():
            out.loc[idx, "holm_p"] = studystats.holm(out.loc[idx, "wilcoxon_p"])
    return out


def plan_note(comparisons: pd.DataFrame, plan: dict | None, short=lambda m: m) -> str:
    """What a comparison exhibit must say when its Holm p are not its scale's pre-registered ones: ''
    where the scale has no plan (config scales.<scale>.plan) or the exhibit's final-evaluation
    comparisons are exactly the plan's, each on the plan's seeds; else one sentence naming which of the
    plan's comparisons are in, on which seeds, and what Holm adjusts over here. comparisons: rows of
    paired_comparisons (method_b, score, seed_set, seeds); short: a method's display name."""
    if not plan:
        return ""
    family, seeds = list(plan["compare"]), seed_spec(td3core.config.parse_seeds(str(plan["seeds"])))
    every = list(dict.fromkeys(comparisons["method_b"])) if len(comparisons) else []
    final = comparisons[(comparisons["score"] == "final") & (comparisons["seed_set"] == "final")] if every else []
    here = dict(zip(final["method_b"], final["seeds"])) if len(final) else {}  # method -> its seeds here
    complete = [m for m in family if here.get(m) == seeds]
    if complete == family and set(every) == set(family):
        return ""
    partial = [f"{short(m)} on seeds {here[m]}" for m in family if m in here and here[m] != seeds]
    absent = [short(m) for m in family if m not in here]
    said = [f"{len(complete)} of the plan's {len(family)} comparisons complete (seeds {seeds})"]
    said += [f"{', '.join(partial)} so far"] if partial else []
    said += [f"{', '.join(absent)} not in"] if absent else []
    extra = [short(m) for m in every if m not in family]
    said += [f"{', '.join(extra)} beside the plan"] if extra else []
    over = f"not the plan's {len(family)}"
    if set(every) == set(family):  # every comparison of the plan, some on fewer seeds
        over = f"on the seeds each has, not the plan's {seeds}"
    return (
        f"Holm over the {len(every)} comparisons here, {over}: {'; '.join(said)}."
        f" The plan's analysis ({plan['file']}) runs once its family is in."
    )


def running_final_scores(curves: pd.DataFrame, method, k: int = K) -> pd.DataFrame:
    """Each seed's final score as training goes: at every evaluation step, the mean of its last k
    evaluations up to that step (final_scores.LAST_K had training stopped there; fewer at the start,
    where it has fewer). Seeds x steps, NaN where a seed has not reached the step."""
    c = curves[curves["method"] == method]
    wide = c.pivot_table(index="seed", columns="step", values="mean_return", aggfunc="mean").sort_index(axis=1)
    # A rolling mean along each seed's own evaluations (NaN after its last one stays NaN).
    return wide.T.rolling(k, min_periods=1).mean().T.where(wide.notna())


def poi_over_steps(
    curves: pd.DataFrame, reference_method: str = "td3", k: int = K, runs: pd.DataFrame | None = None, **ci
) -> pd.DataFrame:
    """reference_method against each other method at every evaluation step that all compared seeds of
    both reached, on running final scores (running_final_scores): the comparison the study's final
    score would give had training stopped there. ``ci``: the bootstraps' confidence, n_resamples, seed.

    Paired by seed (studystats.paired_difference): diff, diff_lo, diff_hi, won, wilcoxon_p, paired_poi,
    paired_poi_lo, paired_poi_hi over the n seeds that pair (pairing.pair on `runs`; without a runs
    table, the seeds both methods have). Unpaired: poi, poi_lo, poi_hi (studystats.poi_ci over every seed of
    each, as pairwise_poi: at the last step its numbers), n_a, n_b. window: evaluations averaged.
    """
    others = _others(curves, reference_method)
    a = running_final_scores(curves, reference_method, k)
    rows = []
    for method in others:
        b = running_final_scores(curves, method, k)
        if runs is not None:
            paired = pairing.pair(runs, reference_method, method).seeds
        else:
            paired = sorted(set(a.index) & set(b.index))
        for step in (s for s in a.columns if s in b.columns):
            sa, sb = a[step].dropna(), b[step].dropna()
            if len(sa) < len(a) or len(sb) < len(b):
                continue  # a seed has not reached this step: compare where all have
            poi = studystats.poi_ci(sa.to_numpy(float), sb.to_numpy(float), **ci)
            d = studystats.paired_difference(
                sa.reindex(paired).to_numpy(float), sb.reindex(paired).to_numpy(float), **ci
            )
            window = int(min(k, (a.columns <= step).sum()))  # the reference's evaluations so far
            rows.append(
                [reference_method, method, int(step), window, d.n, *d.diff, d.won, d.wilcoxon_p, *d.poi]
                + [*poi, len(sa), len(sb)]
            )
    columns = ["method_a", "method_b", "step", "window", "n", "diff", "diff_lo", "diff_hi", "won", "wilcoxon_p"]
    columns += ["paired_poi", "paired_poi_lo", "paired_poi_hi", "poi", "poi_lo", "poi_hi", "n_a", "n_b"]
    return pd.DataFrame(rows, columns=columns)


def resolved_from(poi: pd.DataFrame, value: str = "poi", null: float = 0.5):
    """Per other method: its statistic (`value`, default the unpaired PoI) at the last step with its CI
    (`<value>_lo`, `<value>_hi`), and the first step from which the CI excludes `null` at every later
    step (NaN: not resolved at the end), with the direction it resolved in."""
    low, high = f"{value}_lo", f"{value}_hi"
    rows = []
    for method, t in poi.groupby("method_b", sort=False):
        t = t.sort_values("step")
        above, below = (t[low] > null).to_numpy(), (t[high] < null).to_numpy()
        last = t.iloc[-1]
        side = above if above[-1] else below if below[-1] else None
        start = np.nan
        if side is not None:
            run = len(side) - np.argmin(side[::-1]) if not side.all() else 0
            start = int(t["step"].iloc[run])
        direction = "better" if above[-1] else "worse" if below[-1] else "unresolved"
        rows.append(
            {
                "method_a": last["method_a"],
                "method_b": method,
                "final_step": int(last["step"]),
                value: last[value],
                low: last[low],
                high: last[high],
                "resolved_from": start,
                "direction": direction,
            }
        )
    return pd.DataFrame(rows)


def reference_comparison(
    curves: pd.DataFrame,
    references: pd.DataFrame,
    steps=(100000, 200000, 500000),
    reference_algorithm: dict | None = None,
) -> pd.DataFrame:
    """Our mean +- std vs each published curve's mean +- std at fixed steps.

    Compares td3 with the published td3 curves and ddpg/ourddpg with the published ddpg
    curves (override with ``reference_algorithm``). A (method, step) appears only where all our
    seeds of that method reached the step and the reference has it. ``diff`` = ours - ref.
    """
    mapping = REFERENCE_ALGORITHM if reference_algorithm is None else reference_algorithm
    rows = []
    for method in _methods(curves):
        if method not in mapping:
            continue
        ours = curves[curves["method"] == method]
        refs = references[references["algorithm"] == mapping[method]]
        groups = list(refs.groupby(["source", "algorithm", "env"], sort=True))
        for step in steps:
            for (source, algo, env), ref in groups:
                o, r = studystats.mean_at_step(ours, step), studystats.mean_at_step(ref, step)
                if o is None or r is None:
                    continue
                rows.append(
                    {
                        "method": method,
                        "step": int(step),
                        "ours_mean": o.mean,
                        "ours_std": o.std,
                        "ours_n": o.n_seeds,
                        "source": source,
                        "ref_algorithm": algo,
                        "ref_env": env,
                        "ref_mean": r.mean,
                        "ref_std": r.std,
                        "ref_n": r.n_seeds,
                        "diff": o.mean - r.mean,
                    }
                )
    cols = [
        "method",
        "step",
        "ours_mean",
        "ours_std",
        "ours_n",
        "source",
        "ref_algorithm",
        "ref_env",
        "ref_mean",
        "ref_std",
        "ref_n",
        "diff",
    ]
    return pd.DataFrame(rows, columns=cols)
