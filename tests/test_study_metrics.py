"""The study's Table 3 readings beside the project's (workflow/tools/study_metrics.py), on a table small
enough to read by hand."""

from __future__ import annotations

import pandas as pd
import pytest
from workflow_support import tool

study_metrics = tool("study_metrics")


def test_readings_by_hand():
    # Two seeds, evaluations at 0, 10 and 20; seed 1's curve peaks at step 10.
    ev = pd.DataFrame(
        {
            "method": ["td3"] * 6,
            "seed": [0, 0, 0, 1, 1, 1],
            "step": [0, 10, 20, 0, 10, 20],
            "mean_return": [-10.0, -6.0, -5.0, -12.0, -2.0, -7.0],
        }
    )
    finals = pd.DataFrame(
        {"method": ["td3"] * 4, "seed": [0, 0, 1, 1], "episode": [0, 1, 0, 1], "return": [-4.0, -6.0, -3.0, -5.0]}
    )
    row = study_metrics.readings(ev, finals).iloc[0]
    assert row["seeds"] == 2
    # Mean curve: -11, -4, -6: the maximum -4 at step 10.
    assert row["max_average_return"] == pytest.approx(-4.0) and row["at_step"] == 10
    assert row["mean_over_all_evaluations"] == pytest.approx(-42.0 / 6)
    # All three evaluations are the last 10: seed 0 -7, seed 1 -7.
    assert row["last10_mean"] == pytest.approx(-7.0)
    # Per seed the mean of its episodes (-5, -4), then over seeds.
    assert row["final_evaluation"] == pytest.approx(-4.5)
    assert pd.isna(study_metrics.readings(ev).iloc[0]["final_evaluation"])
