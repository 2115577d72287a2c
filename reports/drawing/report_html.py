"""The report page: figures (one PNG each), CTG slices and tables of runs read from logs.

``render_report(views, errors, out)`` writes ``out/index.html``: one
self-contained page (BokehJS and the figures inline, no network access), every
string that came from a mission file or a log escaped. Per run: the summary,
legs and limits tables, the interactive plots (:mod:`.interactive`), the log's
lines, the static PNGs (also written beside the page for CI artifacts), the
CTG maps as they were flown (each rebuilt on the world of its time), and
links to the run's summary and exports written beside the page. Several runs
add a comparison with the parameters that differ. A truncated log is reported
as far as it goes, under a banner.
"""

from __future__ import annotations

import html
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from bokeh.embed import components
from bokeh.resources import Resources

from ...missions.errors import CtgplanError
from ...planner.events import world_at
from ..analysis.run_data import RunView
from ..analysis.timeline import known_at
from ..files.exports import export_text
from ..files.outputs import slug, write_bytes
from ..log import topics as lt
from . import interactive
from . import report_figures as rf
from . import report_tables as tables
from .ctg_figures import horizontal_figure, save, vertical_figure

EXPORTS = (("geojson", "track.geojson", "track, waypoints and obstacles (GeoJSON)"),
           ("kml", "track.kml", "3-D track and obstacles (KML, Google Earth)"),
           ("plan", "route.plan", "the flown route as a QGroundControl plan"),
           ("csv", "track.csv", "truth samples (CSV)"))
FIGURES = (("plan", rf.plan_view), ("profile", rf.profile), ("3d", rf.view_3d),
           ("speeds", rf.speeds), ("planned_vs_flown", rf.planned_vs_flown), ("solve_times", rf.solve_times))


@dataclass
class Report:
    index: Path
    pngs: list[Path] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    runs: list[RunView] = field(default_factory=list)


def _e(v) -> str:
    return html.escape(str(v), quote=True)


def _img(path: Path, alt: str) -> str:
    """A figure beside the page, linked (the page stays small; the PNGs are the files)."""
    return (f'<figure><a href="{_e(path.name)}"><img src="{_e(path.name)}" alt="{_e(alt)}" '
            f'loading="lazy"></a><figcaption>{_e(alt)}</figcaption></figure>')


def _fmt(v, unit: str = "") -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.1f}{unit}" if abs(v) >= 1 or v == 0 else f"{v:.3f}{unit}"
    return f"{v}{unit}"


def _maps_flown(v: RunView) -> list[tuple[float, str, str, list[float] | None, float | None]]:
    """(t, waypoint, reason, from_ft, margin_ft) of every CTG map the flight computed; a log
    without map records gives the mission's mapped waypoints before any event."""
    maps = [(float(m["t_s"]), m["note"]["waypoint"], m["note"]["reason"], m["note"].get("from_ft"),
             _margin(m["note"].get("margin_ft"))) for m in v.data.messages(lt.MAP)]
    if maps or v.world is None:
        return maps
    return [(0.0, w.name, "mission", None, None) for w in v.world.mission.waypoints if w.type.uses_ctg]


def _margin(value: object) -> float | None:
    """A logged window margin, if it is one (a log is untrusted input)."""
    if isinstance(value, (int, float)) and not isinstance(value, bool) and 0 < value <= 1e6:
        return float(value)
    return None


def _ctg_pngs(v: RunView, folder: Path, prefix: str) -> list[tuple[Path | None, str]]:
    """The CTG maps as they were flown: each rebuilt on the world of its time (the events
    due by then applied), over the window it was computed from."""
    out: list[tuple[Path | None, str]] = []
    if v.world is None:
        return out
    taken: set[str] = set()           # waypoint names as safe, unique file-name parts
    for t, name, reason, from_ft, margin_ft in _maps_flown(v):
        world = known_at(v, world_at(v.world, t), t)      # with a sensor: what it had seen
        start = np.asarray(from_ft, float) if from_ft is not None else None
        try:
            ctg = world.ctg_map(name, from_ft=start, margin_ft=margin_ft)
            origin = start if start is not None else world.leg_start_ft(name)
        except CtgplanError as exc:
            out.append((None, f"CTG map toward {name} at t = {t:g} s: {exc}"))
            continue
        costs = ctg.lattice_costs()
        title = f"{v.name}: time to {name} (map of t = {t:g} s, {reason})"
        key = slug(f"{name}_t{t:g}", taken)
        h = save(horizontal_figure(ctg, costs, origin, title), folder / f"{prefix}ctg_{key}_horizontal.png")
        vv = save(vertical_figure(ctg, costs, title), folder / f"{prefix}ctg_{key}_vertical.png")
        out += [(h, f"CTG toward {name} at t = {t:g} s ({reason}), horizontal layers"),
                (vv, f"CTG toward {name} at t = {t:g} s ({reason}), vertical slices")]
    return out


def _banner(v: RunView) -> str:
    d = v.data
    if not d.truncated:
        return ""
    last = float(v.t[-1]) if len(v.t) else 0.0
    outcome = d.outcome
    tail = (f"its outcome was recovered: {outcome.get('status')}" if outcome
            else "no outcome was recorded")
    return (f'<div class="banner">Truncated log: {d.bytes_read:,} of {d.bytes_total:,} bytes '
            f'recovered ({100 * d.bytes_read / max(d.bytes_total, 1):.0f} %), flight up to '
            f't = {last:.1f} s; the run did not finish writing it ({_e(tail)}).</div>')


def _latency_text(s: dict) -> str:
    lat = s.get("step_latency_s") or {}
    if lat.get("max") is None:
        return "-"
    return (" / ".join(_fmt(lat.get(k), " s") for k in ("median", "p95", "max"))
            + f"; {s.get('steps_over_period', 0)}")


def _summary_table(v: RunView) -> str:
    s, c = v.summary, v.summary["min_clearance"]
    st = s["solve_time_s"]
    rows = [("outcome", s["outcome"] + (f" ({s['reason']})" if s["reason"] else "")),
            ("mission time", _fmt(s["mission_time_s"], " s")),
            ("real-time factor", _fmt(s["real_time_factor"], "x")),
            ("planning steps / solves", f"{s['planning_steps']} / {s['solves']}"),
            ("solve status", ", ".join(f"{k} {n}" for k, n in s["solve_status"].items()) or "-"),
            ("solve time median / p95 / max", " / ".join(_fmt(st[k], " s") for k in ("median", "p95", "max"))),
            ("step latency median / p95 / max; steps over the period", _latency_text(s)),
            ("fallbacks", s["fallbacks"]), ("incursions", s["incursions"]),
            ("min clearance buildings / zones / terrain",
             " / ".join(_fmt(c[k], " ft") for k in ("buildings_ft", "no_fly_zones_ft", "terrain_ft"))),
            ("lower bound / time ratio (worst leg)",
             f"{_fmt(s.get('lower_bound_s'), ' s')} / {_ratio(s.get('time_ratio'))} "
             f"({_ratio(s.get('max_time_ratio'))})"),
            ("flown / limit: speed h, speed z, accel h, accel z", _limits_text(s)),
            ("plans / limit (worst); envelope held", _envelope_text(s)),
            ("events / CTG maps", f"{s['events']} / {s['ctg_maps']}"),
            ("seed, solver", f"{s['seed']}, {s['solver']}"),
            ("versions", ", ".join(f"{k} {x}" for k, x in s["versions"].items()))]
    body = "".join(f"<tr><th>{_e(k)}</th><td>{_e(x)}</td></tr>" for k, x in rows)
    return f'<table class="summary">{body}</table>'


def _ratio(v) -> str:
    return "-" if v is None else f"{v:.2f}"


def _limits_text(s: dict) -> str:
    lim = s.get("limits")
    if not lim:
        return "-"
    return ", ".join(f"{_ratio(q['max_ratio'])} ({_fmt(q['time_above_s'], ' s')} above)"
                     for q in lim["flown"].values())


def _envelope_text(s: dict) -> str:
    lim = s.get("limits")
    if not lim:
        return "-"
    held = ", ".join(f"{k} {v['samples']}" for k, v in lim["envelope"].items() if v["samples"])
    return f"{_ratio(lim['plans_max_limit_ratio'])}; {held or 'never'}"


LEG_COLUMNS = (("waypoint", "waypoint", ""), ("planned_arrival_s", "planned arrival", " s"),
               ("arrival_s", "flown arrival", " s"), ("distance_ft", "distance", " ft"),
               ("average_speed_fps", "average speed", " ft/s"),
               ("min_clearance_buildings_ft", "min clearance buildings", " ft"),
               ("min_clearance_no_fly_zones_ft", "zones", " ft"),
               ("min_clearance_terrain_ft", "terrain", " ft"), ("incursions", "incursions", ""),
               ("fallbacks", "fallbacks", ""), ("lower_bound_s", "lower bound", " s"),
               ("free_entry_bound_s", "bound from any entry", " s"),
               ("time_ratio", "time ratio", ""), ("held_s", "held by the operator", " s"),
               ("max_limit_ratio", "worst flown/limit", ""))


def _legs_table(v: RunView) -> str:
    head = "".join(f"<th>{_e(label)}</th>" for _, label, _ in LEG_COLUMNS)
    rows = "".join("<tr>" + "".join(f'<td data-key="{k}">{_e(_fmt(leg.get(k), u))}</td>'
                                    for k, _, u in LEG_COLUMNS) + "</tr>"
                   for leg in v.summary["legs"])
    return f'<table class="legs"><tr>{head}</tr>{rows}</table>'


def _files(v: RunView, folder: Path, prefix: str) -> tuple[list[tuple[str, str]], list[str]]:
    """The run's summary and exports beside the page: (label, href) and what could not be."""
    files = [(f"{prefix}summary.json", "summary (JSON)")]
    write_bytes(folder / files[0][0], json.dumps(v.summary, indent=1) + "\n")
    problems = []
    for fmt, name, label in EXPORTS:
        try:
            text = export_text(v, fmt)
        except CtgplanError as exc:
            problems.append(f"{label}: {exc}")
            continue
        write_bytes(folder / f"{prefix}{name}", text)
        files.append((f"{prefix}{name}", label))
    return [(label, href) for href, label in files], problems


def _run_section(v: RunView, folder: Path, prefix: str, report: Report, index: int) -> str:
    parts = [f"<h2>{_e(v.name)}</h2>", f"<p class='src'>{_e(v.data.path)}</p>", _banner(v)]
    if v.world_error:
        parts.append(f"<p class='warn'>{_e(v.world_error)}; figures without the mission.</p>")
    files, problems = _files(v, folder, prefix)
    parts += ["<h3>Summary</h3>", _summary_table(v), tables.links(files),
              *(f"<p class='warn'>{_e(p)}</p>" for p in problems),
              "<h3>Legs</h3>", _legs_table(v), "<h3>Limits: flown against the vehicle's, per leg</h3>",
              tables.limits_table(v),
              "<h3>Interactive plots</h3><p>Drag to pan, wheel or box to zoom (the time plots move "
              "together), hover for values; click a legend entry to hide it.</p>",
              f"<!--bokeh:{index}-->", "<h3>Log: events, phases, fallbacks, incursions</h3>",
              tables.log_table(v), "<details><summary>Static figures (PNG, also beside the page)</summary>"]
    for key, draw in FIGURES:
        png = save(draw(v), folder / f"{prefix}{key}.png")
        report.pngs.append(png)
        parts.append(_img(png, f"{v.name}: {key.replace('_', ' ')}"))
    parts.append("</details><h3>Cost-to-go maps, as flown</h3>")
    for ctg_png, caption in _ctg_pngs(v, folder, prefix):
        if ctg_png is None:
            parts.append(f"<p class='warn'>{_e(caption)}</p>")
        else:
            report.pngs.append(ctg_png)
            parts.append(_img(ctg_png, caption))
    params = v.data.attachments.get("params.json", b"{}").decode()
    parts.append(f"<details><summary>Parameters</summary><pre>{_e(params)}</pre></details>")
    return "\n".join(parts)


CSS = """body{font-family:sans-serif;margin:2em;max-width:1400px}table{border-collapse:collapse;
margin:1em 0}td,th{border:1px solid #ccc;padding:3px 8px;text-align:left;font-size:13px}
img{max-width:100%}.banner{background:#fdd;border:2px solid #d7191c;padding:1em;font-weight:bold}
.warn{color:#b2182b}figure{margin:1em 0}td.over{background:#fddbc7}tr.error td,tr.fatal td{color:#b2182b}
tr.warning td{color:#8c510a}tr.total td{font-weight:bold}ul.files{columns:2}"""


def _comparison(report: Report, out: Path, links: list[str] | None = None) -> str:
    """The runs side by side: one row each (``links``: each run's folder, relative to the
    page), the parameters that differ, the comparison figure."""
    png = save(rf.comparison(report.runs), out / "comparison.png")
    report.pngs.append(png)
    rows = "".join(f"<tr><td>{_run_cell(v, None if links is None else links[i])}</td>"
                   f"<td>{_e(v.summary.get('planner') or '-')}</td>"
                   f"<td>{_e(v.summary['outcome'])}</td>"
                   f"<td>{_e(_fmt(v.summary['mission_time_s'], ' s'))}</td>"
                   f"<td>{_e(_ratio(v.summary.get('time_ratio')))}</td>"
                   f"<td>{_e(_fmt(v.summary['min_clearance']['buildings_ft'], ' ft'))}</td>"
                   f"<td>{_e(_fmt(v.summary['solve_time_s']['p95'], ' s'))}</td>"
                   f"<td>{_e(_fmt((v.summary.get('step_latency_s') or {}).get('max'), ' s'))}</td>"
                   f"<td>{v.summary['fallbacks']}</td><td>{v.summary['incursions']}</td></tr>"
                   for i, v in enumerate(report.runs))
    return ("<h2>Comparison</h2><table><tr><th>log</th><th>planner</th><th>outcome</th><th>mission time</th>"
            "<th>time ratio</th><th>min clearance buildings</th><th>solve p95</th>"
            "<th>step latency max</th><th>fallbacks</th><th>incursions</th></tr>"
            f"{rows}</table><h3>Parameters that differ</h3>{tables.param_diff(report.runs)}"
            + _img(png, "comparison of the runs"))


def _run_cell(v: RunView, link: str | None) -> str:
    if link is None:
        return _e(v.data.path)
    return (f'<a href="{_e(link)}/run.mcap">{_e(v.name)}</a> '
            f'(<a href="{_e(link)}/summary.json">summary</a>)')


def _bokeh(report: Report) -> tuple[str, list[str]]:
    """BokehJS inline (core only: no widgets, tables or MathJax), the plots' script and one
    div per run."""
    if not report.runs:
        return "", []
    script, divs = components([interactive.run_layout(v) for v in report.runs])
    return Resources(mode="inline", components=["bokeh"]).render_js() + script, list(divs)


def render_summary(views: list[RunView], errors: list[str], out: Path, final: Path) -> Report:
    """The light page of many runs: the comparison alone, each run linked to its folder
    (``final``: where the page will live, for the relative links)."""
    report = Report(out / "index.html", errors=list(errors), runs=list(views))
    links = [os.path.relpath(Path(v.data.path).resolve().parent, final.resolve()) for v in views]
    body = _comparison(report, out, links)
    warnings = "".join(f"<p class='warn'>{_e(e)}</p>" for e in report.errors)
    title = f"ctgplan batch report: {len(views)} runs"
    hint = ("<p>Each run's full page: <code>ctgplan report RUN_FOLDER</code> (or the batch's "
            "<code>--report full</code>).</p>")
    return _write_page(report, out, title, "", warnings, hint + body)


def render_report(views: list[RunView], errors: list[str], out: Path) -> Report:
    """The page and its figures for ``views`` (and the logs that could not be read) in ``out``."""
    report = Report(out / "index.html", errors=list(errors), runs=list(views))
    sections = []
    for i, v in enumerate(report.runs):
        prefix = f"run{i + 1}_" if len(report.runs) > 1 else ""
        sections.append(_run_section(v, out, prefix, report, i))
    if len(report.runs) > 1:
        sections.insert(0, _comparison(report, out))
    head_js, divs = _bokeh(report)
    body = "".join(sections)
    for i, div in enumerate(divs):
        body = body.replace(f"<!--bokeh:{i}-->", div, 1)
    warnings = "".join(f"<p class='warn'>{_e(e)}</p>" for e in report.errors)
    title = "ctgplan report: " + ", ".join(v.name for v in report.runs)
    return _write_page(report, out, title, head_js, warnings, body)


def _write_page(report: Report, out: Path, title: str, head_js: str, notes: str, body: str) -> Report:
    """The page (title, warnings and notes, the link to the summaries, ``body``) and the runs'
    summaries beside it."""
    summaries = tables.links([("summaries of every run (JSON)", "summaries.json")])
    page = (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{_e(title)}</title>"
            f"<style>{CSS}</style>{head_js}</head><body><h1>{_e(title)}</h1>{notes}{summaries}"
            f"{body}</body></html>")
    report.index.write_text(page, encoding="utf-8")
    (out / "summaries.json").write_text(json.dumps([v.summary for v in report.runs], indent=1))
    return report
