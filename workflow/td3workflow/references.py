"""Load the published reference curves shipped in workflow/resources/reference/.

Files are tidy CSVs (``source, algorithm, env, seed, step, mean_return``) written by
make_reference_csvs.py. Loading validates them so that a damaged or hand-edited file fails
loudly, naming the file, instead of quietly skewing a comparison figure.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

REFERENCE_COLUMNS = ["source", "algorithm", "env", "seed", "step", "mean_return"]
TEXT_COLUMNS = ["source", "algorithm", "env"]
INT_COLUMNS = ["seed", "step"]
DEFAULT_DIR = Path(__file__).resolve().parents[1] / "resources" / "reference"
# The published numbers: Table 3 of the report "Reinforcement Learning Report for TD3 applied to the
# Reacher-v2 environment" (no authors named; CITATION.cff), "average return over 10 trials of 0.5
# million time steps" on Reacher-v2, for comparison. The report has no OurDDPG row.
STUDY_TABLE3 = {"td3": -6.4, "td3-cdq": -9.1, "td3-dp": -9.0, "td3-tps": -9.1, "ddpg": -7.0}


def load_reference(path) -> pd.DataFrame:
    """Read and validate one reference CSV; raise ValueError naming the file and the problem."""
    path = Path(path)
    name = path.name

    def fail(problem: str):
        raise ValueError(f"reference file {name} ({path}): {problem}")

    try:
        df = pd.read_csv(path, dtype={c: str for c in TEXT_COLUMNS})
    except pd.errors.EmptyDataError:
        fail("file is empty")
    except (OSError, pd.errors.ParserError) as exc:
        fail(f"cannot be read as CSV: {exc}")

    missing = [c for c in REFERENCE_COLUMNS if c not in df.columns]
    if missing:
        fail(f"missing column(s) {missing}; expected {REFERENCE_COLUMNS}")
    if df.empty:
        fail("has a header but no rows")

    for col in TEXT_COLUMNS:
        text = df[col].astype("string").str.strip()
        if text.isna().any() or (text == "").any():
            fail(f"column '{col}' has empty values")
        df[col] = text.astype(str)

    for col in INT_COLUMNS + ["mean_return"]:
        num = pd.to_numeric(df[col], errors="coerce")
        bad = num.isna() | ~np.isfinite(num.astype(float))
        if bad.any():
            row = int(np.flatnonzero(bad.to_numpy())[0])
            fail(f"column '{col}' has non-numeric or non-finite value {df[col].iloc[row]!r} (data row {row + 1})")
        if col in INT_COLUMNS:
            if (num != np.round(num)).any():
                fail(f"column '{col}' must hold integers")
            num = num.astype(np.int64)
        df[col] = num
    if (df["step"] < 0).any():
        fail("column 'step' has negative values")
    if df.duplicated(["source", "algorithm", "env", "seed", "step"]).any():
        fail("duplicate (source, algorithm, env, seed, step) rows")
    return df[REFERENCE_COLUMNS].reset_index(drop=True)


def files_for_task(env: str, files) -> list:
    """The reference files of one task, any version of it (Reacher-v1 and -v2 curves for Reacher-v5):
    file names carry the task family, e.g. sfujim_td3_hopper_v1.csv."""
    family = env.split("-v")[0].lower()
    return [f for f in files if f"_{family}_v" in Path(f).name]


def load_references(source=DEFAULT_DIR) -> pd.DataFrame:
    """Load and concatenate reference CSVs, sorted by name (for determinism): every *.csv in a
    directory, or a list of files (a rule's declared input: the workflow passes those)."""
    if not isinstance(source, (str, Path)):  # a rule's input: a task may have no published curves
        files = sorted(map(Path, source))
        if not files:
            return pd.DataFrame({c: pd.Series(dtype=object if c in TEXT_COLUMNS else float) for c in REFERENCE_COLUMNS})
        return pd.concat([load_reference(f) for f in files], ignore_index=True)
    files = sorted(Path(source).glob("*.csv"))
    if not files:
        raise ValueError(f"no reference CSVs in {source}")
    return pd.concat([load_reference(f) for f in files], ignore_index=True)
