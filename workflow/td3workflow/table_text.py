"""Tables as text: the exhibits' Markdown tables and intervals written out. Formatting only; what the
numbers are is computed elsewhere (studystats, comparison_tables, valuestats)."""

from __future__ import annotations

import numpy as np
import pandas as pd


def _cell(value, float_format: str, na: str) -> str:
    if value is None or (isinstance(value, float) and np.isnan(value)):
        return na
    if isinstance(value, (float, np.floating)):
        return float_format.format(value)
    # Pipes would split the cell; newlines would end the row.
    return str(value).replace("|", "\\|").replace("\n", " ")


def to_markdown(df: pd.DataFrame, path=None, float_format: str = "{:.2f}", na: str = "", note: str = "") -> str:
    """GitHub-style markdown table, hand-written so the `tabulate` package is not needed.

    Numeric columns are right-aligned; a note, if any, is a paragraph above the table. Returns the
    text; also writes it to ``path`` if given.
    """
    header = "| " + " | ".join(str(c) for c in df.columns) + " |"
    align = "|" + "|".join("---:" if pd.api.types.is_numeric_dtype(df[c]) else "---" for c in df.columns) + "|"
    body = [
        "| " + " | ".join(_cell(v, float_format, na) for v in row) + " |"
        for row in df.itertuples(index=False, name=None)
    ]
    text = (f"{note}\n\n" if note else "") + "\n".join([header, align, *body]) + "\n"
    if path is not None:
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(text)
    return text


def ci_text(row, name: str) -> str:
    """'+1.02 [+0.57, +1.82]': a row's `name` with its _lo/_hi CI ('' if not finite, no CI if one seed)."""
    v, lo, hi = row[name], row[f"{name}_lo"], row[f"{name}_hi"]
    if not np.isfinite(v):
        return ""
    return f"{v:+.2f} [{lo:+.2f}, {hi:+.2f}]" if np.isfinite(lo) else f"{v:+.2f}"


def write_decomposition(t: pd.DataFrame, lead: dict, csv: str, md: str, title: str, section: str, readings) -> None:
    """A valuestats.smoothing_decomposition table as CSV, and as Markdown: the `lead` columns (label:
    values), the decomposition's CIs and seeds, then `section` with one bullet per reading."""
    t.to_csv(csv, index=False)
    rows = list(t.iterrows())
    show = pd.DataFrame(
        {
            **lead,
            "bias [95% CI]": [ci_text(r, "bias") for _, r in rows],
            "smoothing gap [95% CI]": [ci_text(r, "smoothing_gap") for _, r in rows],
            "of it control cost": [ci_text(r, "smoothing_gap_ctrl") for _, r in rows],
            "residual = estimate − smoothed value": [ci_text(r, "residual") for _, r in rows],
            "min(Q1,Q2) − Q1": [ci_text(r, "cdq_min") for _, r in rows],
            "seeds": [f"{a}/{b}" for a, b in zip(t["n_measured"], t["n_seeds"])],
        }
    )
    lines = [
        f"# {title}",
        "",
        "bias = estimate − true value on identical replay pairs (estimate: min(Q1, Q2), Q for one critic);"
        " smoothing gap = value of the policy acting with target smoothing's clipped noise − true value"
        " (the fixed point of the smoothed target lies there); residual = estimate − that smoothed value."
        " Means over seeds, 95% bootstrap CI; seeds = measured/trained.",
        "",
        to_markdown(show, float_format="{:.2f}").rstrip("\n"),
        "",
        f"## {section}",
        "",
    ]
    lines += [f"- {r}" for r in readings]
    with open(md, "w", encoding="utf-8") as fh:
        fh.write("\n".join(lines) + "\n")
