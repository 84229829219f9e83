"""The live view: TensorBoard event files in each run folder, read back with TensorBoard's own reader."""

import csv

import pytest
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
from train_cli import train_cli as run

MEASURE = ["--measure-every", "400", "--measure-final", "true", "--value-states", "100"]
MEASURE += ["--true-value-rollouts", "8", "--true-value-horizon", "30"]


def scalars(run_dir, tag):
    """[(step, value)] of one tag, as TensorBoard shows it (every event file of the folder)."""
    events = EventAccumulator(str(run_dir / "tensorboard"))
    events.Reload()
    return [(e.step, e.value) for e in events.Scalars(tag)]


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


@pytest.mark.slow  # trains
def test_a_run_shows_its_evaluations_values_and_speed_in_tensorboard(tmp_path):
    out = tmp_path / "run"
    run(out, "--total-steps", "1000", "--seed", "2", *MEASURE)
    evals = [(int(r["step"]), float(r["mean_return"])) for r in rows(out / "evaluations.csv")]
    shown = scalars(out, "eval/mean_return")
    assert [s for s, _ in shown] == [s for s, _ in evals] == [0, 500, 1000]
    assert [v for _, v in shown] == pytest.approx([v for _, v in evals], rel=1e-6)  # float32 in the events
    values = [r for r in rows(out / "values.csv") if r["kind"] == "true_value"]
    assert [s for s, _ in scalars(out, "value/true_value")] == [int(r["step"]) for r in values] == [400, 800, 1000]
    est = {int(r["step"]): float(r["value"]) for r in rows(out / "values.csv") if r["kind"] == "estimate_min_paired"}
    bias = dict(scalars(out, "value/bias"))
    assert bias[1000] == pytest.approx(est[1000] - float(values[-1]["value"]), rel=1e-5, abs=1e-6)
    assert [s for s, _ in scalars(out, "value/true_value_smoothed")] == [1000]  # the last step's extra rollouts
    assert all(v > 0 for _, v in scalars(out, "speed/member_steps_per_s"))

    # Trained again from step 0 (its run files deleted): the old events go, every step shows once.
    for name in ("run.json", "evaluations.csv", "values.csv"):
        (out / name).unlink()
    run(out, "--total-steps", "1000", "--seed", "2", *MEASURE)
    assert [s for s, _ in scalars(out, "eval/mean_return")] == [0, 500, 1000]


@pytest.mark.slow  # trains
def test_a_group_writes_one_view_per_member_and_no_live_view_writes_none(tmp_path):
    run(tmp_path / "g" / "seed{seed}", "--seeds", "0-1", "--total-steps", "600")
    for seed in (0, 1):
        evals = [float(r["mean_return"]) for r in rows(tmp_path / "g" / f"seed{seed}" / "evaluations.csv")]
        assert [v for _, v in scalars(tmp_path / "g" / f"seed{seed}", "eval/mean_return")] == pytest.approx(evals)
    run(tmp_path / "quiet", "--total-steps", "300", "--no-live-view")
    assert (tmp_path / "quiet" / "run.json").exists() and not (tmp_path / "quiet" / "tensorboard").exists()
