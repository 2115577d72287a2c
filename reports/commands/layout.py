"""``layout``: write the Foxglove layout for ctgplan logs (whole, under a temporary name)."""

from __future__ import annotations

import json
from pathlib import Path

from ..files.layout import layout
from ..files.outputs import locked_file, write_bytes


def layout_text() -> str:
    return json.dumps(layout(), indent=1) + "\n"


def write_layout(out: Path, overwrite: bool = False) -> Path:
    out = Path(out)
    with locked_file(out, overwrite, "layout"):
        write_bytes(out, layout_text())
    return out
