"""``export``: a run's log as a QGroundControl plan, GeoJSON, KML or CSV file.

The run (a folder with ``run.mcap``, or the file) is read whole; the mission
comes from the log's attachments. The output file is written whole under a
temporary name, with its folder locked; its path is the user's, never
derived from the log.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ...missions.errors import OutputError
from ..analysis.run_data import run_view
from ..files.exports import export_text
from ..files.outputs import ensure_folder, locked_folder, write_bytes
from ..log.reader import read_log
from .report import log_path


@dataclass(frozen=True)
class Exported:
    path: Path
    bytes: int
    samples: int


def export_run(run: Path, fmt: str, out: Path, tolerance_ft: float = 10.0,
               alt_frame: str = "relative", overwrite: bool = False) -> Exported:
    out = Path(out)
    if out.exists() and not overwrite:
        raise OutputError(f"{out}: already exists; use --overwrite to replace it")
    view = run_view(read_log(log_path(Path(run))))
    text = export_text(view, fmt, tolerance_ft, alt_frame)
    folder = ensure_folder(out.parent if str(out.parent) else Path("."))
    with locked_folder(folder, "export"):
        write_bytes(out, text)
    return Exported(out, len(text.encode()), len(view.t))
