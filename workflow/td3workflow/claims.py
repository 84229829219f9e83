"""The study's value findings as data: one entry per claim, the one list value_findings.verdicts reads.

A claim names the experiment it is read on, its predicate (on one row of what it reads: a measured
step or a cell at its final measurement) and the sentence it writes: how the sentence starts, the
numbers of each row (a format string of that row's columns) and its form, one of the functions below,
which reads the Evidence and says holds / does not hold / not measured. Adding a claim is one entry
in CLAIMS; the evidence it needs is computed for the experiments and methods the entries name
(value_findings.evidence).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd

from .valuestats import SETTLE_TOLERANCE, SETTLE_WINDOW

# The value experiments (config.yaml's names) and the methods the claims compare.
OVERESTIMATION, FIXED_POLICY, LEARNED_POLICY = "overestimation", "target_fixed_policy", "target_learned_policy"
TWIN_CRITICS, SINGLE_CRITIC = "td3", "ourddpg"


@dataclass(frozen=True)
class Evidence:
    """What the claims are read on (value_findings.evidence); each optional but the table."""

    table: pd.DataFrame
    """valuestats.findings of every value experiment: one row per cell at its final measurement."""
    by_step: pd.DataFrame | None = None
    """valuestats.mean_bias_by_step of the step claims' experiment (none: the final measurement alone)."""
    paired: pd.DataFrame | None = None
    """valuestats.paired_bias_by_step of the paired claim's experiment and methods."""
    settled: pd.DataFrame | None = None
    """valuestats.settling of the fixed-policy claim's runs."""


@dataclass(frozen=True)
class Claim:
    name: str
    """What it claims: how its sentence starts where not measured ('<name>: not measured.')."""
    experiment: str
    """The experiment whose runs it is read on."""
    holds: Callable
    """Its predicate, on one row (itertuples) of what it reads."""
    say: Callable[[Claim, Evidence], list[str]]
    """Its form, a function of this module: the sentences it writes from the evidence."""
    numbers: str
    """One row's numbers in its sentence: a format string of the row's columns."""
    subject: str = ""
    """How its sentence starts where measured, if not as its name (saying what the numbers are)."""
    methods: tuple[str, ...] = ()
    """The method whose bias it reads, or the two it compares (the first minus the second)."""
    tau: float | None = None
    """The target rate of the one cell it judges (in_one_cell)."""

    def sentences(self, evidence: Evidence) -> list[str]:
        return self.say(self, evidence)

    def start(self) -> str:
        return self.subject or self.name


def _cells(table: pd.DataFrame, experiment: str) -> pd.DataFrame:
    return table[table["experiment"] == experiment]


def _numbers(claim: Claim, rows: pd.DataFrame) -> str:
    return "; ".join(claim.numbers.format(**r._asdict()) for r in rows.itertuples())


def _word(rows: pd.DataFrame, ok: list[bool], one_step_plain: bool) -> str:
    """Holds at every measured step, at some ('holds at step 30,000 only') or at none. one_step_plain:
    of a single step say 'holds' / 'does not hold' (the step claims do; the paired claim never has)."""
    several = len(ok) > 1 or not one_step_plain
    if all(ok):
        return "holds at every measured step" if several else "holds"
    if not any(ok):
        return "does not hold at any measured step" if several else "does not hold"
    return "holds at step " + ", ".join(f"{r.step:,}" for r, k in zip(rows.itertuples(), ok) if k) + " only"


def _final_measurement_by_step(table: pd.DataFrame, experiment: str, method: str) -> pd.DataFrame:
    """A method's bias at its cell's final measurement as the one step of a by_step table (no CI)."""
    rows = _cells(table, experiment)
    rows = rows[rows["method"] == method]
    return pd.DataFrame(
        [
            {"method": r.method, "step": int(r.step), "bias": r.bias, "bias_lo": np.nan, "bias_hi": np.nan}
            | {"n_measured": r.n_measured, "n_overestimating": r.n_overestimating}
            for r in rows.itertuples()
            if np.isfinite(r.bias)
        ],
        columns=["method", "step", "bias", "bias_lo", "bias_hi", "n_measured", "n_overestimating"],
    )


def at_every_step(claim: Claim, ev: Evidence) -> list[str]:
    """The form of a claim about one method's bias: read at every step it was measured (ev.by_step, else
    the final measurement alone)."""
    (method,) = claim.methods
    by_step = ev.by_step
    if by_step is None or by_step.empty:
        by_step = _final_measurement_by_step(ev.table, claim.experiment, method)
    if not (by_step["method"] == method).any():
        return [f"{claim.name}: not measured."]
    mine = by_step[by_step["method"] == method].sort_values("step")
    word = _word(mine, [bool(claim.holds(r)) for r in mine.itertuples()], one_step_plain=True)
    return [f"{claim.start()}: {word} — {_numbers(claim, mine)}."]


def paired_at_every_step(claim: Claim, ev: Evidence) -> list[str]:
    """The form of a claim about two methods paired by seed, read at every step both were measured
    (ev.paired); nothing where it was not."""
    paired = ev.paired
    if paired is None or not len(paired):
        return []
    word = _word(paired, [bool(claim.holds(r)) for r in paired.itertuples()], one_step_plain=False)
    left = paired["left_out"].iloc[0] if "left_out" in paired and paired["left_out"].iloc[0] else ""
    return [f"{claim.start()}: {word} — {_numbers(claim, paired)}" + (f" (left out: {left})" if left else "") + "."]


def in_one_cell(claim: Claim, ev: Evidence) -> list[str]:
    """The form of a claim judged on the experiment's cell of target rate claim.tau, with every cell's
    numbers beside it."""
    cells = _cells(ev.table, claim.experiment)
    if not len(cells):
        return [f"{claim.name}: not measured."]
    judged = cells[np.isclose(cells["tau"].astype(float), claim.tau)]
    if len(judged):
        word = "holds" if claim.holds(next(judged.itertuples())) else "does not hold at this scale"
    else:
        word = f"not measured (no τ = {claim.tau:g} cell)"
    return [f"{claim.start()}: {word} — {_numbers(claim, cells)}."]


def converges_for_every_tau(claim: Claim, ev: Evidence) -> list[str]:
    """The form of the fixed-policy claim: no run diverged, every cell meets the predicate and every
    seed's critic has settled (ev.settled: its trend over the last SETTLE_WINDOW moves its estimate by
    at most SETTLE_TOLERANCE); then each seed's trend."""
    cells = _cells(ev.table, claim.experiment)
    if not len(cells):
        return [f"{claim.name}: not measured."]
    settled = ev.settled if ev.settled is not None and len(ev.settled) else None
    far = [r for r in cells.itertuples() if not claim.holds(r)]
    moving = {}
    if settled is not None:
        for tau, g in _cells(settled, claim.experiment).groupby("tau"):
            if (g["relative"] > SETTLE_TOLERANCE).any():
                moving[float(tau)] = g
    if cells["n_diverged"].sum():
        word = "does not hold (a run diverged)"
    elif far or moving:
        why = []
        if far:
            why.append("|bias| > |true value| at τ = " + ", ".join(f"{r.tau:g}" for r in far))
        if moving:
            why.append("still moving at τ = " + ", ".join(f"{tau:g}" for tau in sorted(moving)))
        word = "does not hold at this scale (" + "; ".join(why) + ")"
    else:
        word = "holds"
    out = [f"{claim.start()}: {word} — {_numbers(claim, cells)}."]
    if settled is not None:
        fixed = _cells(settled, claim.experiment).sort_values(["tau", "seed"])
        trend = "; ".join(
            f"τ={tau:g}: " + ", ".join(f"{c:+.3g}" for c in g["trend_change"])
            for tau, g in fixed.groupby("tau", sort=False)
        )
        first = fixed.iloc[0]
        span = f"{int(first.from_step):,} to {int(first.step):,}"
        out.append(f"Fixed-policy critics' trend from step {span}, per seed: {trend}.")
    return out


STEP_BIAS = "{step:,}: bias {bias:+.3g} [{bias_lo:+.3g}, {bias_hi:+.3g}], {n_overestimating}/{n_measured} seeds above"
CELL_DIVERGED = "τ={tau:g}: {n_diverged}/{n_seeds} diverged, bias {bias:+.3g}"

CLAIMS = [
    Claim(
        "Single critic overestimates (OurDDPG)",
        OVERESTIMATION,
        holds=lambda step: step.bias > 0,
        say=at_every_step,
        numbers=STEP_BIAS,
        methods=(SINGLE_CRITIC,),
    ),
    Claim(
        "Clipped double Q at or below the true value (TD3)",
        OVERESTIMATION,
        holds=lambda step: step.bias <= 0,
        say=at_every_step,
        numbers=STEP_BIAS,
        subject="Clipped double Q at or below the true value (TD3, min(Q1, Q2))",
        methods=(TWIN_CRITICS,),
    ),
    Claim(
        "TD3's estimate below OurDDPG's relative to each one's true value, paired by seed",
        OVERESTIMATION,
        # Lower where the paired CI lies below 0 (with 5 pairs no Wilcoxon p reaches 0.05: 2/32 at least).
        holds=lambda step: step.diff_hi < 0,
        say=paired_at_every_step,
        numbers="{step:,}: TD3 − OurDDPG {diff:+.3g} [{diff_lo:+.3g}, {diff_hi:+.3g}], TD3 lower on {won}/{n},"
        " |bias| smaller on {smaller_abs}/{n}, Holm p {holm_p:.3f}",
        subject="TD3's estimate below OurDDPG's relative to each one's true value, paired by seed (the bias"
        " difference's 95% bootstrap CI below 0; Wilcoxon with Holm over the steps beside it)",
        methods=(TWIN_CRITICS, SINGLE_CRITIC),
    ),
    Claim(
        "τ = 1 diverges with a learned policy",
        LEARNED_POLICY,
        holds=lambda cell: cell.n_diverged > 0,
        say=in_one_cell,
        numbers=CELL_DIVERGED,
        tau=1.0,
    ),
    Claim(
        "A fixed policy converges for every τ",
        FIXED_POLICY,
        # Within the true value's own magnitude of it: a critic 2.6e4 below a true value of -7.5 has not
        # diverged past the bound, nor converged.
        holds=lambda cell: abs(cell.bias) <= abs(cell.true_value),
        say=converges_for_every_tau,
        numbers=CELL_DIVERGED,
        subject="A fixed policy converges for every τ (no divergence, |bias| ≤ |true value|, and settled:"
        f" its trend over the last {SETTLE_WINDOW:.0%} of the run moves the estimate by at most"
        f" {SETTLE_TOLERANCE:.0%} of it on every seed)",
    ),
]


def reading(form: Callable) -> list[Claim]:
    """The claims of one form (what value_findings.evidence computes for)."""
    return [c for c in CLAIMS if c.say is form]


BY_NAME = {c.name: c for c in CLAIMS}
assert len(BY_NAME) == len(CLAIMS), "two claims of one name"
