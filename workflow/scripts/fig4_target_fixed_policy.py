"""Figure 4: critic-only training towards a fixed policy, per target update rate tau.

The actor is the final actor of a finished TD3 run (experiment actor_from, same seed) and never
changes, so every tau of a seed collects the same transitions and measures the same pairs: the
true value is one reference (black, pooled over tau) and the curves differ only by tau.
Panel a: average estimate min(Q1, Q2) over value_states replay pairs per tau, with the
true value; panel b: estimate - true value on the identical pairs. Mean over seeds, 95% band.
"""

import pandas as pd

import valueplots as vp


def make_figure(values: pd.DataFrame, runs: pd.DataFrame, png: str, pdf: str | None = None):
    taus = sorted(set(runs["tau"]) | set(values["tau"]), reverse=True)
    fig, (ax, bx) = vp.axes_row(
        2, ["average value estimate, fixed policy", "bias on identical pairs: estimate − true value"]
    )
    n_div, seen = 0, []
    for tau in taus:
        v, r = values[values["tau"] == tau], runs[runs["tau"] == tau]
        b = vp.kind_band(ax, v, "estimate_min", f"estimate, {vp.tau_label(tau)}", vp.tau_color(tau))
        seen.append(b["mean"] if b is not None else [])
        vp.bias_band(bx, v, vp.tau_label(tau), vp.tau_color(tau))
        n_div += vp.mark_divergence(ax, v, r, "estimate_min", vp.tau_color(tau))
    # One reference: the fixed policy's true value (seeds' runs pooled over tau; per seed the
    # transitions and measured pairs are the same for every tau).
    pooled = values[values["kind"] == "true_value"].groupby(["seed", "step"], as_index=False)["value"].mean()
    pooled["kind"] = "true_value"
    b = vp.kind_band(ax, pooled, "true_value", "true value of the fixed policy", "black", ls="--")
    seen.append(b["mean"] if b is not None else [])
    ax.set_ylabel("average value (discounted return)")
    bx.axhline(0, color="black", lw=0.8)
    bx.set_ylabel("estimate − true value")
    vp.maybe_symlog(ax, seen)
    vp.maybe_symlog(bx, [ln.get_ydata() for ln in bx.get_lines()])
    for a in (ax, bx):
        handles, _ = a.get_legend_handles_labels()
        if n_div and a is ax:
            handles.append(vp.divergence_legend_handle(n_div))
        if handles:
            a.legend(handles=handles, fontsize=7, loc="best")
    vp.steps_xlim((ax, bx), runs)
    vp.save(fig, png, pdf)


if __name__ == "__main__":
    vp.figure_job(snakemake, make_figure)  # noqa: F821 (snakemake script)
