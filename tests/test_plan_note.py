"""A comparison exhibit whose scale has a pre-registered family says, in the exhibit, when its Holm p
are not the plan's (comparison_tables.plan_note): a partial family, or comparisons beside it."""

from __future__ import annotations

import pandas as pd

from td3workflow import comparison_tables

PLAN = {"file": "PLAN.md", "compare": ["td3-cdq", "td3-dp", "ddpg"], "seeds": "0-9"}


def rows(**seeds_by_method) -> pd.DataFrame:
    """paired_comparisons rows: per method a final-evaluation row on its seeds and a last-10 row."""
    out = []
    for method, seeds in seeds_by_method.items():
        method = method.replace("_", "-")
        out += [
            {"method_b": method, "score": "final", "seed_set": "final", "seeds": seeds},
            {"method_b": method, "score": "last10", "seed_set": "all pairs", "seeds": seeds},
        ]
    return pd.DataFrame(out)


def test_no_plan_or_the_plans_family_exactly_says_nothing():
    full = rows(td3_cdq="0-9", td3_dp="0-9", ddpg="0-9")
    assert comparison_tables.plan_note(full, None) == ""
    assert comparison_tables.plan_note(full, PLAN) == ""


def test_a_partial_family_names_what_is_in_and_what_holm_is_over():
    note = comparison_tables.plan_note(rows(td3_cdq="0-1", ddpg="0-9"), PLAN, str.upper)
    assert note == (
        "Holm over the 2 comparisons here, not the plan's 3: 1 of the plan's 3 comparisons complete"
        " (seeds 0-9); TD3-CDQ on seeds 0-1 so far; TD3-DP not in. The plan's analysis (PLAN.md) runs"
        " once its family is in."
    )


def test_a_comparison_beside_the_plan_is_named():
    note = comparison_tables.plan_note(rows(td3_cdq="0-9", td3_dp="0-9", ddpg="0-9", ourddpg="0-9"), PLAN)
    assert note.startswith("Holm over the 4 comparisons here, not the plan's 3: 3 of the plan's 3 comparisons")
    assert "; ourddpg beside the plan." in note


def test_a_family_without_final_evaluations_is_not_complete():
    last10_only = rows(td3_cdq="0-9", td3_dp="0-9", ddpg="0-9")
    last10_only = last10_only[last10_only["score"] == "last10"]
    note = comparison_tables.plan_note(last10_only, PLAN)
    assert "0 of the plan's 3 comparisons complete" in note and "td3-cdq, td3-dp, ddpg not in" in note


def test_the_plans_comparisons_on_fewer_seeds_say_holm_is_over_the_seeds_in():
    note = comparison_tables.plan_note(rows(td3_cdq="0-9", td3_dp="0-1", ddpg="0-9"), PLAN, str.upper)
    assert note.startswith(
        "Holm over the 3 comparisons here, on the seeds each has, not the plan's 0-9: 2 of the plan's 3"
        " comparisons complete (seeds 0-9); TD3-DP on seeds 0-1 so far."
    )
