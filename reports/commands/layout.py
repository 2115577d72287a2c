"""``layout``: write the Foxglove layout for ctgplan logs (whole, under a temporary name)."""

from __future__ import annotations

import json
from pathlib import Path

from ...missions.errors import OutputError
from ..files.layout import layout
from ..files.outputs import ensure_folder, locked_folder, write_bytes


def write_layout(out: Path, overwrite: bool = False) -> Path:
    out = Path(out)
    if out.exists() and not overwrite:
        raise OutputError(f"{out}: already exists; use --overwrite to replace it")
    folder = ensure_folder(out.parent if str(out.parent) else Path("."))
    with locked_folder(folder, "layout"):
        write_bytes(out, json.dumps(layout(), indent=1) + "\n")
    return out
