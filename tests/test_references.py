"""The shipped reference CSVs load, validate, and reproduce the published summary numbers."""

import numpy as np
import pytest

from td3workflow import references, studystats

SHIPPED = references.DEFAULT_DIR


def test_shipped_references_load_with_types():
    df = references.load_references(SHIPPED)
    assert list(df.columns) == references.REFERENCE_COLUMNS
    assert set(zip(df.source, df.algorithm)) >= {("sfujim", "td3"), ("tianshou", "td3"), ("tianshou", "ddpg")}
    assert df["seed"].dtype == np.int64 and df["step"].dtype == np.int64
    assert df["mean_return"].dtype == np.float64
    # ten seeds per curve, each with the same evaluation schedule
    for _, g in df.groupby(["source", "algorithm", "env"]):
        assert g["seed"].nunique() == 10
        assert g.groupby("seed").size().nunique() == 1


def test_sfujim_curve_matches_readme_statistics():
    """README: 100k -4.63 (0.40), 500k -4.11 (0.52), max of mean curve -3.70 at 520k."""
    df = references.load_reference(SHIPPED / "sfujim_td3_reacher_v1.csv")
    assert len(df) == 10 * 201 and df["step"].max() == 1_000_000
    at = df.groupby("step")["mean_return"]
    mean, std = at.mean(), at.std(ddof=0)
    assert round(mean[100000], 2) == -4.63 and round(std[100000], 2) == 0.40
    assert round(mean[500000], 2) == -4.11 and round(std[500000], 2) == 0.52
    mar = studystats.max_average_return(df)
    assert mar.step == 520000 and round(mar.mean, 2) == -3.70


def test_tianshou_curves_match_readme_means_at_500k():
    for algo, expected in {"td3": -3.82, "ddpg": -4.18}.items():
        df = references.load_reference(SHIPPED / f"tianshou_{algo}_reacher_v2.csv")
        assert round(df[df.step == 500000]["mean_return"].mean(), 2) == expected


GOOD = "source,algorithm,env,seed,step,mean_return\nx,td3,Reacher-v2,0,0,-10.5\nx,td3,Reacher-v2,0,5000,-5.25\n"


@pytest.mark.parametrize(
    "name, text, problem",
    [
        ("missing_col.csv", GOOD.replace(",mean_return", ""), "missing column"),
        ("non_numeric.csv", GOOD.replace("-5.25", "oops"), "non-numeric"),
        ("bad_step.csv", GOOD.replace(",5000,", ",5k,"), "step"),
        ("empty.csv", "", "empty"),
        ("header_only.csv", GOOD.split("\n")[0] + "\n", "no rows"),
        ("duplicate.csv", GOOD + "x,td3,Reacher-v2,0,0,-9\n", "duplicate"),
    ],
)
def test_malformed_reference_rejected_naming_file(tmp_path, name, text, problem):
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(ValueError, match=problem) as info:
        references.load_reference(path)
    assert name in str(info.value)


def test_good_file_loads_and_directory_without_csvs_fails(tmp_path):
    (tmp_path / "ok.csv").write_text(GOOD)
    df = references.load_references(tmp_path)
    assert df["mean_return"].tolist() == [-10.5, -5.25]
    # A list of files (a rule's input) loads those files only.
    (tmp_path / "other.csv").write_text(GOOD.replace("-10.5", "-1.5"))
    assert references.load_references([tmp_path / "ok.csv"]).equals(df)
    (tmp_path / "other.csv").unlink()
    with pytest.raises(ValueError, match="no reference CSVs"):
        references.load_references(tmp_path / "nothing")
    (tmp_path / "bad.csv").write_text(GOOD.replace("td3", ""))
    with pytest.raises(ValueError, match="bad.csv"):
        references.load_references(tmp_path)


@pytest.mark.parametrize(
    "task, table1, at_1m",
    [("hopper", 3564.07, 3391), ("walker2d", 4682.82, 4413), ("halfcheetah", 9636.95, 9567)],
)
def test_authors_locomotion_curves_reproduce_their_table1(task, table1, at_1m):
    """The TD3 paper's Table 1 is the max average return of these curves (shared/reference README)."""
    df = references.load_reference(SHIPPED / f"sfujim_td3_{task}_v1.csv")
    assert df["seed"].nunique() == 10 and df["step"].max() == 1_000_000
    assert round(studystats.max_average_return(df).mean, 2) == pytest.approx(table1, abs=0.01)
    assert round(df[df.step == 1_000_000]["mean_return"].mean()) == at_1m


def test_each_task_gets_only_its_own_published_curves():
    """references.files_for_task (the workflow's reference input per task) keys files by task family."""
    shipped = sorted(SHIPPED.glob("*.csv"))
    for env, expected in {
        "Reacher-v5": {"sfujim_td3_reacher_v1.csv", "tianshou_td3_reacher_v2.csv", "tianshou_ddpg_reacher_v2.csv"},
        "Hopper-v5": {"sfujim_td3_hopper_v1.csv"},
        "Walker2d-v5": {"sfujim_td3_walker2d_v1.csv"},
        "Ant-v5": set(),
    }.items():
        mine = references.files_for_task(env, shipped)
        assert {p.name for p in mine} >= expected and (mine or not expected)
        refs = references.load_references(mine)  # an empty list: an empty table, no error
        assert {e.split("-v")[0] for e in refs["env"]} == ({env.split("-v")[0]} if mine else set())
