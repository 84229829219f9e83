"""study_cost.py as a new user meets it (workflow/tools/study_cost.py): nonsense refused before anything
is measured, --next-part's defaults said (its hours, the order of the scale's PLAN.md), commands that
run as printed, one rates file for every mode, and the same estimate as the workflow's start-up line.

Nothing here probes this machine: machine_rate.measure is replaced by one that returns fixed rates
and records what it was asked for (a refusal that reached it would fail).
"""

from __future__ import annotations

import json
import re

import pytest
import yaml
from workflow_support import REPO, tool

from td3workflow import cost, machine_rate, plan, study_config

PAPER = REPO / "docs/results/paper"
PAPER_PART = ["--scale", "paper", "--configfile", str(PAPER / "table3.yaml"), "--tables-from", str(PAPER / "tables")]


@pytest.fixture
def study_cost():
    return tool("study_cost")


@pytest.fixture
def measured(monkeypatch):
    """What the probe was asked to measure, call by call; every method at 250 learning member-steps/s
    and 40 us per copy-step."""
    calls = []

    def measure(methods, parallel, precision):
        calls.append(sorted(methods))
        return {m: machine_rate.Rate(m, 250.0, 40e-6, parallel, precision, env) for m, env in methods.items()}

    monkeypatch.setattr(machine_rate, "measure", measure)
    return calls


def run(study_cost, capsys, *argv) -> tuple[int, str, str]:
    try:
        code = study_cost.main(list(argv))
    except SystemExit as e:  # argparse's refusals
        code = e.code
    out = capsys.readouterr()
    return code, out.out, out.err


# --- refused in argument parsing, before the config is read or anything is measured --------------------


@pytest.mark.parametrize(
    "argv, said",
    [
        (["--next-part", "--hours", "0"], "argument --hours: '0': hours must be more than 0"),
        (["--next-part", "--hours", "-1"], "argument --hours: '-1': hours must be more than 0"),
        (["--next-part", "--hours", "nan"], "argument --hours: 'nan': hours must be more than 0"),
        (["--next-part", "--hours", "two"], "argument --hours: 'two' is not a number of hours"),
        (["--hours", "2"], "--hours goes with --next-part"),
        (["--order", "td3,ddpg"], "--order goes with --next-part"),
        (["--next-part", "--order", "td3,td4"], "argument --order: unknown method(s) td4"),
        (["--next-part", "--order", "td3,ddpg,td3"], "argument --order: td3 named twice"),
        (["--cores", "0"], "argument --cores: '0': cores must be more than 0"),
        (["--steps-per-second", "-5"], "argument --steps-per-second: '-5': steps per second must be more than 0"),
    ],
)
def test_nonsense_is_refused_before_anything_is_read_or_measured(study_cost, capsys, monkeypatch, measured, argv, said):
    def never(*_):
        raise AssertionError("the config was read: the refusal came too late")

    monkeypatch.setattr(study_cost.study_config, "load_config", never)
    code, out, err = run(study_cost, capsys, "--scale", "smoke", *argv)
    assert code == 2 and said in err, err
    assert measured == [] and out == ""


# --- --next-part: its defaults said, its commands as they run ------------------------------------------


def test_next_part_says_its_default_hours_and_plans_in_the_order_of_the_plan(
    study_cost, capsys, measured, tmp_path, monkeypatch
):
    """Without --hours it plans the default 2 h and says so; without --order, PLAN.md's order: TD3,
    DDPG, TD3-TPS and TD3-CDQ are in, so TD3-DP comes next, before OurDDPG. Every command it prints
    starts with .venv/bin/, and the ship step copies the part's tables config beside the tables as
    runs_in.yaml."""
    monkeypatch.chdir(tmp_path)  # no results/runs here: the shipped runs alone are in
    part = tmp_path / "results/part.yaml"
    code, out, err = run(study_cost, capsys, *PAPER_PART, "--next-part", "--steps-per-second", "150")
    assert code == 0, out + err
    assert "planning 2.0 h (the default --hours)" in out
    assert (
        "order: td3, ddpg, td3-tps, td3-dp, td3-cdq, ourddpg (scales.paper.plan.order, as docs/results/paper/PLAN.md"
        in out
    )
    planned = re.findall(r"^  (\S+)\s+seeds \S+\s+[\d.]+ h  core \d", out, flags=re.M)
    # 150 steps/s: 0.9 h a run, two on each core: TD3-DP's last four seeds (before OurDDPG's)
    assert planned == ["td3-dp"] * 4, out
    commands = re.findall(r"^   (\S.*)$", out, flags=re.M)
    assert len(commands) == 4, out  # train, tables, ship, copy
    assert all(c.startswith(".venv/bin/") for c in commands[:3]), commands
    assert commands[2].startswith(".venv/bin/python workflow/tools/ship_results.py --results results --dest ")
    assert f"--dest {PAPER} --scale paper --extended --actors" in commands[2]
    assert commands[3] == f"cp results/part.yaml {PAPER}/runs_in.yaml"
    assert part.is_file() and measured == []

    code, out, _ = run(study_cost, capsys, *PAPER_PART, "--next-part", "--steps-per-second", "150", "--hours", "3")
    assert "planning 3.0 h (--hours)" in out


def test_the_order_is_the_scales_plans(study_cost):
    """The paper scale's parts train in its plan's order (PLAN.md's "Order": TD3, then DDPG, TD3-TPS,
    TD3-DP and TD3-CDQ, OurDDPG last); a scale without one in the registry's."""
    config = yaml.safe_load((REPO / "config.yaml").read_text())
    order, whence = study_cost.plan_order(config, "paper")
    assert order == ["td3", "ddpg", "td3-tps", "td3-dp", "td3-cdq", "ourddpg"]
    assert whence == "scales.paper.plan.order, as docs/results/paper/PLAN.md fixes it"
    config["scales"]["paper"]["plan"]["order"] = ["ourddpg", "td3-cdq"]
    assert study_cost.plan_order(config, "paper")[0] == ["ourddpg", "td3-cdq", "td3", "td3-dp", "td3-tps", "ddpg"]
    assert study_cost.plan_order(config, "quick") == (
        ["td3", "td3-cdq", "td3-dp", "td3-tps", "ourddpg", "ddpg"],
        "the registry's order",
    )


# --- one rates file for every mode ------------------------------------------------------------------------


def test_a_rates_file_written_by_next_part_serves_every_mode(study_cost, capsys, measured, tmp_path, monkeypatch):
    """--next-part measures the methods it plans; the plain mode then measures only those the file lacks
    (once KeyError: 'ddpg'), and adds them; after that no mode measures anything."""
    monkeypatch.chdir(tmp_path)
    rates = tmp_path / "rates.json"
    common = ["--results", str(tmp_path / "results"), "--rates", str(rates)]
    code, out, err = run(study_cost, capsys, *PAPER_PART, *common, "--next-part")
    assert code == 0, out + err
    assert measured == [["ourddpg", "td3-dp"]]  # the methods the rest of the scale still trains
    assert sorted(json.loads(rates.read_text())) == ["ourddpg", "td3-dp"]

    code, out, err = run(study_cost, capsys, "--scale", "paper", *common)
    assert code == 0, out + err
    assert measured[1:] == [["ddpg", "td3", "td3-cdq", "td3-tps"]]  # only what the file lacked
    assert sorted(json.loads(rates.read_text())) == ["ddpg", "ourddpg", "td3", "td3-cdq", "td3-dp", "td3-tps"]
    read = re.search(r"rates of (.+) read from ", err).group(1).split(", ")
    assert sorted(read) == ["ourddpg", "td3-dp"]

    for scale in ("quick", "paper"):
        code, out, err = run(study_cost, capsys, "--scale", scale, *common)
        assert code == 0, out + err
        training = next(ln for ln in out.splitlines() if ln.startswith("  training: "))
        assert "td3 250" in training and "ddpg 250" in training and "planning default" not in training
    assert len(measured) == 2


def test_a_rate_the_file_lacks_is_named_where_nothing_may_measure_it(study_cost, capsys, measured, tmp_path):
    """--no-probe: the rates the file has, each on the task it costs, and the others named at the planning
    default (--next-part: an error naming them); a file that is not a rates file is named."""
    rates = tmp_path / "rates.json"
    hopper = machine_rate.Rate("td3", 90.0, 80e-6, 2, "fp32", "Hopper-v5")  # no rate of TD3 on Reacher
    cost.write_rates(rates, {"td3-cdq": machine_rate.Rate("td3-cdq", 125.0, 20e-6, 2, "fp32"), "td3": hopper})
    common = ["--results", str(tmp_path / "results"), "--rates", str(rates), "--no-probe"]
    code, out, err = run(study_cost, capsys, "--scale", "quick", *common)
    assert code == 0, out + err
    assert "(td3-cdq 125); ddpg, ourddpg, td3, td3-dp, td3-tps at the planning default" in out
    code, out, err = run(study_cost, capsys, *PAPER_PART, *common, "--next-part", "--part-config", str(tmp_path / "p"))
    assert code == 2 and f"--no-probe: {rates} has no rate of ourddpg, td3-dp" in err, err
    rates.write_text("not json")
    code, out, err = run(study_cost, capsys, "--scale", "quick", *common)
    assert code == 2 and f"{rates} is not a rates file of study_cost.py" in err
    assert measured == []


# --- the tool and the start-up line: one estimate --------------------------------------------------------


def numbers(text: str, wall: str) -> tuple[str, str]:
    """(core-hours, wall time) as printed: 'about W wall on ...' and 'C core-hours'."""
    w = re.search(rf"about ([\d.,]+ (?:h|min)) wall on {wall}", text)
    c = re.search(r"([\d.,]+) core-hours", text[w.start() :] if "parallel" in wall else text)
    return c.group(1), w.group(1)


def test_the_start_up_line_gives_the_tools_estimate_at_the_rates_the_tool_measured(
    study_cost, capsys, measured, tmp_path, monkeypatch, presets
):
    monkeypatch.chdir(tmp_path)
    cfg = study_config.load_config(scale="smoke")
    before = cost.announcement(plan.build(cfg, presets), 2)
    assert "at 100 learning member-steps/s per core, the planning default" in before
    assert ".venv/bin/python workflow/tools/study_cost.py --scale smoke measures this machine's rates" in before

    code, out, err = run(study_cost, capsys, "--scale", "smoke")  # probes, and writes results/rates.json
    assert code == 0, out + err
    assert len(measured) == 1 and (tmp_path / "results/rates.json").is_file()
    line = next(ln for ln in out.splitlines() if "estimated cost" in ln)
    after = cost.announcement(plan.build(cfg, presets), 2)
    assert "probed on this machine by study_cost.py (results/rates.json)" in after
    assert numbers(after, "2 parallel") == numbers(line, "2 cores")
    assert numbers(after, "2 parallel") != numbers(before, "2 parallel")  # 250 steps/s, not the default's 100

    # The rest of a scale in parts: the tool's line and the start-up line of the part's build.
    paper = study_config.load_config(scale="paper", configfiles=[PAPER / "table3.yaml"])
    code, out, err = run(study_cost, capsys, *PAPER_PART)
    assert code == 0, out + err
    rest = next(ln for ln in out.splitlines() if ln.startswith("  the rest: "))
    assert rest.startswith("  the rest: 14 runs in 14 groups, ") and "(in: 46 in the shipped tables of" in rest
    start_up = cost.announcement(plan.build(paper, presets, tables_from=str(PAPER / "tables")), 2)
    assert "14 to train" in start_up
    assert numbers(start_up, "2 parallel") == numbers(rest, "2 cores")
