"""The paper scale's pre-registered analysis (docs/results/paper/PLAN.md), run once its runs are in.

    .venv/bin/python workflow/tools/table3_verdicts.py docs/results/paper/tables

Primary (confirmatory), as the plan fixes it: the score is each run's final evaluation (its final
actor on the 100 episodes every run shares); TD3's seed s pairs with the other method's seed s
(pairing.pair checks task, steps and evaluation protocol, and the final evaluations must be on the
same episodes); per comparison the mean of d_s = TD3 − method with its 95% BCa bootstrap interval
(pairs kept together, 10,000 resamples, seed 0), the seeds TD3 wins, and the two-sided exact
Wilcoxon signed-rank p; Holm over the plan's four comparisons (config.yaml's `scales.paper.plan`),
family-wise alpha 0.05. Verdicts: confirmed (Holm p < alpha, mean > 0), reversed (Holm p < alpha,
mean < 0), else not confirmed. Until every run of the four comparisons is in (seeds 0-9 of TD3 and
each method, each with its final evaluation, fp32, 500,000 steps) it names what is missing and
gives no verdict (exit 2): the plan's analysis runs once.

Secondary (no verdicts): 1, the study's two readings of Table 3 (study_metrics.py); 2, the same
paired test on the mean of the last 10 evaluations; 3, policy delay and target smoothing beside the
horizon scale's 45k findings; 5, OurDDPG against TD3, paired as above; 6, Figure 3 at 500k: the
single critic's bias (OurDDPG) against TD3's, paired by seed at each measured step. 5 and 6 say
"not in yet" until OurDDPG's seeds are in. 4 is the reference_comparison table.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import yaml
from scipy import stats

from td3core.config import parse_seeds, seed_spec
from td3workflow import comparison_tables, pairing, studystats, valuestats
from td3workflow.references import STUDY_TABLE3
from td3workflow.study_config import CONFIG

REPO = CONFIG.parent
HORIZON = REPO / "docs" / "results" / "horizon" / "tables" / "paired_comparisons.csv"
ALPHA, CONFIDENCE, N_RESAMPLES, BOOTSTRAP_SEED = 0.05, 0.95, 10_000, 0
REFERENCE = "td3"
SECONDARY = "ourddpg"  # secondary analyses 5 and 6
EXPERIMENT, VALUES_EXPERIMENT = "returns_table", "overestimation"  # Table 3's runs; Figure 3's
STEPS, PRECISION = 500_000, "fp32"


@dataclass(frozen=True)
class Plan:
    """The pre-registered family: TD3 against each of `compare` on `seeds`."""

    compare: list[str]
    seeds: list[int]

    @staticmethod
    def from_config(path: Path = CONFIG, scale: str = "paper") -> Plan:
        plan = yaml.safe_load(path.read_text())["scales"][scale]["plan"]
        return Plan(list(plan["compare"]), parse_seeds(str(plan["seeds"])))

    def hypothesis(self, method: str) -> str:
        return "H-" + method.removeprefix("td3-").upper()


@dataclass(frozen=True)
class Tables:
    """A scale's tidy tables of Table 3's runs (and Figure 3's values)."""

    evaluations: pd.DataFrame
    runs: pd.DataFrame
    final: pd.DataFrame
    values: pd.DataFrame | None
    value_runs: pd.DataFrame | None

    @staticmethod
    def read(folder: Path) -> Tables:
        def table(experiment, kind, required=True):
            path = folder / f"{experiment}_{kind}.csv"
            if not path.is_file():
                if required:
                    raise FileNotFoundError(f"{path}: no such table")
                return None
            return pd.read_csv(path)

        return Tables(
            table(EXPERIMENT, "evaluations"),
            table(EXPERIMENT, "runs"),
            table(EXPERIMENT, "final"),
            table(VALUES_EXPERIMENT, "values", required=False),
            table(VALUES_EXPERIMENT, "runs", required=False),
        )


def missing(tables: Tables, methods: list[str], seeds: list[int]) -> list[str]:
    """What the analysis of `methods` against TD3 on `seeds` lacks, in words (empty: all in)."""
    problems = []
    for method in [REFERENCE, *methods]:
        runs = tables.runs[tables.runs["method"] == method]
        have = set(runs["seed"].astype(int))
        finals = set(tables.final.loc[tables.final["method"] == method, "seed"].astype(int))
        lacking = [s for s in seeds if s not in have]
        no_final = [s for s in seeds if s in have and s not in finals]
        if lacking:
            problems.append(f"{method} lacks seed {seed_spec(lacking)}")
        if no_final:
            problems.append(f"{method} has no final evaluation of seed {seed_spec(no_final)}")
        off = runs[(runs["seed"].isin(seeds)) & ((runs["steps"] != STEPS) | (runs["precision"] != PRECISION))]
        for _, r in off.iterrows():
            problems.append(
                f"{method} seed {r['seed']}: {r['steps']} steps in {r['precision']}, not {STEPS} in {PRECISION}"
            )
    return problems


def _paired(tables: Tables, method: str, seeds: list[int], score: str) -> studystats.PairedDifference:
    """TD3 − method on `score` ('final' or 'last10'), paired by seed; an error where a pair does not."""
    pairs = pairing.pair(tables.runs, REFERENCE, method)
    unpaired = [s for s in seeds if s not in pairs.seeds]
    if unpaired:
        raise ValueError(f"td3 and {method} do not pair on seed {seed_spec(unpaired)}: {pairs.left_out()}")
    if score == "final":
        ours, theirs = (pairing.final_protocol(tables.final, m) for m in (REFERENCE, method))
        other = [s for s in seeds if ours[s] != theirs[s]]
        if other:
            raise ValueError(f"td3 and {method}: final evaluations on different episodes, seed {seed_spec(other)}")
    a, b = (comparison_tables.seed_scores(tables.evaluations, tables.final, m)[score] for m in (REFERENCE, method))
    d = studystats.paired_difference(
        a.reindex(seeds).to_numpy(float),
        b.reindex(seeds).to_numpy(float),
        confidence=CONFIDENCE,
        n_resamples=N_RESAMPLES,
        seed=BOOTSTRAP_SEED,
    )
    if np.isfinite(d.wilcoxon_p) and d.tied == 0:
        # The plan asks for the exact test: say so, rather than trust scipy's choice of method.
        exact = stats.wilcoxon(a.reindex(seeds) - b.reindex(seeds), method="exact").pvalue
        assert np.isclose(exact, d.wilcoxon_p), (exact, d.wilcoxon_p)
    return d


def verdict(diff: float, holm_p: float) -> str:
    """The plan's verdict on one hypothesis (TD3 − method > 0)."""
    if holm_p < ALPHA:
        return "confirmed" if diff > 0 else "reversed"
    return "not confirmed"


def comparisons(tables: Tables, plan: Plan, score: str = "final") -> pd.DataFrame:
    """One row per comparison of the plan: the paired numbers on `score` and Holm over the family."""
    rows = []
    for method in plan.compare:
        d = _paired(tables, method, plan.seeds, score)
        rows.append(
            {
                "hypothesis": plan.hypothesis(method),
                "method": method,
                "score": score,
                "seeds": seed_spec(plan.seeds),
                "n": d.n,
                "td3": d.mean_a,
                "other": d.mean_b,
                "diff": d.diff.point,
                "diff_lo": d.diff.low,
                "diff_hi": d.diff.high,
                "won": d.won,
                "wilcoxon_p": d.wilcoxon_p,
            }
        )
    out = pd.DataFrame(rows)
    out["holm_p"] = studystats.holm(out["wilcoxon_p"])
    return out


def primary(tables: Tables, plan: Plan) -> pd.DataFrame:
    """The plan's primary analysis with its verdicts; a ValueError naming what is missing until all is in."""
    lacking = missing(tables, plan.compare, plan.seeds)
    if lacking:
        raise ValueError("the plan's runs are not all in: " + "; ".join(lacking))
    out = comparisons(tables, plan, "final")
    out["verdict"] = [verdict(d, p) for d, p in zip(out["diff"], out["holm_p"])]
    return out


def _line(r, head: str) -> str:
    return (
        f"{head}: TD3 − {r['method']} {r['diff']:+.3f} [{r['diff_lo']:+.3f}, {r['diff_hi']:+.3f}] (95% BCa),"
        f" TD3 {r['td3']:.3f} vs {r['other']:.3f}, TD3 ahead on {r['won']}/{r['n']},"
        f" Wilcoxon p {r['wilcoxon_p']:.4f}, Holm p {r['holm_p']:.4f}"
    )


def secondary_lines(tables: Tables, plan: Plan, horizon: Path | None) -> list[str]:
    """Secondary analyses 1, 2, 3, 5 and 6, a line or a few each."""
    out = ["secondary 1: the study's readings (max average return; mean over all evaluations) against its Table 3"]
    for method, ev in tables.evaluations.groupby("method", sort=False):
        mar = studystats.max_average_return(ev)
        study = STUDY_TABLE3.get(method, float("nan"))
        out.append(
            f"  {method} (seeds {seed_spec(sorted(ev['seed'].unique()))}): {mar.mean:.2f} at {mar.step:,};"
            f" {ev['mean_return'].mean():.2f}; the study {study:.1f}"
        )
    out.append("secondary 2: the same paired test on the mean of the last 10 evaluations (Holm over the four)")
    out += ["  " + _line(r, r["hypothesis"]) for _, r in comparisons(tables, plan, "last10").iterrows()]
    if horizon is not None and horizon.is_file():
        h = pd.read_csv(horizon)
        h = h[(h["score"] == "final") & (h["seed_set"] == "final")].set_index("method_b")
        for method in ("td3-dp", "td3-tps"):
            if method in h.index and method in plan.compare:
                r = h.loc[method]
                out.append(
                    f"secondary 3: TD3 − {method} at 45k (horizon, seeds {r['seeds']}, final evaluation):"
                    f" {r['diff']:+.2f} [{r['diff_lo']:+.2f}, {r['diff_hi']:+.2f}]; at 500k: the primary line above"
                )
    lacking = missing(tables, [SECONDARY], plan.seeds)
    if lacking:
        out.append(f"secondary 5 and 6 (OurDDPG): not in yet ({'; '.join(lacking)})")
        return out
    d = _paired(tables, SECONDARY, plan.seeds, "final")
    out.append(
        f"secondary 5: TD3 − ourddpg {d.diff.point:+.3f} [{d.diff.low:+.3f}, {d.diff.high:+.3f}] (95% BCa),"
        f" TD3 ahead on {d.won}/{d.n}, Wilcoxon p {d.wilcoxon_p:.4f} (final evaluation; no Holm, no verdict)"
    )
    out += value_lines(tables)
    return out


def value_lines(tables: Tables) -> list[str]:
    """Secondary 6: OurDDPG's bias minus TD3's (estimate − true value), paired by seed, per measured step."""
    if tables.values is None or tables.value_runs is None:
        return ["secondary 6: no overestimation tables"]
    t = valuestats.paired_bias_by_step(tables.values, tables.value_runs, VALUES_EXPERIMENT, SECONDARY, REFERENCE)
    if t.empty:
        return ["secondary 6: OurDDPG's values are not in yet"]
    above = t[t["diff_lo"] > 0]
    out = [
        f"secondary 6: OurDDPG's bias − TD3's, paired by seed, at {len(t)} measured steps: its 95% interval above 0"
        f" at {len(above)} of them; OurDDPG's bias the higher on every seed at"
        f" {int((t['won'] == 0).sum())}"
    ]
    for step in sorted({int(t["step"].min()), 100_000, 250_000, int(t["step"].max())} & set(t["step"])):
        r = t[t["step"] == step].iloc[0]
        out.append(f"  step {step:,}: {r['diff']:+.2f} [{r['diff_lo']:+.2f}, {r['diff_hi']:+.2f}], n {r['n']}")
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("tables", type=Path, help="the paper scale's tables, e.g. docs/results/paper/tables")
    p.add_argument("--horizon", type=Path, default=HORIZON, help="the horizon scale's paired_comparisons.csv")
    a = p.parse_args(argv)
    plan = Plan.from_config()
    try:
        tables = Tables.read(a.tables)
        rows = primary(tables, plan)
    except (OSError, ValueError) as e:
        print(f"error: {a.tables}: {e}", file=sys.stderr)
        return 2
    print(f"primary: the final evaluation, seeds {seed_spec(plan.seeds)}, Holm over {len(rows)}, alpha {ALPHA}")
    for _, r in rows.iterrows():
        print(_line(r, f"{r['hypothesis']}: {r['verdict']}"))
    for line in secondary_lines(tables, plan, a.horizon):
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
