"""Which runs of two methods pair by seed: checked from their runs table (run.json), not assumed.

Seed s of every method starts from the same initial actor, with the same environment seeds, and is
evaluated on the same episodes, so the study compares methods seed by seed. Two runs pair when they
share the seed, the task, the steps and the evaluation protocol (PROTOCOL). A pair trained in
different precisions or on different machine kinds still pairs (the seed's actor, environments and
targets are the same) and is noted, so that a reader sees it. Seeds that one method lacks, and runs
whose protocol differs, are named and left out: nothing drops a seed silently.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import pandas as pd

from .study_paths import seed_spec

# Columns of the runs table (aggregate_runs.py) two runs must agree on to pair, and their names.
PROTOCOL = {
    "env": "task",
    "steps": "steps",
    "config.eval_every": "eval_every",
    "config.eval_episodes": "eval_episodes",
    "config.start_steps": "start_steps",
}


@dataclass
class Pairs:
    """Method a's and method b's runs, seed by seed."""

    a: str
    b: str
    seeds: list[int]
    """The seeds that pair (both methods have them, under one protocol)."""
    only_a: list[int] = field(default_factory=list)
    """Seeds b lacks."""
    only_b: list[int] = field(default_factory=list)
    """Seeds a lacks."""
    mismatched: dict[int, str] = field(default_factory=dict)
    """Seeds left out because the two runs differ in PROTOCOL: seed -> what differs."""
    noted: dict[int, str] = field(default_factory=dict)
    """Seeds that pair although trained differently (precision, machine kind): seed -> how."""

    def left_out(self) -> str:
        """The seeds not compared and why, in words ('' when every seed pairs)."""
        parts = []
        if self.only_a:
            parts.append(f"{self.b} lacks seed {seed_spec(self.only_a)}")
        if self.only_b:
            parts.append(f"{self.a} lacks seed {seed_spec(self.only_b)}")
        parts += [f"seed {s}: {why}" for s, why in sorted(self.mismatched.items())]
        return "; ".join(parts)

    def notes(self) -> str:
        """Pairs trained in different precisions or on different machines ('' when none)."""
        groups: dict[str, list[int]] = {}
        for s, how in sorted(self.noted.items()):
            groups.setdefault(how, []).append(s)
        return "; ".join(f"seed {seed_spec(seeds)}: {how}" for how, seeds in groups.items())


def machines(run: pd.Series) -> str:
    """The machine kinds that trained a run (run.json's trained_on; its `cpu` for older runs)."""
    raw = run.get("trained_on")
    if isinstance(raw, str) and raw.startswith("["):
        names = dict.fromkeys(str(seg.get("machine")) for seg in json.loads(raw))
        return " + ".join(names)
    return str(run.get("cpu", "unknown"))


def _by_seed(runs: pd.DataFrame, method: str) -> dict[int, pd.Series]:
    mine = runs[runs["method"] == method]
    if mine["seed"].duplicated().any():
        dup = sorted(mine.loc[mine["seed"].duplicated(), "seed"].astype(int))
        raise ValueError(f"runs: {method} has more than one run of seed {seed_spec(dup)}: which would pair?")
    return {int(r["seed"]): r for _, r in mine.iterrows()}


def pair(runs: pd.DataFrame, a: str, b: str) -> Pairs:
    """The pairs of methods a and b in a runs table (one row per run: method, seed, PROTOCOL columns)."""
    ra, rb = _by_seed(runs, a), _by_seed(runs, b)
    out = Pairs(a, b, [], sorted(set(ra) - set(rb)), sorted(set(rb) - set(ra)))
    for s in sorted(set(ra) & set(rb)):
        x, y = ra[s], rb[s]
        diffs = [
            f"{name} {x[col]} ({a}) vs {y[col]} ({b})"
            for col, name in PROTOCOL.items()
            if col in runs.columns and str(x[col]) != str(y[col])
        ]
        if diffs:
            out.mismatched[s] = ", ".join(diffs)
            continue
        out.seeds.append(s)
        how = []
        if "precision" in runs.columns and str(x["precision"]) != str(y["precision"]):
            how.append(f"precision {x['precision']} ({a}) vs {y['precision']} ({b})")
        if ("trained_on" in runs.columns or "cpu" in runs.columns) and machines(x) != machines(y):
            how.append(f"trained on {machines(x)} ({a}) vs {machines(y)} ({b})")
        if how:
            out.noted[s] = ", ".join(how)
    return out


def final_protocol(final: pd.DataFrame, method: str) -> dict[int, tuple]:
    """Per seed of a method with a final evaluation, its episodes' reset seeds (what makes two final
    evaluations comparable: the same episodes, hence the same targets)."""
    mine = final[final["method"] == method] if len(final) else final
    return {int(s): tuple(g.sort_values("episode")["reset_seed"]) for s, g in mine.groupby("seed")} if len(mine) else {}
