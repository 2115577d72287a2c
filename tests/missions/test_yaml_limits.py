"""Mission YAML as an attacker writes it: duplicate keys, alias bombs, deep nesting, huge files."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from ctgplan.cli.app import app
from ctgplan.missions.errors import MissionError
from ctgplan.missions.loader import load_mission, parse_mission
from ctgplan.missions.yamlsafe import MAX_BYTES, load_yaml

EXAMPLES = Path(__file__).resolve().parents[2] / "missions" / "examples"
runner = CliRunner()


def _problem(text: str) -> str:
    with pytest.raises(MissionError) as exc:
        parse_mission(text, file=Path("m.yaml"), base_dir=EXAMPLES)
    return exc.value.report()


def test_a_duplicate_key_is_an_error_naming_both_lines():
    text = (EXAMPLES / "city_block.yaml").read_text()
    lines = text.splitlines()
    first = next(i for i, line in enumerate(lines) if line.startswith("waypoints:")) + 1
    text += "\nwaypoints:\n  - {name: X, type: 0, north_ft: 0, east_ft: 0, alt_ft: 100}\n"
    second = len(lines) + 2
    msg = _problem(text)
    assert f"m.yaml:{second}: duplicate key 'waypoints' (first on line {first})" in msg
    # inside an item too
    msg = _problem(text.replace("waypoints:\n  - {name: X,", "waypoints_:\n  - {name: X,")
                   .replace("type: 1, north_ft", "type: 1, type: 0, north_ft", 1))
    assert "duplicate key 'type'" in msg


def _never_constructed(monkeypatch):
    """Fail if the YAML document is built (the checks must refuse it from its nodes)."""
    from ctgplan.missions import yamlsafe

    def construct(self, node):
        raise AssertionError("the document was constructed")

    monkeypatch.setattr(yamlsafe.LOADER, "construct_document", construct)


def test_an_alias_bomb_is_refused_from_its_nodes_without_expanding_it(monkeypatch):
    bomb = ["a: &a [x, x, x, x, x, x, x, x, x, x]"]
    for i in range(1, 9):
        bomb.append(f"{chr(97 + i)}: &{chr(97 + i)} [" + ", ".join([f"*{chr(96 + i)}"] * 10) + "]")
    text = "\n".join(bomb) + "\n"
    assert len(text) < 1200                       # 10^9 values once expanded
    with monkeypatch.context() as m:
        _never_constructed(m)
        with pytest.raises(MissionError, match="expands to more than"):
            load_yaml(text)
    # aliases as such are fine
    assert load_yaml("a: &x [1, 2]\nb: *x\n")[0] == {"a": [1, 2], "b": [1, 2]}


def test_a_recursive_alias_and_deep_nesting_are_refused():
    with pytest.raises(MissionError, match="refers to the item that contains it"):
        load_yaml("a: &a [1, *a]\n")
    deep = "a: " + "[" * 5000 + "]" * 5000 + "\n"
    with pytest.raises(MissionError, match="nesting deeper than"):
        load_yaml(deep)
    block = "".join("  " * i + f"k{i}:\n" for i in range(100)) + "  " * 100 + "v: 1\n"
    with pytest.raises(MissionError, match="nesting deeper than"):
        load_yaml(block)


def test_a_huge_file_is_refused_before_it_is_read(tmp_path, monkeypatch):
    big = tmp_path / "big.yaml"
    big.write_text("name: x\n" + "# padding\n" * 400_000)          # 4 MB
    assert big.stat().st_size > 4 * MAX_BYTES
    import os

    from ctgplan.missions import yamlsafe

    real_read, read = os.read, []
    monkeypatch.setattr(os, "read", lambda fd, n: read.append(n) or real_read(fd, n))
    monkeypatch.setattr(yamlsafe, "LOADER", None)          # parsing would fail loudly
    r = runner.invoke(app, ["validate", str(big)])
    assert r.exit_code == 2 and "at most 1,000,000" in r.output
    assert read == []                                      # refused from its size alone
    with pytest.raises(MissionError, match="at most"):
        load_mission(big)


def test_an_alias_bomb_in_a_mission_is_one_line_through_the_cli(tmp_path, monkeypatch):
    text = (EXAMPLES / "city_block.yaml").read_text()
    bomb = "\n".join(["x0: &x0 [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]"] + [
        f"x{i}: &x{i} [" + ", ".join([f"*x{i - 1}"] * 10) + "]" for i in range(1, 8)])
    m = tmp_path / "m.yaml"
    m.write_text(text + "\nevents:\n  - at_s: 1\n    set_parameters:\n" +
                 "\n".join("      " + line for line in bomb.splitlines()) + "\n")
    _never_constructed(monkeypatch)
    r = runner.invoke(app, ["validate", str(m)])
    assert r.exit_code == 2 and "expands to more than" in r.output


def test_schema_errors_do_not_hide_reference_errors():
    text = (EXAMPLES / "jacksboro.yaml").read_text()
    text = text.replace("type: 3, lat", "type: 9, lat")                      # a schema error
    text = text.replace("move_waypoint: {name: W4,", "move_waypoint: {name: W44,")  # a reference
    msg = _problem(text)
    assert "expected a waypoint type 0-7" in msg
    assert "events[1].move_waypoint.name = 'W44': no waypoint of this name in the file" in msg


def test_names_of_any_type_in_a_broken_file_are_problems_not_crashes():
    # found by the mutation property: a list as a building's name next to a schema error
    text = (EXAMPLES / "city_block.yaml").read_text().replace("name: T1,", "name: [],")
    msg = _problem(text)
    assert "buildings[0].name" in msg


# scalars PyYAML's safe constructor reads in its own ways (YAML 1.1): octal, hex, binary and
# sexagesimal numbers, underscores, infinities, booleans, nulls, timestamps, quoted numbers
_SCALARS = ["012", "0x1F", "0b101", "1_000", "+12", "-0", "0", "190:20:30", "1.5", "-.5", "0.",
            "1_000.5", "1.5e+3", "6.8523015e+5", ".inf", "-.Inf", ".NaN", "yes", "No", "off", "~", "null",
            "2001-12-14", "2001-12-14t21:59:43.10-05:00", "'12'", '"1.5"', "abc", "1e5", "0o17"]
_DOCS = ["{" + ", ".join(f"k{i}: {v}" for i, v in enumerate(_SCALARS)) + "}",
         "base: &b {speed: 3, list: [1, 2.5, x]}\nuse: *b\nmore: [*b, *b]\n",
         "defaults: &d {a: 1, b: 2}\nmerged: {<<: *d, c: 3}\n",       # a merge key
         "set: !!set {a, b}\nbin: !!binary aGVsbG8=\n", "[1, [2, [3, {4: five}]]]\n", "7\n", "~\n"]


@pytest.mark.parametrize("text", _DOCS + [p.read_text() for p in sorted(EXAMPLES.glob("*.yaml"))])
def test_the_document_is_what_pyyaml_constructs(text):
    import math

    import yaml

    def same(a, b):
        if isinstance(a, float) and isinstance(b, float) and math.isnan(a):
            return math.isnan(b)
        if isinstance(a, dict):
            return isinstance(b, dict) and list(a) == list(b) and all(same(a[k], b[k]) for k in a)
        if isinstance(a, list):
            return isinstance(b, list) and len(a) == len(b) and all(map(same, a, b))
        return type(a) is type(b) and a == b

    ours, _ = load_yaml(text)
    assert same(ours, yaml.load(text, Loader=yaml.SafeLoader))
    # an alias is the same object, as PyYAML makes it
    if "use: *b" in text:
        assert ours["use"] is ours["base"] and ours["more"][0] is ours["base"]
