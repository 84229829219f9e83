"""environment.lock is the one source of versions: the conda env of the rules and pyproject.toml
must not pin anything else."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]


def norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def lock_pins() -> dict:
    pins = {}
    for line in (REPO / "environment.lock").read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, sep, version = line.partition("==")
            assert sep and version, f"environment.lock: {line!r} is not an exact pin name==version"
            pins[norm(name)] = version
    return pins


def test_conda_env_pins_equal_the_lock():
    env = yaml.safe_load((REPO / "workflow" / "envs" / "td3.yaml").read_text())
    pip = next(d["pip"] for d in env["dependencies"] if isinstance(d, dict) and "pip" in d)
    lock = lock_pins()
    pins = [p for p in pip if not p.startswith("-")]
    assert pins, "workflow/envs/td3.yaml lists no pip packages"
    for pin in pins:
        name, sep, version = pin.partition("==")
        assert sep, f"workflow/envs/td3.yaml: {pin!r} is not pinned with =="
        assert norm(name) in lock, f"workflow/envs/td3.yaml: {name} is not in environment.lock"
        assert version == lock[norm(name)], (
            f"workflow/envs/td3.yaml pins {name}=={version}, environment.lock {lock[norm(name)]}"
        )


def test_pyproject_names_its_dependencies_without_versions():
    deps = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["dependencies"]
    lock = lock_pins()
    for dep in deps:
        assert re.fullmatch(r"[A-Za-z0-9._-]+", dep), f"pyproject.toml: {dep!r} pins a version; pin in environment.lock"
        assert norm(dep) in lock, f"pyproject.toml: {dep} is not in environment.lock"
