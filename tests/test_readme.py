"""The README's library example runs and prints what the README says."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_example_runs_as_documented():
    text = README.read_text(encoding="utf-8")
    block = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(block, "README.md", "exec"), {})     # noqa: S102 - our own README
    printed = out.getvalue().split()
    assert printed[0] == "optimal" and printed[1] == "13"


def test_readme_exit_code_table_is_the_cli_table():
    from ctgplan.cli.exit_codes import ExitCode

    text = README.read_text(encoding="utf-8")
    rows = re.findall(r"^\| (\d+) \| ([A-Z_]+) \| ", text, re.M)
    assert {(int(code), name) for code, name in rows} == {(int(c), c.name) for c in ExitCode}


def test_readme_and_docs_links_resolve():
    text = README.read_text(encoding="utf-8")
    for target in re.findall(r"\]\(((?:docs/|missions/|CHANGELOG)[^)#]*)", text):
        assert (README.parent / target).is_file(), target
    for doc in (README.parent / "docs").glob("*.md"):
        for target in re.findall(r"\]\(([a-z_]+\.md)", doc.read_text(encoding="utf-8")):
            assert (doc.parent / target).is_file(), (doc.name, target)
