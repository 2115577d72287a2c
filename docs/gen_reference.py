"""The reference pages, generated from the code at every ``mkdocs build`` (mkdocs-gen-files).

- ``reference/mission.md``: every mission-file field with its type, unit, bounds and default,
  from the JSON Schema that ``ctgplan schema`` writes (the pydantic models that load a file);
- ``reference/parameters.md``: every parameter of the ``planner:`` block, the same way, with
  each field's description from its class's docstring (``missions/params.py``);
- ``reference/cli.md``: every command's ``--help``, as the command line prints it (typer/click);
- ``reference/exit-codes.md``: the exit-code table (``cli/exit_codes.py``);
- ``reference/log-topics.md``: every topic of the log with its JSON Schema's fields.
"""

from __future__ import annotations

import re
from typing import Any

import mkdocs_gen_files
import typer

from ctgplan.cli.app import app
from ctgplan.cli.exit_codes import MEANING, ExitCode
from ctgplan.missions.json_schema import mission_schema
from ctgplan.reports.log import topics as lt
from ctgplan.reports.log.schemas import schema_of

S = dict[str, Any]
UNITS = (("_fps2", "ft/s²"), ("_ft2", "ft²"), ("_fps", "ft/s"), ("_per_s", "1/s"), ("_ft", "ft"),
         ("_deg", "degrees"), ("_s", "s"), ("_m", "m"), ("_utc", "UTC"))


def unit(name: str) -> str:
    return next((u for suffix, u in UNITS if name.endswith(suffix)), "")


def cell(text: Any) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def type_of(prop: S, defs: S) -> str:
    if "$ref" in prop:
        name = prop["$ref"].split("/")[-1]
        body = defs.get(name, {})
        if "enum" in body:
            return " \\| ".join(f"`{v}`" for v in body["enum"])
        where = "parameters.md" if _is_parameters(name) and not defs.get("_on_parameters") else ""
        return f"[{name}]({where}#{name.lower()})"
    if "enum" in prop:
        return " \\| ".join(f"`{v}`" for v in prop["enum"])
    if "anyOf" in prop or "oneOf" in prop:
        kinds = [type_of(p, defs) for p in prop.get("anyOf", prop.get("oneOf", [])) if p.get("type") != "null"]
        return " or ".join(dict.fromkeys(kinds))
    if prop.get("type") == "array":
        return f"list of {type_of(prop.get('items', {}), defs)}"
    if "const" in prop:
        return f"`{prop['const']}`"
    return str(prop.get("type", "any"))


def _is_parameters(name: str) -> bool:
    return name.endswith("Params") or name == "CtgProfile"


def bounds(prop: S) -> str:
    for alt in [prop, *prop.get("anyOf", [])]:
        lo = alt.get("minimum", alt.get("exclusiveMinimum"))
        hi = alt.get("maximum", alt.get("exclusiveMaximum"))
        if lo is not None or hi is not None:
            left = "(" if "exclusiveMinimum" in alt else "["
            right = ")" if "exclusiveMaximum" in alt else "]"
            return f"{left}{'' if lo is None else f'{lo:g}'}, {'' if hi is None else f'{hi:g}'}{right}"
        if "minItems" in alt or "maxItems" in alt:
            return f"{alt.get('minItems', 0)}-{alt.get('maxItems', '')} items"
    return ""


def default(prop: S) -> str:
    if "default" not in prop:
        return ""
    d = prop["default"]
    if d is None or d == "":
        return ""
    if isinstance(d, dict):
        return "(its fields' defaults)"
    return f"`{d:.6g}`" if isinstance(d, float) else f"`{d}`"


def table(body: S, defs: S) -> list[str]:
    required = set(body.get("required", ()))
    rows = ["| field | type | unit | bounds | default | description |", "|---|---|---|---|---|---|"]
    for name, prop in body.get("properties", {}).items():
        mark = " (required)" if name in required else ""
        rows.append(f"| `{name}`{mark} | {type_of(prop, defs)} | {unit(name)} | {bounds(prop)} | "
                    f"{cell(default(prop))} | {cell(prop.get('description', ''))} |")
    return rows


def mission_page(schema: S) -> str:
    defs = schema["$defs"]
    out = ["# Mission file reference", "",
           "Generated from the models that load a mission file (the JSON Schema `ctgplan schema` "
           "writes). Units are in the field names: `_ft` feet, `_fps` ft/s, `_fps2` ft/s², `_s` "
           "seconds, `_deg` degrees. How the fields fit together, with examples: "
           "[Mission files](../guide/mission-files.md).", "", "## The file", ""]
    out += table(schema, defs)
    for name, body in defs.items():
        if _is_parameters(name) or "properties" not in body:
            continue
        out += ["", f"## {name}", "", cell(body.get("description", "")), ""] + table(body, defs)
    return "\n".join(out) + "\n"


def parameters_page(schema: S) -> str:
    defs = {**schema["$defs"], "_on_parameters": True}
    out = ["# Parameters", "",
           "The `planner:` block of a mission, a `vehicle:` file, `set_parameters` events and "
           "`--set SECTION.KEY=VALUE` all set these (generated from `missions/params.py`). The "
           "built-in values are the thesis's Renegade helicopter (§2.5).", ""]
    for name in ("Params", "VehicleParams", "MilpParams", "CtgParams", "CtgProfile", "GuidanceParams",
                 "LocalGoalParams", "ContourParams", "TakeoffParams", "LandingParams", "SimulationParams"):
        body = defs[name]
        out += [f"## {name}", "", cell(body.get("description", "")), ""] + table(body, defs) + [""]
    return "\n".join(out)


def cli_page() -> str:
    root = typer.main.get_command(app)
    out = ["# Command line", "", "Every command's `--help`, as `ctgplan` prints it. "
           "Exit codes: [the table](exit-codes.md).", ""]

    def walk(cmd: Any, path: list[str]) -> None:
        # typer's own click: its Context class, and groups known by their list_commands
        ctx = cmd.context_class(cmd, info_name=" ".join(path), terminal_width=100, max_content_width=100)
        text = cmd.get_help(ctx)
        level = "#" * min(len(path) + 1, 4)
        out.extend([f"{level} `{' '.join(path)}`", "", "```text", text, "```", ""])
        if hasattr(cmd, "list_commands"):
            for name in cmd.list_commands(ctx):
                sub = cmd.get_command(ctx, name)
                if sub is not None and not sub.hidden:
                    walk(sub, [*path, name])

    walk(root, ["ctgplan"])
    return "\n".join(out)


def exit_codes_page() -> str:
    rows = ["# Exit codes", "", "The same table for every command (`cli/exit_codes.py`).", "",
            "| code | name | meaning |", "|---|---|---|"]
    rows += [f"| {int(c)} | {c.name} | {cell(MEANING[c])} |" for c in ExitCode]
    return "\n".join(rows) + "\n"


def fields(body: S, prefix: str = "") -> list[str]:
    rows = []
    for name, prop in body.get("properties", {}).items():
        path = f"{prefix}{name}"
        rows.append(f"| `{path}` | {prop.get('type', '')} | {cell(prop.get('description', ''))} |")
        if prop.get("type") == "object":
            rows += fields(prop, f"{path}.")
        elif prop.get("type") == "array" and prop.get("items", {}).get("type") == "object":
            rows += fields(prop["items"], f"{path}[].")
    return rows


def topics_page() -> str:
    doc = re.sub(r":mod:`\.?(\w+)`", r"`\1`", lt.__doc__ or "")
    out = ["# Log topics", "", "One MCAP file per run (`run.mcap`). " + re.sub(r"\s+", " ", doc.split("\n\n")[0]),
           "", "```text", doc.split("\n\n", 1)[1].split("\n\nFoxglove")[0].strip(), "```", "",
           "Foxglove" + doc.split("\n\nFoxglove", 1)[1].split("\n\n")[0], ""]
    for topic in lt.JSON_TOPICS:
        body = schema_of(topic)
        out += [f"## `{topic}`", "", cell(body.get("description", "")), "",
                "| field | type | description |", "|---|---|---|"] + fields(body) + [""]
    return "\n".join(out)


def main() -> None:
    schema = mission_schema()
    pages = {"reference/mission.md": mission_page(schema), "reference/parameters.md": parameters_page(schema),
             "reference/cli.md": cli_page(), "reference/exit-codes.md": exit_codes_page(),
             "reference/log-topics.md": topics_page()}
    for path, text in pages.items():
        with mkdocs_gen_files.open(path, "w") as f:
            f.write(text)
        mkdocs_gen_files.set_edit_path(path, "gen_reference.py")


main()
