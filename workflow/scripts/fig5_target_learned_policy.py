"""Figure 5: a learned policy (OurDDPG: one critic, no delay, no smoothing) per tau.

Panel a: average estimate Q over value_states replay pairs per tau (solid, 95% band) and the
true value of the current policy per tau (dashed, same colour); panel b: estimate - true value
on the identical pairs. A diverged run (|Q| above --divergence-bound, or non-finite) stopped at
its divergence step: a marker on the panel's top edge says when, its curve ends at its last
measurement, the band continues over the remaining seeds, and the y axis is symlog so the blow-up
stays readable. A label counts the runs of its τ that diverged and the seeds its line averages.
"""

import pandas as pd

from td3workflow import valueplots as vp
from td3workflow import valuestats


def make_figure(values: pd.DataFrame, runs: pd.DataFrame, png: str, pdf: str | None = None):
    fig, (ax, bx), cells = vp.per_tau(values, runs, "learned")
    n_div, seen = 0, []
    for tau, v, r in cells:
        color = vp.tau_color(tau)
        k = int(valuestats.divergence(r)["diverged"].sum())
        note = f" ({k} of {len(r)} runs diverged)" if k else ""
        b = vp.kind_band(ax, v, "estimate_q1", f"estimate, {vp.tau_label(tau)}{note}", color)
        seen.append(b["mean"] if b is not None else [])
        b = vp.kind_band(ax, v, "true_value", f"true value, {vp.tau_label(tau)}", color, ls="--", lw=1.1, fill=False)
        seen.append(b["mean"] if b is not None else [])
        vp.bias_band(bx, v, vp.tau_label(tau), color, estimate="estimate_q1_paired")
        n_div += vp.mark_divergence(ax, v, r, "estimate_q1", color)
        vp.mark_divergence(bx, _bias_as_kind(v), r, "bias", color)
    vp.finish_value_pair(fig, ax, bx, seen, runs, png, pdf, n_div, divergence_in_both=True)


def _bias_as_kind(v: pd.DataFrame) -> pd.DataFrame:
    """Per-seed bias as a pseudo kind 'bias', for the divergence markers of panel b."""
    out = []
    for (tau, _seed), g in v.groupby(["tau", "seed"]):
        b = valuestats.bias_curves(g, "estimate_q1_paired")
        out.append(b.rename(columns={"mean_return": "value"}).assign(tau=tau, kind="bias"))
    return pd.concat(out, ignore_index=True) if out else pd.DataFrame(columns=["seed", "step", "value", "tau", "kind"])


if __name__ == "__main__":
    vp.figure_job(snakemake, make_figure)  # noqa: F821 (snakemake script)
