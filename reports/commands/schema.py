"""``schema``: the mission file's JSON Schema (whole, under a temporary name)."""

from __future__ import annotations

import json
from pathlib import Path

from ...missions.json_schema import mission_schema
from ..files.outputs import locked_file, write_bytes


def schema_text() -> str:
    return json.dumps(mission_schema(), indent=1, ensure_ascii=False) + "\n"


def write_schema(out: Path, overwrite: bool = False) -> Path:
    out = Path(out)
    with locked_file(out, overwrite, "schema"):
        write_bytes(out, schema_text())
    return out
