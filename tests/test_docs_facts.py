"""Facts the documentation states that a user plans by, checked against the code: each scale's run
count, the exhibits the workflow builds, and a scale's cost, stated in one place (docs/performance.md)."""

from __future__ import annotations

import re

from workflow_support import REPO

from td3workflow import exhibits, study_config


def test_the_scales_tables_state_the_runs_the_config_expands_to(presets):
    """README's and docs/workflow.md's tables of scales: each scale's run count is the cost model's."""
    from td3workflow import cost

    for doc in ("README.md", "docs/workflow.md"):  # | `scale` | what | runs | ...
        rows = re.findall(r"^\| `(\w+)`(?: \(default\))? \|(.*)$", (REPO / doc).read_text(), flags=re.M)
        stated = {name: int(cells.split("|")[1]) for name, cells in rows if name in study_config.SCALES}
        assert len(stated) >= 6, (doc, stated)
        for scale, n in stated.items():
            runs = cost.cost(study_config.load_config(scale=scale), presets, scale)["runs"]
            assert n == runs, f"{doc}: scale {scale} has {runs} runs, the table says {n}"


def test_the_docs_list_every_exhibit_of_the_registry():
    """docs/workflow.md's table of exhibits names exactly the registry's, and the README's table of what
    it reproduces names each exhibit (by a file of its, or its name)."""
    text = (REPO / "docs" / "workflow.md").read_text()
    table = text.split("## The exhibits", 1)[1].split("\n\n", 2)[1]
    listed = {n for line in table.splitlines()[2:] for n in re.findall(r"`(\w+)`", line.split("|")[1])}
    assert listed == {ex.name for ex in exhibits.EXHIBITS}
    readme = (REPO / "README.md").read_text().split("## What it reproduces", 1)[1].split("\n## ", 1)[0]
    assert [ex.name for ex in exhibits.EXHIBITS if ex.name not in readme] == []


DURATION = re.compile(r"about (\d[\d.,]*) ?(core-hours|hours|h|min)\b")


SCALE_NAMED = re.compile(
    r"\b(" + "|".join(study_config.SCALES) + r") scale\b|`(" + "|".join(study_config.SCALES) + ")`"
)


def _durations(text: str) -> dict[tuple[str, str], set[str]]:
    """{(scale, unit): values}: the 'about N h' a sentence states where it names one scale alone."""
    found: dict[tuple[str, str], set[str]] = {}
    for sentence in re.split(r"(?<=[.!?])\s+", " ".join(text.split())):
        scales = {a or b for a, b in SCALE_NAMED.findall(sentence)}
        if len(scales) == 1:
            for value, unit in DURATION.findall(sentence):
                unit = {"hours": "h"}.get(unit, unit)
                found.setdefault((next(iter(scales)), unit), set()).add(value)
    return found


def test_a_scales_duration_is_stated_in_one_place():
    """docs/performance.md states what a scale costs (measured, per CPU kind); the README, config.yaml and
    the other docs may quote it, not state it otherwise."""
    source = _durations((REPO / "docs" / "performance.md").read_text())
    assert source[("paper", "core-hours")] and source[("horizon", "core-hours")], source
    others = [REPO / "README.md", REPO / "config.yaml", *sorted((REPO / "docs").glob("**/*.md"))]
    for doc in others:
        if doc.name == "performance.md" or doc.name == "PLAN.md":  # a plan is frozen when committed
            continue
        for key, values in _durations(doc.read_text()).items():
            assert values <= source.get(key, set()), (
                f"{doc.relative_to(REPO)}: {key} {values}, performance.md {source.get(key)}"
            )
    assert _durations("The `quick` scale is about 2 h here.") == {("quick", "h"): {"2"}}  # the reader itself
