"""``ctgplan report`` from the logs of the example flights: figures, tables, banners, errors."""

from __future__ import annotations

import html
import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest
from matplotlib import image

from ctgplan.cli.app import app
from ctgplan.reports.drawing.report_html import FIGURES, LEG_COLUMNS, _fmt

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
    ctg = sorted(folder.glob("ctg_*_horizontal.png"))
    mapped = [w for w in f.log.attachments["mission.yaml"].decode().split("\n") if "type: 1" in w
              or "type: 2" in w or "type: 6" in w or "type: 7" in w]
    assert len(ctg) == len(mapped)
    page = (folder / "index.html").read_text()
    # self-contained: every image inline, nothing fetched
    assert page.count("data:image/png;base64,") == len(FIGURES) + 2 * len(ctg)
    assert not re.search(r'(src|href)="(http|//)', page)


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
    f, _, _ = reports["city_tour.yaml"]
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
    r = runner.invoke(app, ["fly", str(mission), "--out", str(tmp_path / "run")])
    assert r.exit_code == 0, r.output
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


def test_report_opens_in_headless_chromium(reports):
    browser = _chromium()
    if browser is None:
        pytest.skip("chromium is not installed (make test installs Debian's chromium where it can)")
    f, folder, _ = reports["city_tour.yaml"]
    shot = folder / "screenshot.png"
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             f"--user-data-dir={folder / 'chrome-profile'}"]
    # every image decodes: the page's own script reports broken ones in the DOM dump
    probe = folder / "probe.html"
    probe.write_text((folder / "index.html").read_text().replace(
        "</body>", "<script>window.onload=()=>{const bad=[...document.images].filter(i=>!i.complete"
        "||i.naturalWidth==0).length;document.title='IMAGES '+document.images.length+' BROKEN '+bad;}"
        "</script></body>"))
    dom = subprocess.run([browser, *flags, "--virtual-time-budget=5000", "--dump-dom", probe.as_uri()],
                         capture_output=True, text=True, timeout=120)
    m = re.search(r"<title>IMAGES (\d+) BROKEN (\d+)</title>", dom.stdout)
    assert m, dom.stderr[-2000:]
    assert int(m.group(1)) >= len(FIGURES) and int(m.group(2)) == 0
    assert "Uncaught" not in dom.stderr
    subprocess.run([browser, *flags, "--window-size=1280,2000", f"--screenshot={shot}",
                    (folder / "index.html").as_uri()], capture_output=True, timeout=120)
    img = image.imread(shot)
    assert img.shape[0] >= 1000 and img[..., :3].std() > 0.05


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
