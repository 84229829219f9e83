"""The commands the documentation shows work as shown.

The commands are those of the code blocks (indented by four spaces, or fenced with ```) of README.md,
docs/**/*.md and workflow/**/README.md whose line starts with `snakemake`, `.venv/bin/snakemake`,
`python`, `.venv/bin/python` or `bash workflow/setup.sh && ...` (each `&&` part is a command of its
own). For each one:

- every file it names that looks like a path of this repository (a configfile, a script, a folder of
  shipped tables) exists, except what a command creates (results/, a run's --out, report.html, ...);
- a snakemake command that would train names its scale (`--config scale=NAME`): without one it
  trains `config.yaml`'s, the paper scale, 10 seeds x 500k steps per curve;
- (slow) every snakemake command plans without error as a dry run (`-n`), from the repository root as
  shown, and every command-line tool answers as shown where it only reads, else its `--help`.

The pre-registrations (docs/results/*/PLAN.md) are left out: each is committed once and never edited
(tests/test_shipped_results.py), a record of what was planned rather than instructions to follow.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

# Where a command line starts, and the commands checked.
SNAKEMAKE = ("snakemake", ".venv/bin/snakemake")
PYTHON = ("python", ".venv/bin/python")
SETUP = "bash workflow/setup.sh"
# Tokens that end a command (what follows goes to another program or a file).
ENDS = {"|", ">", ">>", "2>", "2>&1", "&>", ";", "&"}

# What looks like a path of the repository: a folder in it, or a file with one of these endings.
PATH_SUFFIXES = (".yaml", ".yml", ".py", ".csv", ".json", ".md", ".sh", ".pt", ".txt", ".toml", ".lock")
PATH_SUFFIXES += (".png", ".smk", ".rst", ".cff")
# What commands create rather than read: the workflow's outputs, a run's folder, its report and DAG.
CREATED_ROOTS = {"results", "runs", "bench", ".snakemake"}
CREATED_FILES = {"report.html", "dag.svg", "dag.pdf", "dag.png"}
OUTPUT_OPTIONS = {"--out", "--dest", "--report", "--part-config", "--json", "-o", "--output"}
CONFIGFILE_OPTIONS = {"--configfile", "--configfiles"}
# snakemake options after which it trains nothing: a dry run, a lint, a report, a graph, a listing.
NON_TRAINING = {"-n", "--dry-run", "--dryrun", "--lint", "--report", "--dag", "--rulegraph", "--filegraph"}
NON_TRAINING |= {"--list-rules", "--list", "-l", "--list-target-rules", "--lt", "--summary", "-S"}
NON_TRAINING |= {"--detailed-summary", "-D", "--unlock", "-h", "--help", "--cleanup-metadata", "--touch", "-t"}


@dataclass
class Command:
    """One command of a doc's code block: where it is, its words (shell-split, comments dropped)
    and the environment assignments before it (`VAR=value snakemake ...`)."""

    source: str
    line: int
    argv: list[str]
    env: dict[str, str] = field(default_factory=dict)

    @property
    def text(self) -> str:
        return shlex.join(self.argv)

    @property
    def is_snakemake(self) -> bool:
        return self.argv[0] in SNAKEMAKE

    @property
    def is_python(self) -> bool:
        return self.argv[0] in PYTHON

    def __str__(self) -> str:
        return f"{self.source}:{self.line}: {self.text}"


# ----------------------------------------------------------------------------- extraction


def code_blocks(markdown: str) -> list[tuple[int, list[str]]]:
    """(1-based line of the block's first line, its lines) of every code block: ``` fences, and runs
    of lines indented by four or more spaces that follow a blank line (inside a list item too)."""
    blocks: list[tuple[int, list[str]]] = []
    lines = markdown.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        fence = re.match(r"^(\s*)(```|~~~)", line)
        if fence:
            indent, marker = fence.groups()
            body, start = [], i + 2
            i += 1
            while i < len(lines) and not lines[i].lstrip().startswith(marker):
                body.append(lines[i][len(indent) :] if lines[i].startswith(indent) else lines[i].lstrip())
                i += 1
            blocks.append((start, body))
            i += 1
            continue
        previous_blank = i == 0 or not lines[i - 1].strip()
        if previous_blank and re.match(r"^ {4,}\S", line):
            indent = len(line) - len(line.lstrip(" "))
            body, start = [], i + 1
            while i < len(lines) and (lines[i].startswith(" " * indent) or not lines[i].strip()):
                body.append(lines[i][indent:])
                i += 1
            while body and not body[-1].strip():
                body.pop()
            blocks.append((start, body))
            continue
        i += 1
    return blocks


def _logical_lines(block: list[str]) -> list[tuple[int, str]]:
    """(offset in the block, line) with backslash continuations joined."""
    out: list[tuple[int, str]] = []
    pending, start = "", 0
    for k, line in enumerate(block):
        if not pending:
            start = k
        if line.rstrip().endswith("\\"):
            pending += line.rstrip()[:-1] + " "
            continue
        out.append((start, pending + line))
        pending = ""
    if pending:
        out.append((start, pending))
    return out


def _split_env(words: list[str]) -> tuple[dict[str, str], list[str]]:
    """Leading `NAME=value` assignments, and the command after them."""
    env = {}
    while words and re.match(r"^[A-Za-z_][A-Za-z0-9_]*=", words[0]):
        name, _, value = words[0].partition("=")
        env[name] = value
        words = words[1:]
    return env, words


def _starts_a_command(words: list[str]) -> bool:
    text = " ".join(words)
    return bool(words) and (words[0] in SNAKEMAKE + PYTHON or text.startswith(SETUP))


def commands(markdown: str, source: str = "<markdown>") -> list[Command]:
    """The snakemake, python and setup commands of a markdown text's code blocks (see the module)."""
    found: list[Command] = []
    for start, block in code_blocks(markdown):
        for offset, line in _logical_lines(block):
            try:
                words = shlex.split(line, comments=True)
            except ValueError:  # unbalanced quotes: not a shell line
                continue
            env, words = _split_env(words)
            if not _starts_a_command(words):
                continue
            cut = next((k for k, w in enumerate(words) if w in ENDS), len(words))
            words = words[:cut]
            parts, current = [], []
            for w in words:
                if w == "&&":
                    parts.append(current)
                    current = []
                else:
                    current.append(w)
            parts.append(current)
            for part in parts:
                if part and (part[0] in SNAKEMAKE + PYTHON or part[:2] == SETUP.split()):
                    found.append(Command(source, start + offset, part, dict(env)))
    return found


def doc_files(repo: Path = REPO) -> list[Path]:
    """README.md, docs/**/*.md (the pre-registrations left out: see the module) and workflow/**/README.md."""
    files = [repo / "README.md", *sorted((repo / "docs").glob("**/*.md"))]
    files += sorted((repo / "workflow").glob("**/README.md"))
    return [f for f in files if f.is_file() and f.name != "PLAN.md"]


def doc_commands(repo: Path = REPO) -> list[Command]:
    return [c for f in doc_files(repo) for c in commands(f.read_text(), str(f.relative_to(repo)))]


# ----------------------------------------------------------------------------- the checks


def _looks_like_repo_path(word: str) -> bool:
    if not word or any(c.isspace() for c in word) or "://" in word or word.startswith("-"):
        return False
    if any(c in word for c in "{}*<>[]$`'\"(),") or word.startswith(("/", "~", ".../")) or word in (".", ".."):
        return False
    parts = [p for p in word.split("/") if p]
    if not parts or any(re.fullmatch(r"[A-Z][A-Z0-9_]*", p) for p in parts):  # DIR, STAGE/...: placeholders
        return False
    return "/" in word or word.endswith(PATH_SUFFIXES)


def _created(word: str) -> bool:
    parts = [p for p in word.split("/") if p not in ("", ".")]
    return bool(parts) and (parts[0] in CREATED_ROOTS or parts[-1] in CREATED_FILES)


def named_paths(cmd: Command) -> list[str]:
    """The repository paths a command reads: words that look like paths (values of `name=value` and
    `--option=value` words too), every word after --configfile, less what the command creates."""
    paths: list[str] = []
    words = cmd.argv[1:]
    k = 0
    while k < len(words):
        word = words[k]
        if word in CONFIGFILE_OPTIONS:
            k += 1
            while k < len(words) and not words[k].startswith("-"):
                paths.append(words[k])
                k += 1
            continue
        if word in OUTPUT_OPTIONS:
            k += 2  # what it names is created
            continue
        if word.startswith("-"):
            name, eq, value = word.partition("=")
            if eq and name not in OUTPUT_OPTIONS and _looks_like_repo_path(value):
                paths.append(value)
        elif re.match(r"^[A-Za-z_][A-Za-z0-9_]*=", word):
            value = word.partition("=")[2]
            if _looks_like_repo_path(value):
                paths.append(value)
        elif _looks_like_repo_path(word):
            paths.append(word)
        k += 1
    return [p for p in paths if not _created(p)]


def missing_paths(cmd: Command, repo: Path = REPO) -> list[str]:
    """The paths a command reads that the repository does not hold."""
    return [p for p in named_paths(cmd) if not (repo / p).exists()]


def trains_without_a_scale(cmd: Command) -> bool:
    """A snakemake command that would train (no dry run, lint, report, graph or listing, and no
    rebuild from shipped tables) and names no scale: it would train the paper scale."""
    if not cmd.is_snakemake:
        return False
    words = cmd.argv[1:]
    dry = any(w in NON_TRAINING or re.fullmatch(r"-[a-zA-Z]*n[a-zA-Z]*", w) for w in words)
    rebuild = any(w.startswith("tables_from=") for w in words)
    scaled = any(w.startswith("scale=") for w in words)
    return not (dry or rebuild or scaled)


# The command-line tools whose doc commands only read, run as shown (study_cost.py without probing
# this machine); every other tool answers its --help.
READ_ONLY_TOOLS = {"replication_verdicts.py", "study_cost.py"}


def runnable(cmd: Command, python: str = sys.executable) -> list[str] | None:
    """The argv the slow test runs for a command, or None where it runs nothing (pytest, the
    setup script, a shell substitution): a snakemake command as a dry run, a tool as shown where it
    only reads, else its --help."""
    words = cmd.argv
    if any("$(" in w or "`" in w for w in words):
        return None
    if cmd.is_snakemake:
        rest, k = [], 1
        while k < len(words):
            if words[k] == "--report":  # a report reads the metadata of finished jobs; the plan is checked
                k += 2
                continue
            rest.append(words[k])
            k += 1
        dry = "--lint" in rest or any(w in ("-n", "--dry-run", "--dryrun") for w in rest)
        return [python, "-m", "snakemake", *rest] if dry else [python, "-m", "snakemake", "-n", *rest]
    if not cmd.is_python or len(words) < 2:
        return None
    if words[1] == "-m":
        if words[2:3] != ["td3core"]:
            return None  # pytest, pip, ...: not a command of this project
        sub = words[3:4]
        if sub == ["presets"] or "--help" in words or "-h" in words or not sub:
            return [python, *words[1:]] if sub else [python, "-m", "td3core", "--help"]
        return [python, "-m", "td3core", sub[0], "--help"]
    script = words[1]
    if not script.endswith(".py"):
        return None
    name = Path(script).name
    if name in READ_ONLY_TOOLS and "--next-part" not in words:
        extra = ["--no-probe"] if name == "study_cost.py" and "--no-probe" in (REPO / script).read_text() else []
        return [python, *words[1:], *extra]
    return [python, script, "--help"]


# ----------------------------------------------------------------------------- the extractor itself

SYNTHETIC = """\
# A doc

Some prose with `snakemake --cores 2` inline, which is not a command block.

    bash workflow/setup.sh && .venv/bin/snakemake --cores 2 --config scale=quick   # reduced
    snakemake -n --config scale=quick
    snakemake --cores 2 --configfile config.yaml seeds_0-19.yaml \\
        --config scale=horizon tables_from=docs/results/horizon/tables
    snakemake results/figures/fig6_policy_delay.png --dag | dot -Tsvg > dag.svg

- a list item whose text goes on
  on a line indented by two, `python -m td3core train` inline

      python -m td3core train --method td3 --seeds 0-1 --out /tmp/x/seed{seed} \\
        --total-steps 1000     # and --method td3-tps

```bash
TD3_SLURM_ACCOUNT=td3 .venv/bin/snakemake --profile workflow/profiles/slurm --config scale=smoke
python workflow/tools/study_cost.py --scale paper --per-experiment
snakemake --cores 2 results/figures/fig8_ablations.png
```

    experiments:
      ablations: {seeds: {horizon: 20}}
"""


def test_the_extractor_finds_the_commands_of_code_blocks():
    found = commands(SYNTHETIC, "synthetic.md")
    assert [c.text for c in found] == [
        "bash workflow/setup.sh",
        ".venv/bin/snakemake --cores 2 --config scale=quick",
        "snakemake -n --config scale=quick",
        "snakemake --cores 2 --configfile config.yaml seeds_0-19.yaml --config scale=horizon"
        " tables_from=docs/results/horizon/tables",
        "snakemake results/figures/fig6_policy_delay.png --dag",
        "python -m td3core train --method td3 --seeds 0-1 --out '/tmp/x/seed{seed}' --total-steps 1000",
        ".venv/bin/snakemake --profile workflow/profiles/slurm --config scale=smoke",
        "python workflow/tools/study_cost.py --scale paper --per-experiment",
        "snakemake --cores 2 results/figures/fig8_ablations.png",
    ]
    assert [c.line for c in found] == [5, 5, 6, 7, 9, 14, 18, 19, 20]
    assert found[6].env == {"TD3_SLURM_ACCOUNT": "td3"}


def test_the_extractor_catches_a_configfile_that_does_not_exist():
    """The horizon reading once showed `--configfile config.yaml seeds_0-19.yaml`, a file that never
    was in the repository: the check names it, and nothing else of the command."""
    (cmd,) = [c for c in commands(SYNTHETIC) if "seeds_0-19.yaml" in c.argv]
    assert named_paths(cmd) == ["config.yaml", "seeds_0-19.yaml", "docs/results/horizon/tables"]
    assert missing_paths(cmd) == ["seeds_0-19.yaml"]
    found = {c.text: c for c in commands(SYNTHETIC)}
    # What commands create is not asked for, nor templates and absolute paths.
    assert named_paths(found["snakemake results/figures/fig6_policy_delay.png --dag"]) == []
    train = next(c for c in found.values() if c.argv[:3] == ["python", "-m", "td3core"])
    assert named_paths(train) == []
    assert missing_paths(found["python workflow/tools/study_cost.py --scale paper --per-experiment"]) == []


def test_the_scale_rule_flags_a_training_command_without_a_scale():
    flagged = [c.text for c in commands(SYNTHETIC) if trains_without_a_scale(c)]
    assert flagged == ["snakemake --cores 2 results/figures/fig8_ablations.png"]
    for line in ("snakemake --report report.html", "snakemake --lint", "snakemake -np", "snakemake --unlock"):
        assert not trains_without_a_scale(commands(f"\n    {line}\n")[0]), line


def test_what_the_slow_test_runs_for_a_command():
    found = {c.text: c for c in commands(SYNTHETIC)}
    py = "PY"
    assert runnable(found["snakemake -n --config scale=quick"], py)[:4] == [py, "-m", "snakemake", "-n"]
    (report,) = commands("\n    snakemake --config scale=quick --report report.html\n")
    assert runnable(report, py) == [py, "-m", "snakemake", "-n", "--config", "scale=quick"]
    train = next(c for c in found.values() if c.argv[:3] == ["python", "-m", "td3core"])
    assert runnable(train, py) == [py, "-m", "td3core", "train", "--help"]
    (setup,) = [c for c in found.values() if c.argv[0] == "bash"]
    assert runnable(setup, py) is None
    (tests,) = commands("\n    .venv/bin/python -m pytest -q\n")
    assert runnable(tests, py) is None
    (part,) = commands("\n    python workflow/tools/study_cost.py --scale paper --next-part --hours 2\n")
    assert runnable(part, py) == [py, "workflow/tools/study_cost.py", "--help"]


# ----------------------------------------------------------------------------- the docs' own commands


def test_the_docs_show_the_quick_start():
    """The extractor reads the real docs: the README's two quick-start commands are among them."""
    found = [c.text for c in doc_commands()]
    assert ".venv/bin/snakemake --cores 2 --config scale=quick" in found
    assert ".venv/bin/python -m pytest -q" in found
    assert len(found) > 20


def test_every_file_a_doc_command_names_exists():
    missing = [f"{c}  (missing: {', '.join(missing_paths(c))})" for c in doc_commands() if missing_paths(c)]
    assert missing == [], "\n".join(missing)


def test_every_doc_command_that_trains_names_its_scale():
    """Without `--config scale=NAME` a snakemake command trains config.yaml's scale, the paper one."""
    unscaled = [str(c) for c in doc_commands() if trains_without_a_scale(c)]
    assert unscaled == [], "\n".join(unscaled)


def _dry_runs() -> list[Command]:
    return [c for c in doc_commands() if runnable(c) is not None]


@pytest.mark.slow
@pytest.mark.parametrize("cmd", _dry_runs(), ids=lambda c: f"{c.source}:{c.line}")
def test_a_doc_command_runs(cmd):
    """A snakemake command plans without error as a dry run from the repository root (its relative
    paths, tables_from's included, are the repository's); a tool answers as shown, or its --help.
    device=cuda with a CPU build of torch is refused before any job, as workflow/slurm/README.md says."""
    argv = runnable(cmd)
    env = {**os.environ, **cmd.env, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    proc = subprocess.run(argv, cwd=REPO, capture_output=True, text=True, timeout=900, env=env)
    out = proc.stdout + proc.stderr
    if cmd.is_snakemake and "device=cuda" in cmd.argv:
        import torch

        if torch.version.cuda is None:
            assert proc.returncode != 0 and "device=cuda" in out, f"{cmd}: not refused\n{out[-3000:]}"
            return
        assert proc.returncode == 0 or "device=cuda" in out, f"{cmd}:\n{out[-3000:]}"
        return
    assert proc.returncode == 0, f"{cmd}\n{shlex.join(argv)} failed ({proc.returncode}):\n{out[-3000:]}"


# ----------------------------------------------------------------------------- a fresh machine's programs

# The programs a doc command pipes into, and the Debian package of each that workflow/setup.sh
# installs; what coreutils and grep give every Debian machine needs none.
PIPED_PACKAGES = {"dot": "graphviz"}
ON_EVERY_MACHINE = {"head", "tail", "grep", "tee", "sort", "wc", "cat", "less"}


def piped_programs(markdown: str) -> list[str]:
    """The programs after a `|` in the snakemake, python and setup commands of a text's code blocks."""
    found = []
    for _, block in code_blocks(markdown):
        for _, line in _logical_lines(block):
            try:
                words = shlex.split(line, comments=True)
            except ValueError:
                continue
            if _starts_a_command(_split_env(words)[1]):
                found += [words[k + 1] for k, w in enumerate(words[:-1]) if w == "|"]
    return found


def setup_packages(setup: Path = REPO / "workflow/setup.sh") -> set[str]:
    """The Debian packages workflow/setup.sh installs: the words of its NAME_PACKAGES="..." lists."""
    return {p for value in re.findall(r'^\w+_PACKAGES="([^"]*)"', setup.read_text(), flags=re.M) for p in value.split()}


def test_the_extractor_finds_the_programs_a_command_pipes_into():
    assert piped_programs(SYNTHETIC) == ["dot"]
    assert piped_programs("\n    snakemake -n --config scale=quick | tee plan.txt | head -5\n") == ["tee", "head"]
    assert {"graphviz", "libegl1"} <= setup_packages()


def test_every_program_a_doc_command_pipes_into_is_installed_by_setup():
    """`snakemake ... --dag | dot -Tsvg > dag.svg` needs Graphviz, which a fresh Debian lacks: setup.sh
    installs it, as it installs everything else a doc command needs."""
    packages = setup_packages()
    missing = [
        f"{f.relative_to(REPO)}: {program}"
        for f in doc_files()
        for program in piped_programs(f.read_text())
        if program not in ON_EVERY_MACHINE and PIPED_PACKAGES.get(program) not in packages
    ]
    assert missing == [], "no package of workflow/setup.sh gives: " + "; ".join(missing)


def _readme_command(flag: str) -> Command:
    (cmd,) = [c for c in commands((REPO / "README.md").read_text(), "README.md") if flag in c.argv]
    return cmd


@pytest.mark.slow
def test_the_readme_dag_command_draws_the_dag(tmp_path):
    """As written: the DAG from snakemake, drawn by Graphviz's dot (workflow/setup.sh installs it)."""
    import shutil

    cmd = _readme_command("--dag")
    assert shutil.which("dot"), "Graphviz's dot is not installed: bash workflow/setup.sh installs it"
    dag = subprocess.run(runnable(cmd)[:3] + cmd.argv[1:], cwd=REPO, capture_output=True, text=True, timeout=900)
    assert dag.returncode == 0, dag.stderr[-3000:]
    svg = subprocess.run(["dot", "-Tsvg"], input=dag.stdout, capture_output=True, text=True, timeout=300)
    assert svg.returncode == 0 and "<svg" in svg.stdout and "fig6_policy_delay" in svg.stdout, svg.stderr


@pytest.mark.slow
def test_the_readme_report_command_before_anything_is_built_says_what_to_run_first(tmp_path):
    """As written, on a fresh checkout: one sentence naming the command that builds the exhibits, at once,
    not a line per missing file and then the first file marked for the report that is not there."""
    from workflow_support import snakemake_command

    cmd = _readme_command("--report")
    proc = subprocess.run(
        snakemake_command(tmp_path, *cmd.argv[1:]), cwd=REPO, capture_output=True, text=True, timeout=900
    )
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0, out[-3000:]
    assert "marked for report but does not exist" not in out and "Missing metadata" not in out, out[-3000:]
    said = re.search(
        r"--report: none of the \d+ exhibits of this build is there yet .*?build them first with `([^`]*)`", out
    )
    assert said, out[-3000:]
    assert said.group(1).startswith(".venv/bin/snakemake ") and "--config scale=quick" in said.group(1)
    assert "--report" not in said.group(1)


@pytest.mark.slow
def test_the_readme_report_command_reports_the_exhibits_that_are_built(tmp_path):
    """With one exhibit built (Table 1's files, as its rule writes them), the report holds it and says
    which are not built yet."""
    from workflow_support import snakemake_command

    tables = tmp_path / "results/tables"
    tables.mkdir(parents=True)
    (tables / "table1_hyperparameters.csv").write_text("hyper-parameter,TD3\nbatch size,256\n")
    (tables / "table1_hyperparameters.md").write_text("| hyper-parameter | TD3 |\n|---|---|\n| batch size | 256 |\n")
    cmd = _readme_command("--report")
    proc = subprocess.run(
        snakemake_command(tmp_path, *cmd.argv[1:]), cwd=REPO, capture_output=True, text=True, timeout=1800
    )
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-3000:]
    assert re.search(r"the report shows the 1 of \d+ exhibits that are built; not yet built: ", out), out[-3000:]
    report = tmp_path / cmd.argv[cmd.argv.index("--report") + 1]
    assert report.is_file() and "table1_hyperparameters" in report.read_text(errors="replace")
