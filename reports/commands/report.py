"""``ctgplan report``: HTML and PNG reports from run logs alone (``write_report``).

Reads each log (``log.reader``), rebuilds what the report needs from it alone
(``analysis.run_data``) and renders the page (``drawing.report_html``) into a
staged folder that replaces ``out`` whole, under its lock.
"""

from __future__ import annotations

from pathlib import Path

from ...missions.errors import InputError
from ..analysis.run_data import run_view
from ..drawing.report_html import Report, render_report, render_summary
from ..files.outputs import locked_folder, staged
from ..log.reader import LogError, read_log


def log_path(p: Path) -> Path:
    """A run folder means its run.mcap (or the .part of a run that was killed)."""
    if p.is_dir():
        for name in ("run.mcap", "run.mcap.part"):
            if (p / name).exists():
                return p / name
        raise LogError(f"{p}: no run.mcap in this folder")
    return p


def write_report(logs: list[Path], out: Path, overwrite: bool = False, full: bool = True
                 ) -> Report:
    """The report of ``logs`` in ``out``: locked while written, staged, replaced whole.

    ``full`` False writes the comparison alone (one table row per run, linking to its
    folder) instead of every run's section: the page of a large batch.
    A report that fails half-way leaves ``out`` as it was (no empty index.html).
    """
    with locked_folder(out, "report"):
        if (out / "index.html").exists() and not overwrite:
            raise InputError(f"{out}: already holds a report; use --overwrite to replace it")
        with staged(out) as tmp:
            report = _render(logs, tmp, None if full else out)
    report.index = out / report.index.name
    report.pngs = [out / p.name for p in report.pngs]
    return report


def _render(logs: list[Path], out: Path, summary_of: Path | None) -> Report:
    views, errors = [], []
    for p in logs:
        try:
            views.append(run_view(read_log(log_path(Path(p)))))
        except LogError as exc:
            errors.append(str(exc))
        except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
            # a log whose messages are not what ctgplan writes: reported as such, the
            # other logs still reported
            errors.append(f"{p}: a message of the log is malformed ({type(exc).__name__}: "
                          f"{str(exc)[:200]})")
    if not views:          # nothing to report: no page at all, so the next report is not refused
        raise InputError("; ".join(errors) or "no log to report")
    if summary_of is not None:
        return render_summary(views, errors, out, summary_of)
    return render_report(views, errors, out)
