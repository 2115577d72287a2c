"""Shared fixtures: the example missions, small environments, small real DEM files."""

from __future__ import annotations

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
