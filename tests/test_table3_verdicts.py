"""The paper scale's pre-registered analysis (workflow/tools/table3_verdicts.py, PLAN.md's rules):
on synthetic tables made complete from the shipped TD3 and DDPG runs, with differences whose exact
Wilcoxon p and Holm adjustment are known, and on the shipped tables themselves."""

from __future__ import annotations

import itertools
import re

import numpy as np
import pandas as pd
import pytest
from workflow_support import REPO, tool

PAPER = REPO / "docs" / "results" / "paper" / "tables"
READING = REPO / "docs" / "results" / "paper" / "README.md"
SEEDS = list(range(10))
# TD3 − method on seed s, as built below: 0.1 (s + 1) with a sign per seed.
SIGNS = {"td3-cdq": [+1] * 10, "td3-dp": [-1] * 10, "td3-tps": [(-1) ** s for s in SEEDS]}


def exact_wilcoxon(d) -> float:
    """Two-sided exact signed-rank p by enumerating all 2^n sign patterns (distinct |d|, no zeros)."""
    ranks = np.argsort(np.argsort(np.abs(d))) + 1
    w = ranks[np.asarray(d) > 0].sum()
    null = [sum(r for r, s in zip(ranks, signs) if s) for signs in itertools.product((0, 1), repeat=len(d))]
    mean = ranks.sum() / 2
    return float(np.mean([abs(x - mean) >= abs(w - mean) for x in null]))


def write_tables(folder, drop=None):
    """The shipped returns_table tables with TD3-CDQ, TD3-DP and TD3-TPS made from TD3's runs: seed s
    scores TD3's score minus SIGNS[m][s] x 0.1 (s + 1) on every evaluation and final episode.
    drop: (method, seed, table) rows to leave out."""
    tables = {k: pd.read_csv(PAPER / f"returns_table_{k}.csv") for k in ("runs", "final", "evaluations")}
    column = {"final": "return", "evaluations": "mean_return"}
    for kind, t in tables.items():
        td3 = t[t["method"] == "td3"]
        keep = t[t["method"].isin(["td3", "ddpg"])]
        made = []
        for method, signs in SIGNS.items():
            m = td3.copy()
            m["method"] = m["run_method"] = method
            if kind in column:
                m[column[kind]] = m[column[kind]] - m["seed"].map(lambda s: signs[s] * 0.1 * (s + 1))  # noqa: B023
            made.append(m)
        out = pd.concat([keep, *made], ignore_index=True)
        if drop is not None and drop[2] == kind:
            out = out[~((out["method"] == drop[0]) & (out["seed"] == drop[1]))]
        out.to_csv(folder / f"returns_table_{kind}.csv", index=False)
    return folder


def test_the_plans_rules_on_known_differences(tmp_path):
    """TD3 − TD3-CDQ is +0.1 (s + 1) on every seed (exact p 2/1024), TD3 − TD3-DP the same negated,
    TD3 − TD3-TPS alternates in sign; DDPG is the shipped DDPG (TD3 ahead on 10/10). Holm over the four:
    the three smallest p are equal, 2/1024, and adjust to 4 x 2/1024; TD3-TPS's is not significant."""
    tv = tool("table3_verdicts")
    tables = tv.Tables.read(write_tables(tmp_path))
    got = tv.primary(tables, tv.Plan.from_config()).set_index("method")
    assert list(got.index) == ["td3-cdq", "td3-dp", "td3-tps", "ddpg"]
    assert list(got["hypothesis"]) == ["H-CDQ", "H-DP", "H-TPS", "H-DDPG"]
    assert dict(got["verdict"]) == {
        "td3-cdq": "confirmed",
        "td3-dp": "reversed",
        "td3-tps": "not confirmed",
        "ddpg": "confirmed",
    }
    assert got.loc["td3-cdq", "diff"] == pytest.approx(0.55) and got.loc["td3-dp", "diff"] == pytest.approx(-0.55)
    assert (got.loc["td3-cdq", "won"], got.loc["td3-dp", "won"], got.loc["td3-tps", "won"]) == (10, 0, 5)
    for m in ("td3-cdq", "td3-dp", "ddpg"):
        assert got.loc[m, "wilcoxon_p"] == pytest.approx(2 / 1024)
        assert got.loc[m, "holm_p"] == pytest.approx(4 * 2 / 1024)
    tps = [SIGNS["td3-tps"][s] * 0.1 * (s + 1) for s in SEEDS]
    assert got.loc["td3-tps", "wilcoxon_p"] == pytest.approx(exact_wilcoxon(tps))
    assert got.loc["td3-tps", "holm_p"] == pytest.approx(min(1.0, got.loc["td3-tps", "wilcoxon_p"]))
    # The interval is the plan's: it holds the mean, and for a constant-sign difference excludes 0.
    assert got.loc["td3-cdq", "diff_lo"] > 0 and got.loc["td3-cdq", "diff_lo"] < 0.55 < got.loc["td3-cdq", "diff_hi"]


@pytest.mark.parametrize(
    ("drop", "named"),
    [
        (("td3-dp", 3, "runs"), "td3-dp lacks seed 3"),
        (("td3-tps", 7, "final"), "td3-tps has no final evaluation of seed 7"),
        (("td3", 0, "final"), "td3 has no final evaluation of seed 0"),
    ],
)
def test_an_incomplete_family_gives_no_verdict_and_names_what_is_missing(tmp_path, drop, named, capsys):
    tv = tool("table3_verdicts")
    write_tables(tmp_path, drop=drop)
    assert tv.main([str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert named in err and "confirmed" not in err


def test_runs_in_another_precision_are_named(tmp_path, capsys):
    tv = tool("table3_verdicts")
    write_tables(tmp_path)
    runs = pd.read_csv(tmp_path / "returns_table_runs.csv")
    runs.loc[(runs["method"] == "td3-cdq") & (runs["seed"] == 4), "precision"] = "bf16"
    runs.to_csv(tmp_path / "returns_table_runs.csv", index=False)
    assert tv.main([str(tmp_path)]) == 2
    assert "td3-cdq seed 4: 500000 steps in bf16, not 500000 in fp32" in capsys.readouterr().err


def test_the_command_prints_each_verdict_and_the_secondaries(tmp_path, capsys):
    tv = tool("table3_verdicts")
    write_tables(tmp_path)
    assert tv.main([str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert re.search(r"^H-CDQ: confirmed: TD3 − td3-cdq \+0\.550 ", out, re.M)
    assert re.search(r"^H-DP: reversed: TD3 − td3-dp -0\.550 ", out, re.M)
    assert "secondary 2:" in out and "secondary 5 and 6 (OurDDPG): not in yet (ourddpg lacks seed 0-9)" in out


def test_ourddpgs_secondaries_once_it_is_in(tmp_path):
    """Secondary 5 and 6 with an OurDDPG made from TD3: its final evaluation 1 lower on every seed,
    its estimate (min(Q1, Q2) on the paired states) 2 + s higher at every measured step, so its bias
    minus TD3's is 2 + s, above 0 on every seed at every step."""
    tv = tool("table3_verdicts")
    write_tables(tmp_path)
    for kind, column, shift in (("final", "return", -1.0), ("runs", None, 0.0), ("evaluations", "mean_return", -1.0)):
        path = tmp_path / f"returns_table_{kind}.csv"
        t = pd.read_csv(path)
        ours = t[t["method"] == "td3"].assign(method="ourddpg", run_method="ourddpg")
        if column:
            ours[column] = ours[column] + shift
        pd.concat([t, ours]).to_csv(path, index=False)
    for kind in ("values", "runs"):
        t = pd.read_csv(PAPER / f"overestimation_{kind}.csv")
        ours = t[t["method"] == "td3"].assign(method="ourddpg", run_method="ourddpg")
        if kind == "values":
            estimate = ours["kind"] == "estimate_min_paired"
            ours.loc[estimate, "value"] = ours.loc[estimate, "value"] + 2.0 + ours.loc[estimate, "seed"]
        pd.concat([t, ours]).to_csv(tmp_path / f"overestimation_{kind}.csv", index=False)
    tables = tv.Tables.read(tmp_path)
    lines = tv.secondary_lines(tables, tv.Plan.from_config(), None)
    five = next(x for x in lines if x.startswith("secondary 5:"))
    assert five.startswith("secondary 5: TD3 − ourddpg +1.000 ") and "TD3 ahead on 10/10" in five
    six = next(x for x in lines if x.startswith("secondary 6:"))
    steps = pd.read_csv(PAPER / "overestimation_values.csv")["step"].nunique()
    assert f"at {steps} measured steps: its 95% interval above 0 at {steps} of them" in six
    assert six.endswith(f"higher on every seed at {steps}")
    assert any(x.startswith("  step 500,000: +6.50 [") for x in lines)  # the mean of 2 + s over seeds 0-9


def test_on_the_shipped_tables_the_reading_holds_what_the_tool_gives(capsys):
    """Until the plan's runs are all in, the tool refuses, naming exactly the seeds each method lacks
    (counted here from the runs table), and the reading states no verdict; once they are, the
    reading's verdict of each hypothesis is the tool's."""
    tv = tool("table3_verdicts")
    runs = pd.read_csv(PAPER / "returns_table_runs.csv")
    plan = tv.Plan.from_config()
    lacking = {
        m: [s for s in SEEDS if s not in set(runs.loc[runs["method"] == m, "seed"])] for m in ["td3", *plan.compare]
    }
    rc = tv.main([str(PAPER)])
    captured = capsys.readouterr()
    reading = READING.read_text()
    if any(lacking.values()):
        assert rc == 2
        for m, seeds in lacking.items():
            if seeds:
                assert f"{m} lacks seed {tv.seed_spec(seeds)}" in captured.err
        assert not re.search(r"\*\*H-(CDQ|DP|TPS|DDPG)\*\*: (confirmed|reversed|not confirmed)", reading)
        return
    assert rc == 0
    for hypothesis, verdict in re.findall(r"^(H-[A-Z]+): ([a-z ]+?): ", captured.out, re.M):
        assert f"**{hypothesis}**: {verdict}" in reading
