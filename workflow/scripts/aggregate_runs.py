"""Tidy tables of one experiment from its run folders (the only script that reads run folders).

One experiment on one task (its runs with that env; the tables live in results/tables/<envdir>).
Outputs (one row per ...):
  evaluations: experiment x method x seed x evaluation step, with the run's parameters;
  values:      ... x measurement step x estimate kind (values.csv rows);
  runs:        run, with run.json flattened (config.*, versions.*, throughput, divergence).
`method` is the method as the experiment names it (e.g. td3-dp); `run_method` the run that
served it (td3 with d = 1), so a figure labels curves by what it compares.
"""

import json
import sys
from pathlib import Path

import pandas as pd

import joblog

ID_COLUMNS = ["experiment", "env", "method", "run_method", "tau", "d", "steps", "seed"]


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


def aggregate(members: list[dict]):
    evaluations, values, runs = [], [], []
    # An experiment's grid fields (study_grid.Member.row) are id columns too, after d.
    grid = [k for k in members[0] if k not in ID_COLUMNS and k != "run_dir"] if members else []
    id_columns = ID_COLUMNS[:6] + grid + ID_COLUMNS[6:]
    for m in members:
        ids = {k: m[k] for k in id_columns}
        run_dir = Path(m["run_dir"])
        ev = pd.read_csv(run_dir / "evaluations.csv")
        evaluations.append(ev.assign(**ids, run_dir=m["run_dir"]))
        va = pd.read_csv(run_dir / "values.csv")
        values.append(va.assign(**ids))
        info = json.loads((run_dir / "run.json").read_text())
        # run.json's own method/seed label the run (run_method); the experiment's ids win.
        runs.append({**flatten_run_json(info), **ids, "run_dir": m["run_dir"]})

    def tidy(frames, first):
        df = pd.concat(frames, ignore_index=True)
        rest = [c for c in df.columns if c not in first]
        return df[first + rest]

    ev = tidy(evaluations, id_columns + ["step", "mean_return", "std_return"])
    va = tidy(values, id_columns + ["step", "kind", "value"]) if values else pd.DataFrame()
    # Methods keep the experiment's order; rows sorted for stable, diffable tables.
    order = {name: i for i, name in enumerate(dict.fromkeys(m["method"] for m in members))}
    sort = lambda df, keys: df.sort_values(
        keys, key=lambda s: s.map(order) if s.name == "method" else s, kind="stable"
    ).reset_index(drop=True)
    return (
        sort(ev, ["method", "tau", "d", *grid, "seed", "step"]),
        sort(va, ["method", "tau", "d", *grid, "seed", "step", "kind"]),
        sort(tidy([pd.DataFrame(runs)], id_columns + ["run_dir"]), ["method", "tau", "d", *grid, "seed"]),
    )


if __name__ == "__main__":
    joblog.to_log(snakemake)  # noqa: F821 (snakemake script)
    ev, va, runs = aggregate(snakemake.params.members)  # noqa: F821
    ev.to_csv(snakemake.output.evaluations, index=False)  # noqa: F821
    va.to_csv(snakemake.output.values, index=False)  # noqa: F821
    runs.to_csv(snakemake.output.runs, index=False)  # noqa: F821
    print(f"{len(runs)} runs, {len(ev)} evaluations, {len(va)} value rows", file=sys.stderr)
