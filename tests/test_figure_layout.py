"""What a reader could misread in a figure (plotting.layout_problems, recorded in every saved PNG), and
what a curve figure's axis leaves out (plotting.clipped_note, written on the figure)."""

from __future__ import annotations

import pandas as pd

from td3workflow import plotting


def test_text_past_the_edge_and_twin_legend_labels_are_found(tmp_path):
    fig, ax = plotting.plt.subplots(figsize=(3, 2), constrained_layout=True)
    ax.plot([0, 1], [0, 1], label="TD3")
    ax.plot([0, 1], [1, 0], label="TD3")
    ax.legend()
    fig.text(0.9, 0.5, "a note far too long for this small canvas to hold")
    assert plotting.layout_problems(fig) == [
        "text past the canvas's edge: 'a note far too long for this small canvas to hold'",
        "legend entries share a label: 'TD3'",
    ]
    plotting.save(fig, str(tmp_path / "bad.png"))
    assert len(plotting.read_drawn(str(tmp_path / "bad.png"), plotting.LAYOUT_KEY)) == 2


def test_a_clean_figure_has_none(tmp_path):
    fig, ax = plotting.plt.subplots(figsize=(4, 3), constrained_layout=True)
    ax.plot([0, 1], [0, 1], label="TD3")
    ax.plot([0, 1], [1, 0], label="DDPG")
    ax.set_title("TD3 against DDPG")
    ax.legend()
    plotting.save(fig, str(tmp_path / "good.png"))
    assert plotting.read_drawn(str(tmp_path / "good.png"), plotting.LAYOUT_KEY) == []


def curves(method, returns) -> pd.DataFrame:
    return pd.DataFrame(
        [
            {"method": method, "seed": s, "step": i * 1000, "mean_return": r + 0.1 * s}
            for s in range(3)
            for i, r in enumerate(returns)
        ]
    )


def test_the_axis_does_not_let_one_methods_dips_decide_it_and_says_what_it_leaves_out():
    """TD3 starts at -40 and learns to about -4; DDPG sits near -9 with one dip to -60 at one step of
    30. The axis spans the learned range (the 5% quantile of each band's late low end), and the figure
    says that TD3's first steps and DDPG's dip run below it."""
    td3 = curves("td3", [-40.0, -20.0, -10.0] + [-4.0] * 27)
    ddpg = curves("ddpg", [-40.0] + [-9.0] * 20 + [-60.0] + [-9.0] * 8)
    ev = pd.concat([td3, ddpg], ignore_index=True)
    fig, ax = plotting.curve_figure(ev, plotting.method_groups(ev, ["td3", "ddpg"]), "t", marks=[("study", -6.4)])
    bottom, top = ax.get_ylim()
    assert -12 < bottom < -9 and -4 < top < -3  # neither -60 nor -40 decides the axis
    note = [t.get_text() for t in ax.texts]
    assert note == ["below the axis: TD3 to step 2,000 (lowest -39.9); DDPG at 2 of its steps (lowest -59.9)"]
    assert "study" in [t.get_text() for t in ax.get_legend().get_texts()]


def test_curves_on_unequal_seeds_say_the_comparison_is_partial():
    ev = pd.concat([curves("td3", [-5.0] * 10), curves("td3-cdq", [-5.0] * 10).query("seed < 2")])
    fig, ax = plotting.curve_figure(ev, plotting.method_groups(ev, ["td3", "td3-cdq"]), "t")
    assert [t.get_text() for t in ax.texts] == ["partial: TD3 on 3 seeds, TD3-CDQ on 2 seeds"]
    ev = curves("td3", [-5.0] * 10)
    fig, ax = plotting.curve_figure(ev, plotting.method_groups(ev, ["td3"]), "t")
    assert len(ax.texts) == 0
