"""A run's final score: one function, final_score, and the three kinds the study reads.

- LAST_K, "last k evaluations": per seed the mean of its last k (10) evaluations, each seed at its
  own end. Table 3's score and the comparisons' (studystats on curves: seed, step, mean_return).
- FINAL_EVALUATION, "final evaluation": per seed the mean return of its final evaluation's episodes
  (td3core evaluate, the final table: seed, episode, return), the final actor on shared episodes.
- LAST_FRACTION, "last fraction of steps": per run the mean of its evaluations at step >= (1 -
  fraction) x its own last step, so a run that stopped early (diverged) is judged where it stopped;
  at least its last evaluation is used. The d x tau grid's score (valuestats.final_returns).

Each kind reads the table its name says, of one method unless `by` says which columns key a run.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from . import studystats

LAST_K, FINAL_EVALUATION, LAST_FRACTION = "last k evaluations", "final evaluation", "last fraction of steps"
KINDS = (LAST_K, FINAL_EVALUATION, LAST_FRACTION)
K = 10  # LAST_K's evaluations: Table 3's
FRACTION = 0.1  # LAST_FRACTION's share of a run's steps


def final_score(table: pd.DataFrame, kind: str, *, k: int = K, fraction: float = FRACTION, by="seed") -> pd.Series:
    """Each run's final score of `kind` (KINDS), a Series indexed by `by` (a column or a list of
    them; sorted). Non-finite evaluations are not read (LAST_K, LAST_FRACTION)."""
    if kind == LAST_K:
        return _last_k(table, k, by)
    if kind == FINAL_EVALUATION:
        return table.groupby(by)["return"].mean()
    if kind == LAST_FRACTION:
        return last_fraction_window(table, fraction, by).groupby(by, dropna=False)["mean_return"].mean()
    raise ValueError(f"no final score of kind {kind!r}: one of {list(KINDS)}")


def _last_k(curves: pd.DataFrame, k: int, by) -> pd.Series:
    if k < 1:
        raise ValueError(f"k must be >= 1, got {k}")
    studystats.check_curves(curves, [by] if isinstance(by, str) else list(by))
    finite = curves[np.isfinite(curves["mean_return"].astype(float))]
    # Each run's own last k evaluations, by step: runs of unequal length are compared at their own ends.
    return finite.sort_values("step").groupby(by)["mean_return"].apply(lambda s: s.iloc[-k:].mean()).sort_index()


def last_fraction_window(evaluations: pd.DataFrame, fraction: float = FRACTION, by="seed") -> pd.DataFrame:
    """The evaluations LAST_FRACTION averages: per run (by), the finite ones at step >= (1 - fraction)
    x the run's last step."""
    ev = evaluations[np.isfinite(pd.to_numeric(evaluations["mean_return"], errors="coerce").astype(float))]
    last = ev.groupby(by, dropna=False)["step"].transform("max")
    return ev[ev["step"] >= (1 - fraction) * last]
