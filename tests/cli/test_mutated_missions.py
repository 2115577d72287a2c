"""Property: a mutated example mission never crashes or writes outside --out.

Hypothesis mutates the example missions (values of every type and size,
deleted and unknown keys, duplicated and emptied lists, waypoint types, YAML
text cut or spliced) and runs ``validate`` and, when the mission is valid,
a short ``fly``. Whatever it finds: never exit 1 (an internal error), never a
traceback, never a file outside --out (a short `fly` is bounded by `--max-sim-s`). The
``planner:`` parameters are mutated by their own bounds tests: inside their
bounds a parameter can ask for real work (a 5 ft CTG spacing over a large
window is minutes of computation, not a hang).
"""

from __future__ import annotations

import copy
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from ctgplan.cli.app import app

EXAMPLES = Path(__file__).resolve().parents[2] / "missions" / "examples"
MISSIONS = ["city_block.yaml", "city_block_over.yaml", "u_trap.yaml", "city_tour.yaml"]
runner = CliRunner()

values = st.one_of(
    st.none(), st.booleans(), st.integers(-10**6, 10**6), st.integers(10**18, 10**400),
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([1e308, -1e308, 1e-300, 0.0]),
    st.text(max_size=12), st.sampled_from(["../../x", "/etc/passwd", "a/b", "\x00", "é", "*", "-1"]),
    st.lists(st.integers(-5, 5), max_size=3), st.dictionaries(st.text(max_size=5), st.integers(),
                                                              max_size=2))


def _paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    out = [prefix] if prefix else []
    if isinstance(node, dict):
        for k, v in node.items():
            if prefix == () and k == "planner":
                continue
            out += _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _paths(v, prefix + (i,))
    return out


def _parent(doc: Any, path: tuple) -> Any:
    for p in path[:-1]:
        doc = doc[p]
    return doc


def mutate_once(draw, doc: Any) -> None:
    """One mutation at a drawn place of ``doc``: a new value of any type, the key deleted,
    an unknown key beside it, or the list item duplicated."""
    paths = _paths(doc)
    if not paths:
        return
    path = draw(st.sampled_from(paths))
    parent, key = _parent(doc, path), path[-1]
    op = draw(st.sampled_from(["value", "value", "delete", "unknown", "duplicate"]))
    if op == "value":
        parent[key] = draw(values)
    elif op == "delete":
        del parent[key]
    elif op == "unknown" and isinstance(parent, dict):
        parent[draw(st.text(min_size=1, max_size=8))] = draw(values)
    elif op == "duplicate" and isinstance(parent, list):
        parent.append(copy.deepcopy(parent[key]))


@st.composite
def mutated(draw) -> str:
    name = draw(st.sampled_from(MISSIONS))
    doc = yaml.safe_load((EXAMPLES / name).read_text())
    for _ in range(draw(st.integers(1, 3))):
        if draw(st.integers(0, 5)) == 0:          # a waypoint type, valid or not
            wps = doc.get("waypoints")
            if isinstance(wps, list) and wps and isinstance(wps[0], dict):
                wps[draw(st.integers(0, len(wps) - 1))]["type"] = draw(st.integers(-1, 8))
        else:
            mutate_once(draw, doc)
    text = yaml.safe_dump(doc, sort_keys=False, allow_unicode=True)
    cut = draw(st.sampled_from(["none", "none", "none", "truncate", "splice"]))
    if cut == "truncate":
        text = text[:draw(st.integers(0, len(text)))]
    elif cut == "splice":
        at = draw(st.integers(0, len(text)))
        text = text[:at] + draw(st.sampled_from(["{", "]", ": :", "\t", "&a *a", "!!python/object:os.system"
                                                 " x", "\n  - ", "? "])) + text[at:]
    return text


def _check(result) -> None:
    out = result.output + (result.stderr if result.stderr_bytes is not None else "")
    assert result.exit_code != 1, out
    assert "Traceback" not in out and "internal error" not in out, out
    assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(text=mutated(), fly=st.booleans())
def test_mutated_missions_never_crash_hang_or_write_outside_out(text, fly):
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        (root / "work").mkdir()
        mission = root / "work" / "m.yaml"
        mission.write_text(text, encoding="utf-8")
        cwd = os.getcwd()
        os.chdir(root / "work")
        try:
            r = runner.invoke(app, ["validate", str(mission)])
            _check(r)
            if fly and r.exit_code == 0:
                r = runner.invoke(app, ["fly", str(mission), "--out", str(root / "out"),
                                        "--max-sim-s", "4"])
                _check(r)
        finally:
            os.chdir(cwd)
        outside = [p for p in root.rglob("*") if p.is_file() and p != mission
                   and (root / "out") not in p.parents]
        assert outside == [], outside


def test_the_mutations_reach_every_kind_of_item():
    # the strategy does mutate nested items (not only the top level)
    doc = yaml.safe_load((EXAMPLES / "city_tour.yaml").read_text())
    paths = _paths(doc)
    assert any(p[0] == "waypoints" and len(p) == 3 for p in paths)
    assert any(p[0] == "events" and len(p) >= 3 for p in paths)
    assert not any(p[0] == "planner" for p in paths)
    assert math.isfinite(len(paths))
