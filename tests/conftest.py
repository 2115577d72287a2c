"""Shared fixtures: the example missions, small environments, small real DEM files."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

# CI runs the property tests on a fixed sequence of examples (reproducible); run
# `pytest --hypothesis-profile=explore` to search new ones. No deadline: Hypothesis's
# default (200 ms an example) is a timed test, which fails on a loaded shared machine
# (speed goals live in `make bench`); two properties still had it.
settings.register_profile("ci", derandomize=True, deadline=None)
settings.register_profile("explore", derandomize=False, max_examples=50, deadline=None)
settings.load_profile("ci")

REPO = Path(__file__).resolve().parents[1]
EXAMPLES = REPO / "missions" / "examples"


@pytest.fixture(scope="session")
def examples_dir() -> Path:
    return EXAMPLES


@pytest.fixture(scope="session")
def jacksboro_array():
    """The raw USGS array (metres), its north edge and west edge (degrees)."""
    from matplotlib import cbook

    dem = cbook.get_sample_data("jacksboro_fault_dem.npz")
    return np.asarray(dem["elevation"]), float(dem["ymin"]), float(dem["xmin"])


def write_mission(tmp_path: Path, text: str, name: str = "m.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Under pytest-xdist (worksteal, k workers) every worker's first share of the
    collection starts with tests of ``tests/fly``, so that each pre-flies its part of the
    example flights (``tests/fly/conftest.py``) at once instead of after the CLI tests,
    while the other waits on a flight it needs. Modules of ``tests/fly`` stay whole.
    Alone, the order is the collection's."""
    k = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    if k <= 1:
        return
    fly_dir = Path(__file__).parent / "fly"
    fly = [it for it in items if fly_dir in Path(it.path).parents]
    rest = [it for it in items if fly_dir not in Path(it.path).parents]
    modules: list[list[pytest.Item]] = []
    for it in fly:                                  # whole modules, in order
        if modules and modules[-1][0].path == it.path:
            modules[-1].append(it)
        else:
            modules.append([it])
    groups: list[list[pytest.Item]] = [[] for _ in range(k)]
    for j, mod in enumerate(modules):               # about an equal count of tests each
        target = min(k - 1, sum(len(m) for m in modules[:j]) * k // max(len(fly), 1))
        groups[target] += mod
    order: list[pytest.Item] = []
    left = len(items)
    for j in range(k):                              # the share sizes worksteal hands out
        size = left // (k - j)
        take = max(size - len(groups[j]), 0)
        order += groups[j] + rest[:take]
        rest = rest[take:]
        left -= size
    items[:] = order + rest
