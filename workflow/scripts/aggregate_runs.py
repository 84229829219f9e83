"""Tidy tables of one experiment from its run folders (each run's final evaluation is written beside it by its own job).

One experiment on one task (its runs with that env; the tables live in results/tables/<envdir>).
Outputs (one row per ...):
  evaluations: experiment x method x seed x evaluation step, with the run's parameters;
  values:      ... x measurement step x estimate kind (values.csv rows);
  runs:        run, with run.json flattened (config.*, versions.*, throughput, divergence);
  final:       ... x episode of the run's final evaluation (final_evaluation.csv; td3core.final_eval).
`method` is the method as the experiment names it (e.g. td3-dp); `run_method` the run that
served it (td3 with d = 1), so a figure labels curves by what it compares.

Extended from shipped tables (config tables_from; shipped_runs.py): the runs they hold are read
from them, as text, and the runs trained now from their folders; the union is sorted as a fresh
aggregation is, and every shipped row keeps its bytes (a table new runs add columns to gains
empty cells at the end of the old rows). A kind the shipped tables lack (the final evaluation of
runs from before it) has no rows for those runs. A run that another experiment's shipped tables
hold (cell shipped_from) is read from those: its rows' own cells as they are, its ids this
experiment's (the method as it names it, its grid fields), as if aggregated from its folder.
"""

import functools
import io
import json
import shutil
import sys
from pathlib import Path

import pandas as pd

from td3workflow import joblog, study_paths

ID_COLUMNS = ["experiment", "env", "method", "run_method", "tau", "d", "steps", "seed"]
KINDS = study_paths.TIDY_KINDS
# A cell's fields that are not id columns: where its run is, and where its rows come from.
CELL_ONLY = ("run_dir", "shipped", "shipped_from")
FINAL_FILE, FINAL_COLUMNS = "final_evaluation.csv", ["episode", "reset_seed", "return", "length"]


def flatten_run_json(info: dict) -> dict:
    row = {}
    for key, value in info.items():
        if isinstance(value, dict):
            for k, v in value.items():
                # Lists as "256,256"; an empty one (measure_every of a run measured at its end only) as "none".
                row[f"{key}.{k}"] = (",".join(map(str, v)) or "none") if isinstance(v, (list, tuple)) else v
        elif isinstance(value, list):  # trained_on: a list of records, kept whole as JSON
            row[key] = json.dumps(value)
        else:
            row[key] = value
    return row


def id_columns(cells: list[dict]) -> list[str]:
    """The id columns of an experiment's tables: an experiment's grid fields (study_grid.Cell.row)
    are id columns too, after d."""
    grid = [k for k in cells[0] if k not in ID_COLUMNS and k not in CELL_ONLY] if cells else []
    return ID_COLUMNS[:6] + grid + ID_COLUMNS[6:]


def sort_keys(kind: str, ids: list[str]) -> list[str]:
    """The order of a kind's rows: methods in the experiment's order, then parameters, seed and step."""
    grid = ids[6:-2]
    return {
        "evaluations": ["method", "tau", "d", *grid, "seed", "step"],
        "values": ["method", "tau", "d", *grid, "seed", "step", "kind"],
        "runs": ["method", "tau", "d", *grid, "seed"],
        "final": ["method", "tau", "d", *grid, "seed", "episode"],
    }[kind]


def _sorted(df: pd.DataFrame, keys: list[str], cells: list[dict]) -> pd.DataFrame:
    order = {name: i for i, name in enumerate(dict.fromkeys(m["method"] for m in cells))}

    def key(s: pd.Series) -> pd.Series:
        if s.name == "method":
            return s.map(order)
        numbers = pd.to_numeric(s, errors="coerce")  # text tables (shipped rows) sort as numbers
        return numbers if numbers.notna().all() else s

    return df.sort_values(keys, key=key, kind="stable").reset_index(drop=True)


@functools.cache
def _table_text(path: str) -> pd.DataFrame:
    return pd.read_csv(path, dtype=str, keep_default_na=False)


def held_rows(tables: dict, run_dir: str) -> dict[str, pd.DataFrame]:
    """One run's rows in another experiment's shipped tables ({kind: path}), less that experiment's id
    columns (those up to seed: ID_COLUMNS with its grid fields), as text. The run is found by run_dir
    in the runs table and its rows by the ids it has there (the values table has no run_dir), once
    even where that experiment shows it under two names."""
    runs = _table_text(tables["runs"])
    ids = list(runs.columns[: list(runs.columns).index("seed") + 1])
    key = runs.loc[runs["run_dir"] == run_dir, ids].iloc[0]
    held = {}
    for kind, path in tables.items():
        table = _table_text(path)
        rows = table[(table[ids] == key).all(axis=1)]
        held[kind] = rows.drop(columns=ids).reset_index(drop=True)
    return held


def aggregate(cells: list[dict]):
    evaluations, values, runs, finals = [], [], [], []
    ids_ = id_columns(cells)
    for m in cells:
        ids = {k: m[k] for k in ids_}
        if m.get("shipped_from"):  # another experiment's shipped tables hold the run
            held = held_rows(m["shipped_from"], m["run_dir"])
            evaluations.append(held["evaluations"].assign(**ids))
            values.append(held["values"].assign(**ids))
            runs += [{**row, **ids} for row in held["runs"].to_dict("records")]
            if "final" in held:
                finals.append(held["final"].assign(**ids))
            continue
        run_dir = Path(m["run_dir"])
        ev = pd.read_csv(run_dir / "evaluations.csv")
        evaluations.append(ev.assign(**ids, run_dir=m["run_dir"]))
        va = pd.read_csv(run_dir / "values.csv")
        values.append(va.assign(**ids))
        info = json.loads((run_dir / "run.json").read_text())
        # run.json's own method/seed label the run (run_method); the experiment's ids win.
        runs.append({**flatten_run_json(info), **ids, "run_dir": m["run_dir"]})
        if (run_dir / FINAL_FILE).exists():  # the final evaluation's rule (workflow/rules/final_evaluation.smk)
            fe = pd.read_csv(run_dir / FINAL_FILE, usecols=FINAL_COLUMNS)
            finals.append(fe.assign(**ids, run_dir=m["run_dir"]))

    def tidy(frames, first):
        df = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=first)
        rest = [c for c in df.columns if c not in first]
        return df[first + rest]

    tables = {
        "evaluations": tidy(evaluations, ids_ + ["step", "mean_return", "std_return"]),
        "values": tidy(values, ids_ + ["step", "kind", "value"]),
        "runs": tidy([pd.DataFrame(runs)] if runs else [], ids_ + ["run_dir"]),
        "final": tidy(finals, ids_ + FINAL_COLUMNS + ["run_dir"]),
    }
    # Methods keep the experiment's order; rows sorted for stable, diffable tables.
    return {kind: _sorted(df, sort_keys(kind, ids_), cells) for kind, df in tables.items()}


def _text(df: pd.DataFrame) -> pd.DataFrame:
    """A table as the text its CSV holds, cell for cell (so that rows read back write the same bytes)."""
    return pd.read_csv(io.StringIO(df.to_csv(index=False)), dtype=str, keep_default_na=False)


def _key(row: dict, ids: list[str]) -> tuple:
    """A run's ids, comparable between run parameters (numbers) and table text ('0.005')."""

    def norm(v):
        try:
            return float(v)
        except (TypeError, ValueError):
            return str(v)

    return tuple(norm(row[c]) for c in ids if c not in ("experiment", "env", "run_method"))


def union(kind: str, new: pd.DataFrame, shipped: Path | None, cells: list[dict]) -> str:
    """The CSV text of one kind: the shipped table's rows of the cells it holds, verbatim, and the new
    runs' rows, in the order a fresh aggregation gives."""
    ids = id_columns(cells)
    if shipped is None:
        return new.to_csv(index=False)
    text = shipped.read_text()
    old = pd.read_csv(io.StringIO(text), dtype=str, keep_default_na=False)
    wanted = {_key(m, ids) for m in cells if m.get("shipped")}
    keep = old.apply(lambda r: _key(r, ids) in wanted, axis=1) if len(old) else pd.Series([], dtype=bool)
    if len(new) == 0 and bool(keep.all()):
        return text  # nothing trained now: the shipped table as it is
    parts = [old[keep]] + ([_text(new)] if len(new) else [])
    both = pd.concat(parts, ignore_index=True).fillna("")  # columns only new runs have: empty for the old
    return _sorted(both, sort_keys(kind, ids), cells).to_csv(index=False)


if __name__ == "__main__":
    joblog.to_log(snakemake)  # noqa: F821 (snakemake script)
    cells = snakemake.params.cells  # noqa: F821
    shipped = snakemake.params.shipped  # noqa: F821 ({kind: path} of the shipped tables, where extending)
    new = aggregate([m for m in cells if not m.get("shipped")])
    for kind in KINDS:
        out = getattr(snakemake.output, kind)  # noqa: F821
        source = Path(shipped[kind]) if shipped.get(kind) else None
        if source and not any(not m.get("shipped") for m in cells):
            shutil.copyfile(source, out)  # a rebuild from shipped tables: byte for byte
            continue
        Path(out).write_text(union(kind, new[kind], source, cells))
    borrowed = sum(bool(m.get("shipped_from")) for m in cells)
    trained = sum(not m.get("shipped") for m in cells) - borrowed
    print(
        f"{len(cells)} runs: {trained} from run folders, {len(cells) - trained - borrowed} from shipped"
        f" tables" + (f", {borrowed} from other experiments' shipped tables" if borrowed else ""),
        file=sys.stderr,
    )
