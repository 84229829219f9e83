"""Figure 4: critic-only training towards a fixed policy, per target update rate tau.

The actor is the final actor of a finished TD3 run (experiment actor_from, same seed) and never
changes, so every tau of a seed collects the same transitions and measures the same pairs: the
true value is one reference (black, pooled over tau) and the curves differ only by tau.
Panel a: average estimate min(Q1, Q2) over value_states replay pairs per tau, with the
true value, and at the last step the value of the policy acting with target smoothing's noise
(the smoothed target's fixed point, a star); panel b: estimate - true value on the identical
pairs. Mean over seeds, 95% band.
"""

import numpy as np
import pandas as pd

from td3workflow import valueplots as vp
from td3workflow import valuestats


def pooled(values: pd.DataFrame, kind: str) -> pd.DataFrame:
    """A policy value per seed and step, pooled over tau: per seed the transitions and measured pairs
    are the same for every tau, so the fixed policy's values are too."""
    p = values[values["kind"] == kind].groupby(["seed", "step"], as_index=False)["value"].mean()
    return p.assign(kind=kind)


def make_figure(values: pd.DataFrame, runs: pd.DataFrame, png: str, pdf: str | None = None):
    fig, (ax, bx), cells = vp.per_tau(values, runs, "fixed")
    n_div, seen = 0, []
    for tau, v, r in cells:
        b = vp.kind_band(ax, v, "estimate_min", f"estimate, {vp.tau_label(tau)}", vp.tau_color(tau))
        seen.append(b["mean"] if b is not None else [])
        vp.bias_band(bx, v, vp.tau_label(tau), vp.tau_color(tau))
        n_div += vp.mark_divergence(ax, v, r, "estimate_min", vp.tau_color(tau))
    # One reference: the fixed policy's true value.
    b = vp.kind_band(
        ax, pooled(values, valuestats.TRUE), valuestats.TRUE, "true value of the fixed policy", "black", ls="--"
    )
    seen.append(b["mean"] if b is not None else [])
    # Where TD3's target leads a critic: the value of the policy acting with target smoothing's
    # noise (the smoothed Bellman target's fixed point), measured at the last step.
    smoothed = pooled(values, valuestats.SMOOTHED)
    if len(smoothed):
        s = valuestats.band(smoothed, valuestats.SMOOTHED)
        err = np.nan_to_num([s["mean"] - s["mean_lo"], s["mean_hi"] - s["mean"]])  # no CI from one seed
        label = f"value with target smoothing's noise (n={int(s['n_seeds'].max())} seeds)"
        ax.errorbar(s["step"], s["mean"], yerr=err, fmt="*", color="black", ms=9, capsize=3, label=label)
        seen.append(s["mean"])
    vp.finish_value_pair(fig, ax, bx, seen, runs, png, pdf, n_div, divergence_in_both=False)


if __name__ == "__main__":
    vp.figure_job(snakemake, make_figure)  # noqa: F821 (snakemake script)
