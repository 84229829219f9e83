"""Shared pytest fixtures: the methods' presets, and the smoke scale run end to end once.

The tests run on two workers (pytest-xdist, pyproject.toml: -n 2 --dist loadgroup). The smoke run is
a session fixture, and every test that uses it is in the xdist group "smoke": one worker runs them
all, one after another, so the smoke scale trains once, and no two snakemake invocations share its
folder at the same time. A test that asks for `smoke` without the group is refused at collection.
"""

import time

import pytest
from workflow_support import REPO, smoke_config, snakemake

from td3workflow import study_grid

SMOKE_GROUP = "smoke"


@pytest.fixture(scope="module")
def presets():
    return study_grid.load_presets()


@pytest.fixture(scope="session")
def smoke(tmp_path_factory):
    """The whole smoke scale, run once for the tests of the xdist group "smoke"."""
    workdir = tmp_path_factory.mktemp("smoke")
    (workdir / "config.snapshot.yaml").write_text((REPO / "config.yaml").read_text())
    t0 = time.time()
    _, out = snakemake("--cores", "2", *smoke_config(workdir), workdir=workdir)
    print(f"smoke scale end to end: {time.time() - t0:.0f} s")
    (workdir / "snakemake.out").write_text(out)
    return workdir


def pytest_collection_modifyitems(config, items):
    """Every test of the smoke run is in its xdist group: on another worker it would train it again."""
    for item in items:
        groups = [m.args[0] if m.args else m.kwargs.get("name") for m in item.iter_markers("xdist_group")]
        if "smoke" in getattr(item, "fixturenames", ()) and groups != [SMOKE_GROUP]:
            raise pytest.UsageError(f"{item.nodeid} uses the smoke fixture: mark it xdist_group({SMOKE_GROUP!r})")
