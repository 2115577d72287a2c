"""The documentation's missions load and validate as the pages say; its links resolve."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from ctgplan.cli.app import app

from .fly.conftest import runner

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def _yaml_blocks(page: Path) -> list[str]:
    return re.findall(r"```yaml[^\n]*\n(.*?)```", page.read_text(encoding="utf-8"), re.S)


@pytest.mark.parametrize("page", ["tutorials/first-mission.md", "tutorials/terrain.md"])
def test_a_tutorials_mission_validates_clean(tmp_path, page):
    block = next(b for b in _yaml_blocks(DOCS / page) if "waypoints:" in b)
    # the terrain tutorial names the examples' DTED tile relative to the examples' folder
    terrain = (ROOT / "missions" / "examples" / "terrain").as_posix()
    mission = tmp_path / "mission.yaml"
    mission.write_text(block.replace("file: terrain/", f"file: {terrain}/"))
    res = runner.invoke(app, ["validate", str(mission)])
    assert res.exit_code == 0, res.output
    assert "0 errors, 0 warnings" in res.output


def test_the_readme_mission_is_the_tutorials():
    readme = next(b for b in _yaml_blocks(ROOT / "README.md") if "waypoints:" in b)
    tutorial = next(b for b in _yaml_blocks(DOCS / "tutorials" / "first-mission.md") if "waypoints:" in b)
    keys = lambda text: re.findall(r"^(\w+):", text, re.M)   # noqa: E731
    assert set(keys(readme)) <= set(keys(tutorial))


def test_every_page_is_in_the_site_navigation():
    nav = (ROOT / "mkdocs.yml").read_text()
    pages = {p.relative_to(DOCS).as_posix() for p in DOCS.rglob("*.md")}
    generated = {f"reference/{n}.md" for n in ("mission", "parameters", "cli", "exit-codes", "log-topics")}
    assert {p for p in pages if p not in nav} == set()
    assert all(p in nav for p in generated)


def test_no_history_in_the_code_readme_or_docs():
    pattern = re.compile(r"session [0-9]|issue [0-9]", re.I)
    files = [ROOT / "README.md", *DOCS.rglob("*.md")] + [
        p for d in ("cli", "planner", "missions", "terrain", "reports", "tests") for p in (ROOT / d).rglob("*.py")]
    hits = [f"{p.relative_to(ROOT)}:{n}" for p in files
            for n, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1) if pattern.search(line)]
    assert hits == []
