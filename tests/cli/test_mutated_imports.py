"""Property: a mutated QGroundControl plan or GeoJSON file never crashes ctgplan.

The same mutations as the mission property (``test_mutated_missions.py``):
values of every type and size put anywhere in the file, keys deleted or
added, list items duplicated, the text cut or spliced. ``import-plan`` on the
plan and ``validate`` on a mission naming the GeoJSON: never exit 1, never a
traceback, within a few seconds, no file outside the one asked for.
"""

from __future__ import annotations

import copy
import json
import os
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from ctgplan.cli.app import app

from .test_mutated_missions import _check, mutate_once

DATA = Path(__file__).resolve().parents[1] / "missions" / "data"
EXAMPLES_N = int(os.environ.get("CTGPLAN_FUZZ_EXAMPLES", "40"))    # 1,000 once by hand
GEOJSON = {"type": "FeatureCollection", "features": [
    {"type": "Feature", "id": "way/1", "properties": {"height": "12", "building:levels": "4"},
     "geometry": {"type": "Polygon", "coordinates": [[[-117.299, 34.603], [-117.2985, 34.603],
                                                       [-117.2985, 34.6035], [-117.299, 34.603]]]}},
    {"type": "Feature", "id": "relation/2", "properties": {},
     "geometry": {"type": "MultiPolygon", "coordinates": [
         [[[-117.297, 34.601], [-117.2965, 34.601], [-117.2965, 34.6015], [-117.297, 34.601]]]]}}]}
MISSION = """\
name: g
origin: {lat: 34.6, lon: -117.3}
start: {north_ft: 0, east_ft: 0, alt_ft: 0}
takeoff: normal
obstacle_files: [{file: b.geojson, kind: KIND}]
waypoints: [{name: A, type: 1, north_ft: 100, east_ft: 0, alt_ft: 60}]
landing: normal
"""


@st.composite
def mutated_json(draw, doc) -> str:
    doc = copy.deepcopy(doc)
    for _ in range(draw(st.integers(1, 3))):
        mutate_once(draw, doc)
    text = json.dumps(doc, default=str)
    cut = draw(st.sampled_from(["none", "none", "truncate", "splice"]))
    if cut == "truncate":
        text = text[:draw(st.integers(0, len(text)))]
    elif cut == "splice":
        at = draw(st.integers(0, len(text)))
        text = text[:at] + draw(st.sampled_from(["{", "]", ",", "[[[[", "NaN", "1e999", '"'])) + text[at:]
    return text


def _no_strays(root: Path, allowed: set[Path]) -> None:
    strays = [p for p in root.rglob("*") if p.is_file() and p not in allowed]
    assert strays == [], strays


@settings(max_examples=EXAMPLES_N, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(text=mutated_json(json.loads((DATA / "mojave.plan").read_text())))
def test_mutated_plans_never_crash(text):
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        plan, out = root / "p.plan", root / "out" / "m.yaml"
        plan.write_text(text, encoding="utf-8")
        r = CliRunner().invoke(app, ["import-plan", str(plan), "--out", str(out)])
        _check(r)
        assert r.exit_code in (0, 2), r.output
        _no_strays(root, {plan, out} if r.exit_code == 0 else {plan})   # no lock file either


@settings(max_examples=EXAMPLES_N, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(text=mutated_json(GEOJSON), kind=st.sampled_from(["buildings", "no_fly_zones"]))
def test_mutated_geojson_never_crashes(text, kind):
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        (root / "b.geojson").write_text(text, encoding="utf-8")
        mission = root / "m.yaml"
        mission.write_text(MISSION.replace("KIND", kind))
        cwd = os.getcwd()
        os.chdir(root)
        try:
            r = CliRunner().invoke(app, ["validate", str(mission)])
            _check(r)
            assert r.exit_code in (0, 2, 4), r.output
        finally:
            os.chdir(cwd)
        _no_strays(root, {mission, root / "b.geojson"})
