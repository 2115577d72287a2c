"""The report's HTML tables: limits per leg, the run's log, files, and a parameter diff.

Every string that came from a log or a mission is escaped here.
"""

from __future__ import annotations

import html
import json
from collections.abc import Sequence
from typing import Any

from ..analysis.limits import QUANTITIES
from ..analysis.run_data import RunView
from ..log import topics as lt

QUANTITY_LABELS = {"speed_h": "horizontal speed", "speed_air_h": "airspeed", "speed_z": "vertical speed",
                   "accel_h": "horizontal accel", "accel_z": "vertical accel"}


def e(v: Any) -> str:
    return html.escape(str(v), quote=True)


def _ratio(q: dict | None) -> str:
    if not q or q.get("max_ratio") is None:
        return "<td>-</td><td>-</td>"
    above = q.get("time_above_s") or 0.0
    cls = ' class="over"' if q["max_ratio"] > 1.0 + 1e-9 else ""
    return f"<td{cls}>{q['max_ratio']:.2f}</td><td{cls}>{above:.1f} s</td>"


def limits_table(v: RunView) -> str:
    """Per leg and in total: the worst flown/limit ratio of each quantity and the time above."""
    head = "".join(f"<th colspan=2>{e(QUANTITY_LABELS[q])}</th>" for q in QUANTITIES)
    sub = "<th>max flown/limit</th><th>time above</th>" * len(QUANTITIES)
    rows = []
    for leg in v.summary.get("legs", []):
        lim = leg.get("limits") or {}
        rows.append(f"<tr><td>{e(leg['waypoint'])}</td>" + "".join(_ratio(lim.get(q)) for q in QUANTITIES)
                    + "</tr>")
    total = (v.summary.get("limits") or {}).get("flown") or {}
    rows.append("<tr class='total'><td>whole run</td>" + "".join(_ratio(total.get(q)) for q in QUANTITIES)
                + "</tr>")
    return (f'<table class="limits"><tr><th rowspan=2>leg</th>{head}</tr><tr>{sub}</tr>'
            f'{"".join(rows)}</table>')


def log_table(v: RunView) -> str:
    """The run's log lines (events, phase changes and arrivals, fallbacks, incursions, notes,
    the outcome) in time order, as the Log panel shows them."""
    lines = sorted(v.data.messages(lt.LOG), key=lambda m: m["t_s"])
    if not lines:
        return "<p>No log lines recorded.</p>"
    body = "".join(f"<tr class='{e(m['level'])}'><td>{m['t_s']:.1f} s</td><td>{e(m['level'])}</td>"
                   f"<td>{e(m['message'])}</td></tr>" for m in lines)
    return f'<table class="log"><tr><th>t</th><th>level</th><th>message</th></tr>{body}</table>'


def links(files: Sequence[tuple[str, str]]) -> str:
    """A list of links to files beside the page (``(label, relative href)``)."""
    items = "".join(f'<li><a href="{e(href)}">{e(label)}</a></li>' for label, href in files)
    return f'<ul class="files">{items}</ul>'


def _flat(d: Any, prefix: str = "") -> dict[str, str]:
    if isinstance(d, dict):
        out: dict[str, str] = {}
        for k, x in d.items():
            out |= _flat(x, f"{prefix}{k}.")
        return out
    return {prefix[:-1]: json.dumps(d)}


def params_of(v: RunView) -> dict[str, str]:
    raw = v.data.attachments.get(lt.PARAMS_ATTACHMENT)
    try:
        return _flat(json.loads(raw)) if raw is not None else {}
    except ValueError:
        return {}


def param_diff(views: Sequence[RunView]) -> str:
    """The parameters that differ between the runs (dotted keys, one column per run)."""
    flat = [params_of(v) for v in views]
    keys = sorted({k for f in flat for k in f})
    diff = [k for k in keys if len({f.get(k, "(absent)") for f in flat}) > 1]
    if not diff:
        return "<p>The runs' parameters are identical.</p>"
    head = "".join(f"<th>run {i + 1}: {e(v.name)}</th>" for i, v in enumerate(views))
    body = "".join(f"<tr><th>{e(k)}</th>" + "".join(f"<td>{e(f.get(k, '(absent)'))}</td>" for f in flat)
                   + "</tr>" for k in diff)
    return f'<table class="params"><tr><th>parameter</th>{head}</tr>{body}</table>'
