"""Statistics for learning curves: the TD3 paper's metric plus robust, bootstrapped summaries.

Curves are tidy DataFrames with columns ``seed, step, mean_return`` (one row per seed x
evaluation). Every bootstrap goes through ``scipy.stats.bootstrap`` with a fixed seed so that
figures and tables are reproducible bit for bit.

Conventions used throughout:
- "std across seeds" is the population std (ddof=0), as in the TD3 paper's tables and in the
  published reference READMEs, so our numbers are comparable with theirs.
- Bootstrap intervals default to BCa; where BCa cannot be computed (degenerate data such as all
  values equal, or a statistic that is constant under resampling, e.g. PoI of fully separated
  samples) the affected entries are recomputed with the percentile method, which then gives the
  honest zero-width interval instead of NaN.
"""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
from scipy import stats

CURVE_COLUMNS = ("seed", "step", "mean_return")


# ----------------------------------------------------------------------------- helpers


def _check_curves(curves: pd.DataFrame) -> pd.DataFrame:
    """Validate a tidy curve frame; duplicates would silently bias every per-step mean."""
    missing = [c for c in CURVE_COLUMNS if c not in curves.columns]
    if missing:
        raise ValueError(f"curves lack column(s) {missing}; need {list(CURVE_COLUMNS)}")
    if curves.empty:
        raise ValueError("curves are empty")
    if curves.duplicated(["seed", "step"]).any():
        raise ValueError("curves have duplicate (seed, step) rows")
    return curves


def _wide(curves: pd.DataFrame) -> pd.DataFrame:
    """steps x seeds matrix of returns (NaN where a seed has no finite evaluation)."""
    _check_curves(curves)
    finite = curves[np.isfinite(curves["mean_return"].astype(float))]
    return finite.pivot(index="step", columns="seed", values="mean_return").sort_index()


def _bootstrap(data, statistic, *, confidence, n_resamples, seed, paired=False):
    """scipy.stats.bootstrap with BCa, falling back to percentile where BCa yields non-finite.

    ``statistic`` must be vectorized (accept ``axis``). Returns (lo, hi) arrays/scalars.
    """
    kwargs = dict(
        statistic=statistic,
        vectorized=True,
        paired=paired,
        axis=-1,
        confidence_level=confidence,
        n_resamples=n_resamples,
    )
    with warnings.catch_warnings():
        # BCa on degenerate data warns and returns NaN; we handle that below.
        warnings.simplefilter("ignore")
        res = stats.bootstrap(data, method="BCa", rng=np.random.default_rng(seed), **kwargs)
        lo = np.asarray(res.confidence_interval.low, dtype=float)
        hi = np.asarray(res.confidence_interval.high, dtype=float)
        bad = ~(np.isfinite(lo) & np.isfinite(hi))
        if bad.any():
            pct = stats.bootstrap(data, method="percentile", rng=np.random.default_rng(seed), **kwargs)
            lo = np.where(bad, pct.confidence_interval.low, lo)
            hi = np.where(bad, pct.confidence_interval.high, hi)
    return lo, hi


def _as_1d(x) -> np.ndarray:
    return np.asarray(x, dtype=float).ravel()


# ----------------------------------------------------------------------------- paper metric


def max_average_return(curves: pd.DataFrame) -> dict:
    """The TD3 paper's "max average return": best evaluation of the seed-averaged curve.

    Mean over seeds at each evaluation step, pick the step with the highest mean, and report
    the population std (ddof=0) across seeds at that same step. Only steps that every seed
    reached (with a finite value) are considered, so a seed that stopped early (diverged, or
    still running) cannot make a late step look better by dropping out of the average.
    Returns {"value", "std", "step", "n_seeds"}.
    """
    wide = _wide(curves)
    n_seeds = curves["seed"].nunique()
    common = wide.reindex(columns=sorted(curves["seed"].unique())).dropna(axis=0, how="any")
    if common.empty:
        raise ValueError("no evaluation step is shared by all seeds")
    means = common.mean(axis=1)
    best = means.idxmax()  # first maximum on ties: the earliest step
    return {
        "value": float(means.loc[best]),
        "std": float(common.loc[best].std(ddof=0)),
        "step": int(best),
        "n_seeds": int(n_seeds),
    }


def last_k_mean(curves: pd.DataFrame, k: int = 10) -> dict:
    """Final performance: per seed, the mean of its last ``k`` evaluations; then across seeds.

    Averaging the last k evaluations smooths evaluation noise of a single step. Each seed uses
    its own last k evaluations (by step), so seeds of unequal length are compared at their own
    ends. Returns {"value" (mean), "std" (population, ddof=0), "per_seed" (ndarray, ordered by
    seed), "seeds", "n_seeds", "k"}.
    """
    if k < 1:
        raise ValueError(f"k must be >= 1, got {k}")
    _check_curves(curves)
    finite = curves[np.isfinite(curves["mean_return"].astype(float))]
    per_seed = (
        finite.sort_values("step").groupby("seed")["mean_return"].apply(lambda s: s.iloc[-k:].mean()).sort_index()
    )
    values = per_seed.to_numpy(dtype=float)
    return {
        "value": float(values.mean()),
        "std": float(values.std(ddof=0)),
        "per_seed": values,
        "seeds": per_seed.index.to_numpy(),
        "n_seeds": int(len(values)),
        "k": int(k),
    }


# ----------------------------------------------------------------------------- IQM


def _iqm_stat(x, axis=-1):
    return stats.trim_mean(x, 0.25, axis=axis)


def iqm(x) -> float:
    """Interquartile mean: mean of the middle 50% (trim 25% each end); robust to outlier seeds.

    Uses scipy.stats.trim_mean(x, 0.25), which trims int(0.25 n) values from each end.
    """
    x = _as_1d(x)
    if x.size == 0:
        return float("nan")
    return float(_iqm_stat(x))


def iqm_ci(x, confidence: float = 0.95, n_resamples: int = 10000, seed: int = 0):
    """IQM with a bootstrap CI over seeds (scipy.stats.bootstrap, BCa with percentile fallback).

    Returns (iqm, lo, hi). With fewer than two values there is nothing to resample, so the
    bounds are NaN (and the IQM itself NaN for an empty input).
    """
    x = _as_1d(x)
    point = iqm(x)
    if x.size < 2:
        return point, float("nan"), float("nan")
    lo, hi = _bootstrap((x,), _iqm_stat, confidence=confidence, n_resamples=n_resamples, seed=seed)
    return point, float(lo), float(hi)


def mean_ci(x, confidence: float = 0.95, n_resamples: int = 10000, seed: int = 0):
    """Mean over seeds with a bootstrap CI (BCa with percentile fallback); NaN bounds below two values.

    Returns (mean, lo, hi); non-finite values are dropped first.
    """
    x = _as_1d(x)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return float("nan"), float("nan"), float("nan")
    point = float(x.mean())
    if x.size < 2:
        return point, float("nan"), float("nan")
    lo, hi = _bootstrap((x,), _mean_stat, confidence=confidence, n_resamples=n_resamples, seed=seed)
    return point, float(lo), float(hi)


# ----------------------------------------------------------------------------- PoI


def _poi_stat(a, b, axis=-1):
    """P(A > B) + 0.5 P(A == B) over all pairs, vectorized over leading (resample) axes."""
    a = np.moveaxis(np.asarray(a, dtype=float), axis, -1)
    b = np.moveaxis(np.asarray(b, dtype=float), axis, -1)
    a_, b_ = a[..., :, None], b[..., None, :]
    return (a_ > b_).mean(axis=(-2, -1)) + 0.5 * (a_ == b_).mean(axis=(-2, -1))


def probability_of_improvement(a, b) -> float:
    """Probability that a random run of A beats a random run of B (rliable's PoI).

    P(X_a > X_b) + 0.5 P(X_a == X_b) over all n_a x n_b pairs, i.e. the Mann-Whitney U of A
    divided by n_a n_b. 1 means A always wins, 0.5 no difference, 0 B always wins.
    """
    a, b = _as_1d(a), _as_1d(b)
    if a.size == 0 or b.size == 0:
        raise ValueError("probability_of_improvement needs non-empty samples")
    return float(_poi_stat(a, b))


def poi_ci(a, b, confidence: float = 0.95, n_resamples: int = 5000, seed: int = 0):
    """PoI with a bootstrap CI, resampling the two groups independently (paired=False).

    BCa is tried first; on degenerate data (e.g. fully separated samples, where every
    resample gives PoI = 1 and BCa's acceleration is undefined) the percentile method is used,
    giving the zero-width interval. With fewer than two runs in either group the bounds are NaN.
    Returns (poi, lo, hi).
    """
    a, b = _as_1d(a), _as_1d(b)
    point = probability_of_improvement(a, b)
    if a.size < 2 or b.size < 2:
        return point, float("nan"), float("nan")
    lo, hi = _bootstrap((a, b), _poi_stat, confidence=confidence, n_resamples=n_resamples, seed=seed, paired=False)
    return point, float(lo), float(hi)


# ----------------------------------------------------------------------------- paired by seed


def _paired_poi_stat(d, axis=-1):
    """P(A beats B on the same seed): the share of positive differences, ties counted half."""
    d = np.asarray(d, dtype=float)
    return (d > 0).mean(axis=axis) + 0.5 * (d == 0).mean(axis=axis)


def paired_difference(a, b, confidence: float = 0.95, n_resamples: int = 10000, seed: int = 0) -> dict:
    """A - B paired by seed (a[i] and b[i] are one seed's two runs): what the study's design allows.

    Seed s of every method shares its initial actor, environment seeds and evaluation targets, so the
    seed's own luck (most of the spread between seeds on Reacher: which targets it draws) cancels in
    its difference. Returns {"n", "mean_a", "mean_b", "diff" (mean of a - b), "lo", "hi" (its bootstrap
    CI, seeds resampled with their pairs kept together: BCa, percentile where BCa is undefined), "won"
    (seeds with a > b), "tied", "wilcoxon_p" (two-sided signed-rank test of the differences: exact
    for small n without ties), "poi", "poi_lo", "poi_hi" (the paired probability of improvement: the
    share of seeds A wins, ties half, with its bootstrap CI)}. Bounds and p are NaN below two pairs.
    """
    a, b = _as_1d(a), _as_1d(b)
    if a.shape != b.shape:
        raise ValueError(f"paired samples differ in length: {a.size} and {b.size}")
    d = a - b
    n = int(d.size)
    out = {
        "n": n,
        "mean_a": float(a.mean()) if n else float("nan"),
        "mean_b": float(b.mean()) if n else float("nan"),
        "diff": float(d.mean()) if n else float("nan"),
        "won": int((d > 0).sum()),
        "tied": int((d == 0).sum()),
        "poi": float(_paired_poi_stat(d)) if n else float("nan"),
    }
    nan = float("nan")
    if n < 2:
        return out | {"lo": nan, "hi": nan, "wilcoxon_p": nan, "poi_lo": nan, "poi_hi": nan}
    kw = dict(confidence=confidence, n_resamples=n_resamples, seed=seed)
    lo, hi = _bootstrap((d,), _mean_stat, **kw)
    p_lo, p_hi = _bootstrap((d,), _paired_poi_stat, **kw)
    # All differences zero: no evidence either way (scipy refuses an all-zero sample).
    p = 1.0 if not np.any(d) else float(stats.wilcoxon(d, alternative="two-sided").pvalue)
    return out | {"lo": float(lo), "hi": float(hi), "wilcoxon_p": p, "poi_lo": float(p_lo), "poi_hi": float(p_hi)}


def holm(pvalues) -> np.ndarray:
    """Holm-adjusted p-values (step-down Bonferroni) of one family of tests, in the input's order; NaN
    entries are not tests and stay NaN. Rejecting where adjusted p < alpha controls the family-wise
    error rate at alpha."""
    p = _as_1d(pvalues)
    out = np.full(p.shape, np.nan)
    idx = np.flatnonzero(np.isfinite(p))
    order = idx[np.argsort(p[idx], kind="stable")]
    m, running = len(order), 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[i]))
        out[i] = running
    return out


# ----------------------------------------------------------------------------- curve bands


def _mean_stat(x, axis=-1):
    return np.mean(x, axis=axis)


def mean_ci_band(
    curves: pd.DataFrame, confidence: float = 0.95, n_resamples: int = 2000, seed: int = 0
) -> pd.DataFrame:
    """Bootstrap CI of the mean over seeds at each evaluation step, for shaded curve plots.

    Steps are grouped by how many seeds reached them and each group is bootstrapped in one
    vectorized scipy.stats.bootstrap call (fast: 100 steps x 10 seeds in a fraction of a
    second). Each step uses the seeds that reached it (n_seeds says how many). With one seed
    there is no spread to estimate: lo = hi = mean. Columns: step, mean, lo, hi, n_seeds.
    """
    wide = _wide(curves)
    values = wide.to_numpy(dtype=float)  # steps x seeds
    present = np.isfinite(values)
    counts = present.sum(axis=1)
    means = np.nanmean(np.where(present, values, np.nan), axis=1)
    lo, hi = means.copy(), means.copy()
    for n in np.unique(counts):
        if n < 2:
            continue
        rows = np.flatnonzero(counts == n)
        # Compact each step's available seeds into an (n_steps_in_group, n) block.
        block = np.stack([values[r][present[r]] for r in rows])
        g_lo, g_hi = _bootstrap((block,), _mean_stat, confidence=confidence, n_resamples=n_resamples, seed=seed)
        lo[rows], hi[rows] = g_lo, g_hi
    return pd.DataFrame(
        {
            "step": wide.index.to_numpy(dtype=np.int64),
            "mean": means,
            "lo": lo,
            "hi": hi,
            "n_seeds": counts.astype(np.int64),
        }
    )
