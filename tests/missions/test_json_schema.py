"""``ctgplan schema``: the mission JSON Schema checks every example and refuses mistakes."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import pytest
import yaml
from typer.testing import CliRunner

from ctgplan.cli.app import app
from ctgplan.missions.json_schema import field_docs, mission_schema

EXAMPLES = Path(__file__).resolve().parents[2] / "missions" / "examples"
runner = CliRunner()


@pytest.fixture(scope="module")
def validator():
    schema = mission_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.yaml")), ids=lambda p: p.name)
def test_every_example_validates(validator, path):
    errors = list(validator.iter_errors(yaml.safe_load(path.read_text())))
    assert not errors, [e.message for e in errors]


@pytest.mark.parametrize("edit, where", [
    (lambda m: m.update(buildngs=[]), "buildngs"),                                 # mistyped key
    (lambda m: m["waypoints"][0].update(type=9), "9"),                             # out of range
    (lambda m: m["waypoints"][0].update(alt_ref="sea"), "sea"),                    # not a choice
    (lambda m: m.update(planner={"ctg": {"spacing": 10}}), "spacing"),             # planner key
    (lambda m: m.update(planner={"milp": {"horizon_steps": 0}}), "0"),             # planner bound
    (lambda m: m["start"].pop("north_ft"), "start"),                               # one position
    (lambda m: m["start"].update(lat=34.6, lon=-117.3), "start"),                  # two positions
    (lambda m: m["buildings"][0].pop("width_ft"), "buildings/0"),                  # no shape
    (lambda m: m["buildings"][0].update(outline_ft=[[0, 0], [0, 9], [9, 0]]), "buildings/0"),
])
def test_a_mistake_is_refused_and_named(validator, edit, where):
    m = yaml.safe_load((EXAMPLES / "city_block.yaml").read_text())
    edit(m)
    errors = list(validator.iter_errors(m))
    assert errors and any(where in e.message or where == "/".join(map(str, e.absolute_path))
                          for e in errors), [e.message for e in errors]


def test_parameters_carry_their_docstring_descriptions_and_defaults():
    defs = mission_schema()["$defs"]
    spacing = defs["CtgProfile"]["properties"]["spacing_ft"]
    assert spacing["default"] == 50.0 and spacing["description"].startswith("node spacing")
    assert field_docs("A.\n\na, b: two fields\n    go on\nc: one\n") == {
        "a": "two fields go on", "b": "two fields go on", "c": "one"}
    # every parameter of every group is described
    for name in ("CtgParams", "CtgProfile", "VehicleParams", "MilpParams", "GuidanceParams",
                 "SimulationParams", "TakeoffParams", "LandingParams"):
        missing = [f for f, p in defs[name]["properties"].items() if "description" not in p]
        assert not missing, (name, missing)


def test_the_cli_writes_it_to_a_file_or_standard_output(tmp_path):
    r = runner.invoke(app, ["schema"])
    assert r.exit_code == 0 and json.loads(r.stdout) == mission_schema()
    out = tmp_path / "mission.schema.json"
    assert runner.invoke(app, ["schema", "--out", str(out)]).exit_code == 0
    assert json.loads(out.read_text()) == mission_schema()
    r = runner.invoke(app, ["schema", "--out", str(out)])
    assert r.exit_code == 2 and "--overwrite" in r.stderr


def test_every_mission_field_is_described_for_the_reference_and_the_editor():
    from ctgplan.missions.json_schema import mission_schema

    schema = mission_schema()
    bodies = {"the file": schema, **{n: b for n, b in schema["$defs"].items() if "properties" in b}}
    missing = [f"{name}.{field}" for name, body in bodies.items()
               for field, prop in body["properties"].items() if not prop.get("description")
               and "$ref" not in prop]
    assert missing == []
