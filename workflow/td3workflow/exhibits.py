"""The study's exhibits, one entry each: the one list from which the workflow generates each exhibit's
rule (workflow/rules/exhibits.smk), `rule all` its targets, the report its captions and categories, and
the tests their expected files.

Adding an exhibit is one entry here and one script, workflow/scripts/<name>.py, that reads
`snakemake.input.<kind>` (the tidy tables of `reads`) and writes `snakemake.output.<key>` (see
`Exhibit.outputs`), plus one caption per report file in workflow/report/<stem>.rst. The shared modules a
script imports (this package, td3workflow) are found by reading it (`shared_code`), so that changing one
reruns exactly the exhibits that use it.

One naming rule (naming_problems checks it): an exhibit's name is its rule's, its script's and its
files' stem: results/figures/<name>.png (and .pdf), results/tables/<name>.csv (and .md), and
<name>_<part> where it writes several files of one kind (fig1_scene.png, value_findings_steps.csv).
The study's own exhibits carry its numbering (fig3_overestimation, table3_returns); the project's
own have none (paired_comparisons, poi_steps). Where one script draws several exhibits (Figures
7-9; Table 3 and its extension; Tables 1 and 2) the entry names it with `script`. A figure's table
shares its caption stem with `_table` added (workflow/report/poi_steps_table.rst).
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"  # one per exhibit (and the aggregation)
LIB = Path(__file__).resolve().parent  # the modules scripts share: this package, td3workflow
PACKAGE = "td3workflow"  # this folder, installed (pyproject.toml)
KINDS = ("evaluations", "values", "runs")  # an experiment's tidy tables (aggregate_runs.py), and "final"


@dataclass(frozen=True)
class Exhibit:
    name: str
    """The rule's name (and its log's)."""
    experiments: tuple[str, ...]
    """The experiments it shows: it is built on a task where any of them is enabled."""
    category: str
    """The report's category of its files."""
    figures: tuple[str, ...] = ()
    """Figures it draws: results/figures/<name>.png (in the report) and .pdf each."""
    tables: tuple[str, ...] = ()
    """Tables it writes: results/tables/<name>.csv (in the report) and .md each; '<name>.csv' for the CSV alone."""
    renders: tuple[str, ...] = ()
    """Other files under results/figures, each in the report (Figure 1's images)."""
    reads: tuple[str, ...] = ("evaluations",)
    """The tidy tables of its experiment it reads (KINDS), each as the input of that name."""
    read_all: bool = False
    """Of several experiments, read every one enabled on the task (inputs as lists), not only the first."""
    also: tuple[tuple[str, str], ...] = ()
    """(prefix, experiment): another experiment's `reads` where enabled, as inputs <prefix>_<kind>."""
    references: bool = False
    """Whether it reads the task's published curves (input 'references')."""
    params: tuple[tuple[str, object], ...] = ()
    """Constant parameters of its script (name, value)."""
    settings: tuple[str, ...] = ()
    """Scale settings (config scales.<scale>.<key>) its script reads, as params of the same name (None
    where the scale does not set one without a default, e.g. a plan)."""
    script: str = ""
    """Its script, workflow/scripts/<script>.py (default: its name)."""
    from_actors: bool = False
    """Drawn from a trained actor, not from tidy tables: a rule of its own in exhibits.smk, and not built
    from shipped tables (tables_from), which hold no actors."""
    compares: bool = False
    """TD3 against the other methods of the experiment it reads: built only where that experiment has
    another method (a scale trained in parts may hold TD3's runs alone so far)."""

    def files(self) -> list[tuple[str, str, str | None]]:
        """(folder, file, caption stem or None) of every output; the report shows those with a caption."""
        out = [("figures", f"{f}.{ext}", f if ext == "png" else None) for f in self.figures for ext in ("png", "pdf")]
        for t in self.tables:
            stem, _, only = t.partition(".")
            caption = f"{stem}_table" if stem in self.figures else stem  # a figure's own table
            for ext in (only,) if only else ("csv", "md"):
                out.append(("tables", f"{stem}.{ext}", caption if ext == "csv" else None))
        return out + [("figures", f, f.rsplit(".", 1)[0]) for f in self.renders]

    def outputs(self) -> dict[str, tuple[str, str | None]]:
        """Output key -> (path template of {envdir}, caption stem or None). A file's key is its extension
        where the exhibit has one file of that extension (png, pdf, csv, md), else <stem>_<extension>."""
        files = self.files()
        exts = [f.rsplit(".", 1)[1] for _, f, _ in files]
        out = {}
        for (folder, f, caption), ext in zip(files, exts):
            key = ext if exts.count(ext) == 1 else f.replace(".", "_")
            out[key] = (f"results/{folder}/{{envdir}}{f}", caption)
        return out

    def script_path(self) -> Path:
        return SCRIPTS / f"{self.script or self.name}.py"


def _imported_modules(node: ast.AST) -> list[str]:
    """The td3workflow modules one import statement names: `from td3workflow import a, b`,
    `from td3workflow.a import x`, `import td3workflow.a`, and within the package `from . import a`
    and `from .a import x`."""
    if isinstance(node, ast.Import):
        return [a.name.split(".")[1] for a in node.names if a.name.startswith(f"{PACKAGE}.")]
    if not isinstance(node, ast.ImportFrom) or node.level > 1:
        return []
    module = node.module or ""
    if node.level == 1:  # relative: the package's own modules import each other so
        return [module.split(".")[0]] if module else [a.name for a in node.names]
    if module == PACKAGE:
        return [a.name for a in node.names]
    return [module.split(".")[1]] if module.startswith(f"{PACKAGE}.") else []


def shared_code(script: Path) -> list[str]:
    """The td3workflow modules that a script imports, directly or through each other (sorted paths)."""
    seen: set[Path] = set()
    todo = [script]
    while todo:
        tree = ast.parse(todo.pop().read_text())
        for node in ast.walk(tree):
            for name in _imported_modules(node):
                path = LIB / f"{name}.py"
                if path.exists() and path != script and path not in seen:
                    seen.add(path)
                    todo.append(path)
    return sorted(str(p) for p in seen)


CURVES, TABLES, COMPARISONS, VALUES = "Learning curves", "Tables", "Comparisons", "Value estimates"
VALUE_READS = ("values", "runs")
# What a comparison of methods reads: the curves, the runs (to check that seeds pair) and the final evaluations.
COMPARISON_READS = ("evaluations", "runs", "final")


def _curve_figure(name, experiment, title, algorithms, study_marks=()):
    """Figures 7-9: one script (fig_curves.py) with a title, the published algorithms overlaid and the
    methods whose number in the study's Table 3 is drawn as a labelled line (on Reacher)."""
    return Exhibit(
        name,
        (experiment,),
        CURVES,
        figures=(name,),
        references=True,
        params=(("title", title), ("reference_algorithms", list(algorithms)), ("study_marks", list(study_marks))),
        script="fig_curves",
    )


def _value_figure(name, experiment):
    """Figures 3-5: one experiment's value tables, drawn by the script named after the figure."""
    return Exhibit(name, (experiment,), VALUES, figures=(name,), reads=VALUE_READS)


EXHIBITS = [
    # Figure 1: the Reacher-v5 scene and a trained TD3 policy reaching its target.
    Exhibit(
        "fig1",
        ("learning_curve",),
        "Environment",
        renders=("fig1_scene.png", "fig1_filmstrip.png", "fig1_reach.gif"),
        from_actors=True,
    ),
    _curve_figure("fig7_learning_curve", "learning_curve", "Learning curve of TD3", ["td3"], study_marks=["td3"]),
    _curve_figure("fig8_ablations", "ablations", "TD3 and its ablations", ["td3"]),
    _curve_figure("fig9_ddpg", "ddpg_baseline", "TD3 against DDPG", ["td3", "ddpg"]),
    Exhibit("fig6_policy_delay", ("policy_delay",), CURVES, figures=("fig6_policy_delay",), references=True),
    # Table 3 of every method where the scale has them, else of TD3 and its ablations (the horizon scale).
    Exhibit(
        "table3_returns",
        ("returns_table", "ablations"),
        TABLES,
        tables=("table3_returns",),
        params=(("extended", False),),
    ),
    Exhibit(
        "table3_extended",
        ("returns_table", "ablations"),
        TABLES,
        tables=("table3_extended",),
        reads=COMPARISON_READS,
        params=(("extended", True),),
        settings=("plan",),
        script="table3_returns",
        compares=True,
    ),
    # Tables 1 and 2, generated from the runs' run.json.
    *(
        Exhibit(name, ("returns_table",), TABLES, tables=(name,), reads=("runs",), script="table_hyperparameters")
        for name in ("table1_hyperparameters", "table2_architecture")
    ),
    # TD3 against each method paired by seed, beside the unpaired PoI; Table 3's methods where the scale
    # has them, else TD3's ablations (the horizon scale).
    Exhibit(
        "paired_comparisons",
        ("returns_table", "ablations"),
        COMPARISONS,
        figures=("paired_comparisons",),
        tables=("paired_comparisons",),
        reads=COMPARISON_READS,
        settings=("plan",),
        compares=True,
    ),
    # Does TD3 pull away from its ablations as training goes, and from when?
    Exhibit(
        "poi_steps",
        ("ablations",),
        COMPARISONS,
        figures=("poi_steps",),
        tables=("poi_steps",),
        reads=("evaluations", "runs"),
        compares=True,
    ),
    # Table 3's runs where the task has them (every scale of the study), else TD3's learning curve, else
    # TD3's among its ablations (the horizon scale).
    Exhibit(
        "reference_comparison",
        ("returns_table", "learning_curve", "ablations"),
        COMPARISONS,
        tables=("reference_comparison",),
        references=True,
        settings=("reference_steps",),
    ),
    _value_figure("fig3_overestimation", "overestimation"),
    _value_figure("fig4_target_fixed_policy", "target_fixed_policy"),
    _value_figure("fig5_target_learned_policy", "target_learned_policy"),
    Exhibit(
        "delay_tau_grid",
        ("delay_tau_grid",),
        VALUES,
        figures=("delay_tau_grid",),
        tables=("delay_tau_grid",),
        reads=KINDS,
    ),
    # The three value experiments' findings, each where the task has it.
    Exhibit(
        "value_findings",
        ("overestimation", "target_fixed_policy", "target_learned_policy"),
        VALUES,
        tables=("value_findings", "value_findings_steps.csv"),
        reads=VALUE_READS,
        read_all=True,
    ),
    # Every Table 3 method's value error and what target smoothing's noise explains of it; policy_delay's
    # other delays (d = 4) join it as td3-d4 where the task has them.
    Exhibit(
        "value_error_methods",
        ("returns_table",),
        VALUES,
        figures=("value_error_methods",),
        tables=("value_error_methods",),
        reads=VALUE_READS,
        also=(("delay", "policy_delay"),),
    ),
    Exhibit(
        "smoothing_noise",
        ("smoothing_noise",),
        VALUES,
        figures=("smoothing_noise",),
        tables=("smoothing_noise",),
        reads=VALUE_READS,
    ),
]


def naming_problems(exhibits=None) -> list[str]:
    """Where an exhibit breaks the naming rule (module docstring): a file whose stem is neither its
    name nor <name>_<part>, or a script of another name that no other exhibit shares."""
    exhibits = EXHIBITS if exhibits is None else exhibits
    problems = []
    scripts = [e.script or e.name for e in exhibits]
    for e in exhibits:
        for _, f, _ in e.files():
            stem = f.rsplit(".", 1)[0]
            if stem != e.name and not stem.startswith(f"{e.name}_"):
                problems.append(f"{e.name}: file {f} is not named {e.name}[_<part>]")
        if e.script and e.script != e.name and scripts.count(e.script) < 2:
            problems.append(f"{e.name}: script {e.script}.py serves it alone; name the script after it")
    return problems


BY_NAME = {e.name: e for e in EXHIBITS}
assert len(BY_NAME) == len(EXHIBITS), "two exhibits of one name"
