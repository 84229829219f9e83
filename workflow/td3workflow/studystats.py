"""Statistics for learning curves: the TD3 paper's metric plus robust, bootstrapped summaries.

Curves are tidy DataFrames with columns ``seed, step, mean_return`` (one row per seed x
evaluation). Every bootstrap goes through ``scipy.stats.bootstrap`` with a fixed seed so that
figures and tables are reproducible bit for bit.

One result type, as in rliable: every interval estimate returns an ``Interval`` (point, low, high
and what it is); a paired comparison returns a ``PairedDifference``, which holds two of them. A band
over evaluation steps (``mean_ci_band``) stays a frame, one row per step (``BAND_COLUMNS``), as its
plotters draw it. What a run's final score is lives in final_scores.py; names of experiments and
methods come from the caller.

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
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats

CURVE_COLUMNS = ("seed", "step", "mean_return")
# How every interval here is computed, for its `what`.
BOOTSTRAP = "bootstrap over seeds (BCa; percentile where BCa is undefined)"
# Each interval's defaults, written once (a shipped interval's numbers depend on them): the level, and
# the bootstrap resamples by statistic.
CONFIDENCE = 0.95
RESAMPLES = 10_000  # IQM, mean and paired differences: one interval each
POI_RESAMPLES = 5_000  # the probability of improvement: an n_a x n_b comparison per resample
BAND_RESAMPLES = 2_000  # a curve's band: one interval per evaluation step


# ----------------------------------------------------------------------------- result types


@dataclass(frozen=True)
class Interval:
    """An estimate with its confidence interval: the one result type of every interval estimate here.

    low and high are NaN where there is nothing to resample (fewer than two values). Unpacks as
    (point, low, high) (docs/workflow.md's example does so)."""

    point: float
    low: float
    high: float
    what: str
    """What the point and the interval are, e.g. 'IQM over seeds, 95% CI: bootstrap over seeds (...)'."""

    def __iter__(self):
        return iter((self.point, self.low, self.high))


@dataclass(frozen=True)
class PairedDifference:
    """A − B paired by seed (paired_difference): the mean difference and the paired PoI, each an
    Interval, with the counts and the test beside them."""

    n: int
    """Pairs (seeds)."""
    mean_a: float
    mean_b: float
    diff: Interval
    """Mean of a − b over the pairs."""
    won: int
    """Seeds with a > b."""
    tied: int
    wilcoxon_p: float
    """Two-sided signed-rank test of the differences (exact for small n without ties); NaN below two pairs."""
    poi: Interval
    """The paired probability of improvement: the share of seeds A wins, ties half."""


def _what(statistic: str, confidence: float, how: str = BOOTSTRAP) -> str:
    return f"{statistic}, {confidence:.0%} CI: {how}"


# ----------------------------------------------------------------------------- helpers


def check_curves(curves: pd.DataFrame, keys=("seed",)) -> pd.DataFrame:
    """Validate a tidy curve frame (one row per keys x step); duplicates would silently bias every mean."""
    missing = [c for c in CURVE_COLUMNS if c not in curves.columns]
    if missing:
        raise ValueError(f"curves lack column(s) {missing}; need {list(CURVE_COLUMNS)}")
    if curves.empty:
        raise ValueError("curves are empty")
    if curves.duplicated([*keys, "step"]).any():
        raise ValueError(f"curves have duplicate ({', '.join([*keys, 'step'])}) rows")
    return curves


def _wide(curves: pd.DataFrame) -> pd.DataFrame:
    """steps x seeds matrix of returns (NaN where a seed has no finite evaluation)."""
    check_curves(curves)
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


@dataclass(frozen=True)
class StepMean:
    """The seeds' evaluations at one step: their mean and population std (ddof=0), the one result type
    of a reading at a step (max_average_return, mean_at_step)."""

    step: int
    mean: float
    std: float
    n_seeds: int


def max_average_return(curves: pd.DataFrame) -> StepMean:
    """The TD3 paper's "max average return": best evaluation of the seed-averaged curve.

    Mean over seeds at each evaluation step, pick the step with the highest mean, and report
    the population std (ddof=0) across seeds at that same step. Only steps that every seed
    reached (with a finite value) are considered, so a seed that stopped early (diverged, or
    still running) cannot make a late step look better by dropping out of the average.
    """
    wide = _wide(curves)
    n_seeds = curves["seed"].nunique()
    common = wide.reindex(columns=sorted(curves["seed"].unique())).dropna(axis=0, how="any")
    if common.empty:
        raise ValueError("no evaluation step is shared by all seeds")
    means = common.mean(axis=1)
    best = means.idxmax()  # first maximum on ties: the earliest step
    return StepMean(int(best), float(means.loc[best]), float(common.loc[best].std(ddof=0)), int(n_seeds))


def mean_at_step(curves: pd.DataFrame, step: int) -> StepMean | None:
    """The seeds' mean and population std at `step`, or None unless every seed reached it (as
    max_average_return requires: a study in progress is not read on the few seeds that are ahead)."""
    seeds = curves["seed"].unique()
    at = curves[(curves["step"] == step) & np.isfinite(curves["mean_return"].astype(float))]
    if at.empty or at["seed"].nunique() < len(seeds):
        return None
    v = at["mean_return"].to_numpy(dtype=float)
    return StepMean(int(step), float(v.mean()), float(v.std(ddof=0)), int(len(v)))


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


def iqm_ci(x, confidence: float = CONFIDENCE, n_resamples: int = RESAMPLES, seed: int = 0) -> Interval:
    """IQM with a bootstrap CI over seeds (scipy.stats.bootstrap, BCa with percentile fallback).

    With fewer than two values there is nothing to resample, so the bounds are NaN (and the IQM
    itself NaN for an empty input).
    """
    x = _as_1d(x)
    point, what = iqm(x), _what("IQM over seeds", confidence)
    if x.size < 2:
        return Interval(point, float("nan"), float("nan"), what)
    lo, hi = _bootstrap((x,), _iqm_stat, confidence=confidence, n_resamples=n_resamples, seed=seed)
    return Interval(point, float(lo), float(hi), what)


def mean_ci(x, confidence: float = CONFIDENCE, n_resamples: int = RESAMPLES, seed: int = 0) -> Interval:
    """Mean over seeds with a bootstrap CI (BCa with percentile fallback); NaN bounds below two values.

    Non-finite values are dropped first.
    """
    x = _as_1d(x)
    x = x[np.isfinite(x)]
    what = _what("mean over seeds", confidence)
    if x.size == 0:
        return Interval(float("nan"), float("nan"), float("nan"), what)
    point = float(x.mean())
    if x.size < 2:
        return Interval(point, float("nan"), float("nan"), what)
    lo, hi = _bootstrap((x,), _mean_stat, confidence=confidence, n_resamples=n_resamples, seed=seed)
    return Interval(point, float(lo), float(hi), what)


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


def poi_ci(a, b, confidence: float = CONFIDENCE, n_resamples: int = POI_RESAMPLES, seed: int = 0) -> Interval:
    """PoI with a bootstrap CI, resampling the two groups independently (paired=False).

    BCa is tried first; on degenerate data (e.g. fully separated samples, where every
    resample gives PoI = 1 and BCa's acceleration is undefined) the percentile method is used,
    giving the zero-width interval. With fewer than two runs in either group the bounds are NaN,
    and with none (a comparison on seeds none of which pair) the PoI too.
    """
    a, b = _as_1d(a), _as_1d(b)
    nan = float("nan")
    what = _what("P(A > B) of random runs (rliable's PoI)", confidence, f"{BOOTSTRAP}, each group resampled alone")
    if a.size == 0 or b.size == 0:
        return Interval(nan, nan, nan, what)
    point = probability_of_improvement(a, b)
    if a.size < 2 or b.size < 2:
        return Interval(point, nan, nan, what)
    lo, hi = _bootstrap((a, b), _poi_stat, confidence=confidence, n_resamples=n_resamples, seed=seed, paired=False)
    return Interval(point, float(lo), float(hi), what)


# ----------------------------------------------------------------------------- paired by seed


def _paired_poi_stat(d, axis=-1):
    """P(A beats B on the same seed): the share of positive differences, ties counted half."""
    d = np.asarray(d, dtype=float)
    return (d > 0).mean(axis=axis) + 0.5 * (d == 0).mean(axis=axis)


def paired_difference(
    a, b, confidence: float = CONFIDENCE, n_resamples: int = RESAMPLES, seed: int = 0
) -> PairedDifference:
    """A - B paired by seed (a[i] and b[i] are one seed's two runs): what the study's design allows.

    Seed s of every method shares its initial actor, environment seeds and evaluation targets, so the
    seed's own luck (most of the spread between seeds on Reacher: which targets it draws) cancels in
    its difference. Both intervals resample seeds with their pairs kept together (BCa, percentile
    where BCa is undefined); bounds and p are NaN below two pairs.
    """
    a, b = _as_1d(a), _as_1d(b)
    if a.shape != b.shape:
        raise ValueError(f"paired samples differ in length: {a.size} and {b.size}")
    d = a - b
    n = int(d.size)
    nan = float("nan")
    how = f"{BOOTSTRAP}, pairs kept together"
    diff_what = _what("mean of A − B paired by seed", confidence, how)
    poi_what = _what("share of seeds A wins, ties half (paired PoI)", confidence, how)
    diff, poi = float(d.mean()) if n else nan, float(_paired_poi_stat(d)) if n else nan
    lo = hi = p_lo = p_hi = p = nan
    if n >= 2:
        kw = dict(confidence=confidence, n_resamples=n_resamples, seed=seed)
        lo, hi = _bootstrap((d,), _mean_stat, **kw)
        p_lo, p_hi = _bootstrap((d,), _paired_poi_stat, **kw)
        # All differences zero: no evidence either way (scipy refuses an all-zero sample).
        p = 1.0 if not np.any(d) else float(stats.wilcoxon(d, alternative="two-sided").pvalue)
    return PairedDifference(
        n=n,
        mean_a=float(a.mean()) if n else nan,
        mean_b=float(b.mean()) if n else nan,
        diff=Interval(diff, float(lo), float(hi), diff_what),
        won=int((d > 0).sum()),
        tied=int((d == 0).sum()),
        wilcoxon_p=p,
        poi=Interval(poi, float(p_lo), float(p_hi), poi_what),
    )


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


# A band: per evaluation step, the Interval of the mean over the seeds that reached it, as a frame's
# columns (point: mean, low: mean_lo, high: mean_hi) with how many seeds it averages, one row per step.
BAND_COLUMNS = ("step", "mean", "mean_lo", "mean_hi", "n_seeds")


def mean_ci_band(
    curves: pd.DataFrame, confidence: float = CONFIDENCE, n_resamples: int = BAND_RESAMPLES, seed: int = 0
) -> pd.DataFrame:
    """Bootstrap CI of the mean over seeds at each evaluation step, for shaded curve plots: a band
    (BAND_COLUMNS).

    Steps are grouped by how many seeds reached them and each group is bootstrapped in one
    vectorized scipy.stats.bootstrap call (fast: 100 steps x 10 seeds in a fraction of a
    second). Each step uses the seeds that reached it (n_seeds says how many). With one seed
    there is no spread to estimate: mean_lo = mean_hi = mean.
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
            "mean_lo": lo,
            "mean_hi": hi,
            "n_seeds": counts.astype(np.int64),
        }
    )
