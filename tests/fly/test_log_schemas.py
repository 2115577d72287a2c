"""Every /ctgplan/* channel carries a JSON Schema a viewer can read, and every
message of every example log validates against it.

Two readers are checked: the ``jsonschema`` library (draft 2020-12, every object closed
with ``additionalProperties: false``, so a key the schema does not name fails) and a port
of the rules of Foxglove Studio's and Lichtblick's JSON-schema parser
(``packages/mcap-support/src/parseJsonSchema.ts``): ``properties`` on every object,
``type`` one string of object/array/string/number/integer/boolean, array items never
arrays, ``oneOf`` only of numeric ``const`` values. Anything else throws there and the
topic does not load.
"""

from __future__ import annotations

import json

import jsonschema
import numpy as np
import pytest
from mcap.reader import make_reader
from typer.testing import CliRunner

from ctgplan.cli.app import app
from ctgplan.reports.log import topics as lt
from ctgplan.reports.log.messages import rows
from ctgplan.reports.log.reader import RunData, read_log
from ctgplan.reports.log.schemas import schema_of

from .conftest import EXAMPLES

SCALARS = {"string", "number", "integer", "boolean"}
EXAMPLE_MISSIONS = sorted(p.name for p in EXAMPLES.glob("*.yaml"))


def viewer_fields(schema: dict, path: str = "") -> list[str]:
    """The plottable field paths the viewer's parser derives; raises where it would throw."""
    if schema.get("type") != "object":
        raise ValueError(f"{path or 'root'}: expected type object, got {schema.get('type')!r}")
    if not isinstance(schema.get("properties"), dict):
        raise ValueError(f"{path or 'root'}: no properties (Object.entries(undefined) throws)")
    out = []
    for name, field in schema["properties"].items():
        here = f"{path}.{name}" if path else name
        if "oneOf" in field:
            if not all(isinstance(a.get("const"), (int, float)) for a in field["oneOf"]):
                raise ValueError(f"{here}: oneOf alternatives must have number values")
            out.append(here)
            continue
        kind = field.get("type")
        if kind in SCALARS:
            out.append(here)
        elif kind == "object":
            out += viewer_fields(field, here)
        elif kind == "array":
            item = field.get("items", {}).get("type")
            if item == "object":
                out += viewer_fields(field["items"], here + "[]")
            elif item in SCALARS:
                out.append(here + "[]")
            else:
                raise ValueError(f"{here}: unsupported array item type {item!r}")
        else:
            raise ValueError(f"{here}: unsupported type {kind!r}")
    return out


def _closed(schema: dict, path: str = "") -> list[str]:
    """Objects of ``schema`` that would accept keys they do not name."""
    bad = []
    if schema.get("type") == "object" and schema.get("additionalProperties") is not False:
        bad.append(path or "root")
    for name, field in schema.get("properties", {}).items():
        bad += _closed(field, f"{path}.{name}")
    if "items" in schema:
        bad += _closed(schema["items"], path + "[]")
    return bad


@pytest.mark.parametrize("topic", lt.JSON_TOPICS)
def test_every_schema_loads_in_the_viewer_and_names_every_key(topic):
    schema = schema_of(topic)
    jsonschema.Draft202012Validator.check_schema(schema)
    fields = viewer_fields(schema)
    assert fields and _closed(schema) == []
    # units are in the descriptions of the numbers a user plots
    for name, field in schema["properties"].items():
        assert field.get("description"), f"{topic}.{name} has no description"


def assert_log_valid(log: RunData, path) -> dict[str, int]:
    """Every message of ``log`` against the schema its channel carries (read from the
    file, not from the code); returns the number of messages per topic."""
    counts: dict[str, int] = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        validators: dict[int, jsonschema.Draft202012Validator] = {}
        for schema, channel, message in reader.iter_messages():
            if channel.message_encoding != "json":
                continue
            assert schema is not None and schema.encoding == "jsonschema", channel.topic
            if channel.id not in validators:
                carried = json.loads(schema.data)
                assert carried == schema_of(channel.topic)
                viewer_fields(carried)
                validators[channel.id] = jsonschema.Draft202012Validator(carried)
            data = json.loads(message.data)
            errors = sorted(validators[channel.id].iter_errors(data), key=str)
            assert not errors, f"{channel.topic} at {message.log_time / 1e9:g} s: {errors[0].message}"
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    assert {t: n for t, n in counts.items() if t not in lt.SKIPPED_ON_READ} == {
        t: len(ms) for t, ms in log.topics.items() if t != lt.LOG}
    # one truth message per sample of /ctgplan/state
    assert counts.get(lt.TRUTH, 0) == sum(len(m["t_s"]) for m in log.topics.get(lt.STATE, []))
    return counts


@pytest.mark.parametrize("mission", EXAMPLE_MISSIONS)
def test_every_message_of_every_example_log_validates(flown, mission):
    f = flown(mission)
    counts = assert_log_valid(f.log, f.out / "run.mcap")
    assert {lt.STATE, lt.STEP, lt.TIMING, lt.LEG, lt.MAP, lt.TRANSITION, lt.OUTCOME} <= set(counts)
    # the plottable step fields are there once the vehicle flies
    late = [s for s in f.log.messages(lt.STEP) if s["phase"] == "leg" and s["solves"]][3]
    for key in ("status_code", "objective", "speed_bound_fps", "speed_h_fps", "agl_ft",
                "distance_to_waypoint_ft"):
        assert isinstance(late.get(key), (int, float)), key
    timing = [m for m in f.log.messages(lt.TIMING) if m["source"] == "step"]
    assert all(m["solve_s"] == pytest.approx(sum(v["solve_s"] for v in m["formulations"].values()))
               for m in timing)
    # every step's latency is timed, and its parts add up to it
    assert [m["t_s"] for m in timing] == [s["t_s"] for s in f.log.messages(lt.STEP)]
    for m in timing:
        parts = m["maps_s"] + m["task_s"] + m["build_s"] + m["solve_s"]
        assert m["total_s"] == pytest.approx(parts, abs=1e-9) or \
            (m["task_s"] == 0 and m["total_s"] <= parts), m
    lat = f.summary["step_latency_s"]
    assert lat["max"] == pytest.approx(max(m["total_s"] for m in timing))
    assert f.summary["steps_over_period"] == sum(m["total_s"] > 1.0 for m in timing)


def test_fallbacks_events_and_incursions_validate_too(tmp_path):
    """The optional fields: a pop-up zone over the vehicle (an incursion, infeasible plans,
    fallbacks), a removed building, forced solver failures."""
    text = (EXAMPLES / "city_tour.yaml").read_text() + (
        "  - {at_s: 3, remove_obstacle: A1}\n"
        "  - {at_s: 5, add_no_fly_zone: {name: OVER, north_ft: 0, east_ft: 0, radius_ft: 600}}\n"
        "planner:\n  simulation: {fail_solves_at_s: [2, 3]}\n")
    mission = tmp_path / "m.yaml"
    mission.write_text(text)
    r = CliRunner().invoke(app, ["fly", str(mission), "--out", str(tmp_path / "run"), "--max-sim-s", "12"])
    assert r.exit_code in (5, 7), r.output
    log = read_log(tmp_path / "run" / "run.mcap")
    counts = assert_log_valid(log, tmp_path / "run" / "run.mcap")
    assert counts[lt.EVENT] == 2 and counts.get(lt.INCURSION, 0) >= 1
    steps = {m["t_s"]: m for m in log.messages(lt.STEP)}
    assert steps[2.0]["fallback"] == "plan" and "fallback" not in steps[1.0]


def test_the_truth_topic_is_every_state_sample_in_ft_and_in_metres(flown):
    f = flown("city_block.yaml")
    with open(f.out / "run.mcap", "rb") as fh:
        truth = [(m.log_time, json.loads(m.data)) for _, ch, m in make_reader(fh).iter_messages()
                 if ch.topic == lt.TRUTH]
    states = f.log.messages(lt.STATE)
    t = np.concatenate([m["t_s"] for m in states])
    x = np.concatenate([rows(m) for m in states])
    assert [m["t_s"] for _, m in truth] == t.tolist()
    # logged at its sample time, from the log's UTC anchor
    assert [ns for ns, _ in truth] == [f.log.anchor_ns + lt.ns(v) for v in t]
    speed = np.array([m["speed_h_fps"] for _, m in truth])
    assert np.allclose(speed, np.hypot(x[:, 3], x[:, 4]))
    assert np.allclose([m["speed_h_mps"] for _, m in truth], speed * 0.3048)
    assert np.allclose([m["alt_m"] for _, m in truth], x[:, 2] * 0.3048)
    assert np.allclose([m["accel_z_fps2"] for _, m in truth], x[:, 8])
    agl = np.concatenate([m["terrain_ft"] for m in states])
    assert np.allclose([m["agl_ft"] for _, m in truth], agl)
