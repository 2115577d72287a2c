"""``export``: a run's log as a QGroundControl plan, GeoJSON, KML or CSV file.

The run (a folder with ``run.mcap``, or the file) is read whole; the mission
comes from the log's attachments. The output file is written whole under a
temporary name, with its folder locked; its path is the user's, never
derived from the log.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..analysis.run_data import run_view
from ..files.exports import export_text
from ..files.outputs import check_output_file, locked_file, write_bytes
from ..log.reader import read_log
from .report import log_path


@dataclass(frozen=True)
class Exported:
    path: Path
    bytes: int
    samples: int


def export_string(run: Path, fmt: str, tolerance_ft: float = 10.0, alt_frame: str = "relative"
                  ) -> str:
    """The export of ``run`` as text (for standard output)."""
    return export_text(run_view(read_log(log_path(Path(run)))), fmt, tolerance_ft, alt_frame)


def export_run(run: Path, fmt: str, out: Path, tolerance_ft: float = 10.0,
               alt_frame: str = "relative", overwrite: bool = False) -> Exported:
    out = Path(out)
    check_output_file(out, overwrite)               # refused before the log is read
    view = run_view(read_log(log_path(Path(run))))
    text = export_text(view, fmt, tolerance_ft, alt_frame)
    with locked_file(out, overwrite, "export"):      # checked again, held until the rename
        write_bytes(out, text)
    return Exported(out, len(text.encode()), len(view.t))
