"""``ctgplan report`` from the logs of the example flights: figures, tables, banners, errors."""

from __future__ import annotations

import html
import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from matplotlib import image

from ctgplan.cli.app import app
from ctgplan.reports.drawing.report_html import FIGURES, LEG_COLUMNS, _fmt
from ctgplan.reports.log import topics as lt
from ctgplan.reports.log.reader import read_log

from .conftest import EXAMPLES, runner

MISSIONS = ["city_block.yaml", "city_tour.yaml", "u_trap.yaml", "jacksboro.yaml", "city_block_over.yaml"]


@pytest.fixture(scope="module")
def reports(flown, tmp_path_factory):
    out = {}
    for m in MISSIONS:
        f = flown(m)
        folder = tmp_path_factory.mktemp("report-" + Path(m).stem)
        result = runner.invoke(app, ["report", str(f.out), "--out", str(folder), "--overwrite"])
        out[m] = (f, folder, result)
    return out


@pytest.mark.parametrize("mission", MISSIONS)
def test_every_figure_is_drawn_from_the_log(reports, mission):
    f, folder, result = reports[mission]
    assert result.exit_code == 0, result.output
    for key, _ in FIGURES:
        img = image.imread(folder / f"{key}.png")
        assert img.shape[0] > 300 and img[..., :3].std() > 0.03, key
    # one pair of CTG figures per map the flight computed, named by waypoint and time
    ctg = sorted(folder.glob("ctg_*_horizontal.png"))
    maps = f.log.messages(lt.MAP)
    assert len(ctg) == len(maps) and {p.name for p in ctg} == {
        f"ctg_{m['note']['waypoint']}_t{m['t_s']:g}_horizontal.png" for m in maps}
    page = (folder / "index.html").read_text()
    # the folder is self-contained: every image a PNG beside the page (linked, not
    # copied into it), BokehJS inline, nothing fetched; the page stays small
    imgs = re.findall(r'<img src="([^"]+)"', page)
    assert sorted(imgs) == sorted([f"{key}.png" for key, _ in FIGURES] + [p.name for p in ctg]
                                  + [p.name.replace("horizontal", "vertical") for p in ctg])
    assert all((folder / i).is_file() for i in imgs)
    bokeh_js = max(len(b) for b in re.findall(r"<script[^>]*>(.*?)</script>", page, flags=re.S))
    assert len(page.encode()) - bokeh_js < 1_500_000
    if mission == "city_block.yaml":
        assert len(page.encode()) < 1_500_000          # BokehJS (about 1.3 MB) included
    # (BokehJS holds a MathJax loader for LaTeX labels, which no figure here uses)
    markup = re.sub(r"<script[^>]*>.*?</script>", "", page, flags=re.S)
    assert not re.search(r'(src|href)="(http|//)', markup) and not re.search(r"<script[^>]+src=", page)
    assert "Bokeh" in page
    # the files the page links to are beside it: the summary and the exports
    links = re.findall(r'<a href="([^"]+)">', page)
    assert {"summaries.json", "summary.json", "track.geojson", "track.kml", "route.plan",
            "track.csv"} <= set(links)
    assert all((folder / href).is_file() for href in links)
    rs = json.loads((folder / "summary.json").read_text())
    assert rs["legs"] == f.summary["legs"] and rs["outcome"] == f.summary["outcome"]


@pytest.mark.parametrize("mission", ["jacksboro.yaml", "city_tour.yaml"])
def test_leg_table_equals_the_summary(reports, mission):
    f, folder, _ = reports[mission]
    page = (folder / "index.html").read_text()
    legs = f.summary["legs"]
    from ctgplan.missions.loader import load_mission
    assert [leg["waypoint"] for leg in legs] == [w.name for w in load_mission(EXAMPLES / mission).waypoints]
    table = page.split('<table class="legs">')[1].split("</table>")[0]
    rows = re.findall(r"<tr>(.*?)</tr>", table)[1:]
    assert len(rows) == len(legs)
    for row, leg in zip(rows, legs):
        cells = dict(re.findall(r'<td data-key="(\w+)">(.*?)</td>', row))
        for key, _, unit in LEG_COLUMNS:
            assert html.unescape(cells[key]) == _fmt(leg[key], unit), key
    # and the legs add up to the flight
    assert sum(leg["incursions"] for leg in legs) == f.summary["incursions"] == 0
    assert legs[-1]["arrival_s"] <= f.summary["mission_time_s"]


def test_truncated_log_is_reported_with_a_banner(reports, tmp_path):
    f, _, _ = reports["u_trap.yaml"]
    data = (f.out / "run.mcap").read_bytes()
    cut = tmp_path / "cut" / "run.mcap"
    cut.parent.mkdir()
    cut.write_bytes(data[: int(len(data) * 0.6)])
    result = runner.invoke(app, ["report", str(cut), "--out", str(tmp_path / "rep")])
    assert result.exit_code == 0, result.output
    page = (tmp_path / "rep" / "index.html").read_text()
    assert "Truncated log" in page and "no outcome" in page
    s = json.loads((tmp_path / "rep" / "summaries.json").read_text())[0]
    assert s["truncated"] and s["outcome"] == "truncated" and 0 < s["mission_time_s"] < f.summary["mission_time_s"]


def test_markup_in_a_mission_name_is_escaped(tmp_path):
    text = (EXAMPLES / "u_trap.yaml").read_text().replace("name: u-trap", 'name: "<b>u</b> & <script>x()</script>"')
    mission = tmp_path / "m.yaml"
    mission.write_text(text)
    r = runner.invoke(app, ["fly", str(mission), "--out", str(tmp_path / "run"), "--max-sim-s", "5"])
    assert r.exit_code == 5, r.output                  # timed out, as asked: a short log will do
    r = runner.invoke(app, ["report", str(tmp_path / "run"), "--out", str(tmp_path / "rep")])
    assert r.exit_code == 0
    page = (tmp_path / "rep" / "index.html").read_text()
    assert "<script>x()</script>" not in page and "<b>u</b>" not in page
    assert "&lt;script&gt;x()&lt;/script&gt;" in page


def test_a_file_that_is_not_a_log_is_one_line_and_the_others_are_reported(reports, tmp_path):
    f, _, _ = reports["u_trap.yaml"]
    bogus = tmp_path / "notes.mcap"
    bogus.write_text("not a log")
    r = runner.invoke(app, ["report", str(bogus), str(f.out / "run.mcap"), "--out", str(tmp_path / "rep")])
    assert r.exit_code == 2
    assert r.stderr.strip().splitlines() == [f"error: {bogus}: not an MCAP file"]
    assert (tmp_path / "rep" / "index.html").exists()
    assert "u-trap" in (tmp_path / "rep" / "index.html").read_text()


def test_two_logs_give_a_comparison(reports, tmp_path):
    a, _, _ = reports["city_block.yaml"]
    b, _, _ = reports["city_block_over.yaml"]
    r = runner.invoke(app, ["report", str(a.out), str(b.out), "--out", str(tmp_path / "cmp")])
    assert r.exit_code == 0, r.output
    page = (tmp_path / "cmp" / "index.html").read_text()
    assert "<h2>Comparison</h2>" in page and (tmp_path / "cmp" / "comparison.png").exists()
    assert (tmp_path / "cmp" / "run1_plan.png").exists() and (tmp_path / "cmp" / "run2_plan.png").exists()


def _chromium() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


PROBE = """<script>window.__errors=[];addEventListener('error',e=>__errors.push(String(e.message)));
addEventListener('unhandledrejection',e=>__errors.push('unhandled rejection: '+String(e.reason)));
const __ce=console.error;console.error=(...a)=>{__errors.push(a.join(' '));__ce(...a)};</script>"""
CHECK = """<script>addEventListener('load',()=>setTimeout(()=>{
const bad=[...document.images].filter(i=>!i.complete||i.naturalWidth==0).length;
const docs=(window.Bokeh&&Bokeh.documents)||[];const roots=docs.flatMap(d=>d.roots());
const shown=[...document.querySelectorAll('[data-root-id]')].filter(d=>d.shadowRoot?
  d.shadowRoot.childElementCount>0:d.childElementCount>0).length;
const speed=docs.length?docs[0].get_model_by_name('speed'):null;
const alt=docs.length?docs[0].get_model_by_name('altitude'):null;
let zoom='none';if(speed){speed.x_range.start=20;speed.x_range.end=40;
  zoom=(alt.x_range.start==20&&alt.x_range.end==40)?'linked':'unlinked';}
document.title='IMAGES '+document.images.length+' BROKEN '+bad+' ROOTS '+roots.length+' SHOWN '+shown+
  ' ZOOM '+zoom+' ERRORS '+__errors.length+' '+__errors.join(' | ');},1500));</script>"""


def test_report_opens_in_headless_chromium(reports):
    """Loads with no console error, every image decodes, every bokeh root renders, and a
    zoom set by script on one time plot moves the linked others; a screenshot of it."""
    browser = _chromium()
    if browser is None:
        pytest.skip("chromium is not installed (make test installs Debian's chromium where it can)")
    f, folder, _ = reports["city_tour.yaml"]
    shot = folder / "screenshot.png"
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             f"--user-data-dir={folder / 'chrome-profile'}"]
    probe = folder / "probe.html"
    page = (folder / "index.html").read_text()
    probe.write_text(page.replace("<head>", "<head>" + PROBE, 1).replace("</body>", CHECK + "</body>"))
    dom = subprocess.run([browser, *flags, "--virtual-time-budget=10000", "--dump-dom", probe.as_uri()],
                         capture_output=True, text=True, timeout=120)
    m = re.search(r"<title>IMAGES (\d+) BROKEN (\d+) ROOTS (\d+) SHOWN (\d+) ZOOM (\w+) ERRORS (\d+)(.*?)"
                  r"</title>", dom.stdout, re.S)
    assert m, dom.stderr[-2000:]
    images, broken, roots, shown, zoom, errors, what = m.groups()
    assert int(images) >= len(FIGURES) and int(broken) == 0
    assert int(errors) == 0, what
    assert int(roots) == 1 and int(shown) == 1            # one run: one layout, rendered
    assert zoom == "linked"
    assert "Uncaught" not in dom.stderr
    subprocess.run([browser, *flags, "--window-size=1280,2400", "--virtual-time-budget=10000",
                    f"--screenshot={shot}", probe.as_uri()], capture_output=True, timeout=120)
    img = image.imread(shot)
    assert img.shape[0] >= 1000 and img[..., :3].std() > 0.05


def test_the_jacksboro_report_stays_small_and_the_maps_are_as_flown(reports):
    f, folder, _ = reports["jacksboro.yaml"]
    assert (folder / "index.html").stat().st_size < 10 * 1024 * 1024
    page = (folder / "index.html").read_text()
    # limit ratios per leg and the log's lines are tables of the page
    assert page.count("<tr>", page.index('<table class="limits">')) and "class='total'" in page
    lines = f.log.messages(lt.LOG)
    assert lines and all(html.escape(m["message"], quote=True) in page for m in lines)
    # the map of W2 rebuilt after the pop-up zone Z2 (170 s) blocks it; the mission's does not
    from ctgplan.planner.events import world_at
    from ctgplan.reports.analysis.run_data import run_view
    from ctgplan.reports.log.reader import read_log

    v = run_view(read_log(f.out / "run.mcap"))
    late = next(m for m in f.log.messages(lt.MAP) if m["t_s"] > 0)
    assert late["note"]["waypoint"] == "W2"
    flown = world_at(v.world, late["t_s"])
    z2 = next(z for z in flown.mission.no_fly_zones if z.name == "Z2")
    assert "Z2" not in {z.name for z in v.world.mission.no_fly_zones}
    assert flown.env.blocked([[z2.north_ft, z2.east_ft, 1500.0]]).all()
    assert not v.world.env.blocked([[z2.north_ft, z2.east_ft, 1500.0]]).any()


def test_the_comparison_lists_the_parameters_that_differ(reports, tmp_path):
    from ctgplan.reports.log.reader import read_log

    a, _, _ = reports["city_block.yaml"]
    r = runner.invoke(app, ["fly", str(EXAMPLES / "city_block.yaml"), "--out", str(tmp_path / "b"),
                            "--horizon", "10", "--max-sim-s", "8", "--set", "guidance.hover_input_rate_weight=0"])
    assert r.exit_code == 5, r.output                  # timed out: a short comparison run
    r = runner.invoke(app, ["report", str(a.out), str(tmp_path / "b"), "--out", str(tmp_path / "cmp")])
    assert r.exit_code == 0, r.output
    page = (tmp_path / "cmp" / "index.html").read_text()
    diff = page.split('<table class="params">')[1].split("</table>")[0]
    pa = json.loads(a.log.attachments["params.json"])
    pb = json.loads(read_log(tmp_path / "b" / "run.mcap").attachments["params.json"])
    differ = [f"{g}.{k}" for g in pa if isinstance(pa[g], dict) for k in pa[g] if pa[g][k] != pb[g].get(k)]
    assert len(differ) == 3 and all(f"<th>{k}</th>" in diff for k in differ)   # horizon, time, weight
    assert diff.count("<tr>") == 1 + 3
    assert "<th>milp.step_s</th>" not in diff              # equal ones are left out


@pytest.mark.parametrize("share, recovered", [(0.002, False), (0.995, True)])
def test_a_log_cut_anywhere_reports_without_warnings_and_says_what_was_recovered(
        reports, tmp_path, share, recovered):
    import warnings

    from ctgplan.reports.commands.report import write_report

    f, _, _ = reports["city_tour.yaml"]
    data = (f.out / "run.mcap").read_bytes()
    cut = tmp_path / "cut" / "run.mcap"
    cut.parent.mkdir()
    cut.write_bytes(data[: int(len(data) * share)])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rep = write_report([cut], tmp_path / "rep")
    assert rep.runs and not rep.errors
    assert [str(w.message) for w in caught] == []           # no legend or library warnings
    page = (tmp_path / "rep" / "index.html").read_text()
    assert "Truncated log" in page
    if recovered:
        assert "its outcome was recovered: completed" in page
    else:
        assert "no outcome was recorded" in page


def test_the_speeds_figure_carries_the_winds_push_and_the_plans_estimate(flown):
    # the city tour's wind front (12 ft/s from the east at 30 s, 3 ft/s gusts; drag 0.1/s):
    # before it no push and no estimate; after it the truth pushes west at about 1.2 ft/s^2
    # and the estimate the plans carried follows it
    import numpy as np

    from ctgplan.reports.analysis.run_data import run_view, wind_push

    t, push, ts, est = wind_push(run_view(flown("city_tour.yaml").log))
    assert len(t) > 1000 and np.abs(push[t < 29.9]).max() == 0.0
    assert len(ts) > 50 and ts.min() > 30.0
    after = (t > 45) & (t < 60)
    assert push[after, 1].mean() == pytest.approx(-1.2, abs=0.3)
    late = (ts > 45) & (ts < 60)
    np.testing.assert_allclose(est[late].mean(axis=0), push[after].mean(axis=0), atol=0.4)


def test_time_plots_carry_phases_events_and_the_first_planned_step(flown, reports):
    from ctgplan.reports.analysis.run_data import run_view
    from ctgplan.reports.analysis.timeline import event_marks, first_planned, phase_spans

    tour = run_view(read_log(flown("city_tour.yaml").out / "run.mcap"))
    assert [s.name for s in phase_spans(tour)][:1] == ["takeoff"] and "landing" in {s.name for s in phase_spans(tour)}
    hold = next(s for s in phase_spans(tour) if s.name == "hold")  # stop_planner at 60 s
    assert 60 <= hold.from_s <= 61 and 85 <= hold.until_s <= 100
    assert [t for t, _ in event_marks(tour)] == [e["t_s"] for e in tour.data.messages(lt.EVENT)]
    # calm air and the truth = the plan's model: the first planned step is where the vehicle is
    block = run_view(read_log(flown("city_block.yaml").out / "run.mcap"))
    t, planned, real = first_planned(block)
    assert len(t) > 30 and np.abs(planned - real).max() < 0.05
    page = (reports["city_tour.yaml"][1] / "index.html").read_text()
    # the scale bar is ours (ft and m), not bokeh's ScaleBar (imperial lengths in furlongs)
    assert "planned_vs_flown" in page and " ft (" in page and '"name":"ScaleBar"' not in page
