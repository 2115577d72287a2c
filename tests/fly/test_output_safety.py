"""Paths we write into are untrusted: no symlink planted in an output folder is
followed, no lock file is left, only regular files are replaced, the check that
an output may be written holds until it is written, and outputs follow the umask."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest
from typer.testing import CliRunner

from ctgplan.cli.app import app
from ctgplan.missions.errors import OutputError, OutputLockedError
from ctgplan.reports.files.outputs import locked_file, locked_folder, write_bytes

EXAMPLES = Path(__file__).resolve().parents[2] / "missions" / "examples"
PLAN = Path(__file__).resolve().parents[1] / "missions" / "data" / "mojave.plan"
runner = CliRunner()

# names an attacker might plant: the lock file of older versions, the temporary names
# they used beside an output, and the log's own temporary name
PLANTED = (".ctgplan.lock", "run.mcap.part", ".x.csv.part", ".index.part.png", ".m.yaml.part")


def _plant(folder: Path, victim: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for name in PLANTED:
        (folder / name).symlink_to(victim)


def _leftovers(root: Path) -> list[str]:
    return sorted(p.name for p in root.rglob("*")
                  if (p.name.endswith(".lock") or ".part" in p.name) and p.name not in PLANTED)


@pytest.fixture
def victim(tmp_path) -> Path:
    v = tmp_path / "victim.txt"
    v.write_text("precious\n")
    return v


@pytest.fixture
def run(flown) -> Path:
    f = flown("city_block_over.yaml")
    assert f.exit_code == 0, f.output
    return f.out


def _commands(run: Path, out: Path) -> dict[str, list[str]]:
    return {
        "export": ["export", str(run), "--format", "csv", "--out", str(out / "x.csv"), "--overwrite"],
        "import-plan": ["import-plan", str(PLAN), "--out", str(out / "m.yaml"), "--overwrite"],
        "layout": ["layout", "--out", str(out / "layout.json"), "--overwrite"],
        "report": ["report", str(run), "--out", str(out), "--overwrite"],
        "ctg-map": ["ctg-map", str(EXAMPLES / "u_trap.yaml"), "--out", str(out), "--overwrite"],
        "fly": ["fly", str(EXAMPLES / "city_block_over.yaml"), "--out", str(out), "--overwrite"],
    }


@pytest.mark.parametrize("command", ["export", "import-plan", "layout", "report", "ctg-map", "fly"])
def test_a_symlink_planted_in_the_output_folder_is_never_followed_and_no_lock_file_is_left(
        command, run, victim, tmp_path):
    out = tmp_path / "out"
    _plant(out, victim)
    r = runner.invoke(app, _commands(run, out)[command])
    assert r.exit_code == 0, r.output
    assert victim.read_text() == "precious\n"
    assert _leftovers(tmp_path) == []
    assert not (tmp_path / ".ctgplan.lock").exists() and not (run / ".ctgplan.lock").exists()


def test_the_folder_lock_leaves_nothing_and_refuses_a_second_holder(tmp_path):
    out = tmp_path / "o"
    with locked_folder(out, "first"):
        with pytest.raises(OutputLockedError, match="another ctgplan process"):
            with locked_folder(out, "second"):
                pass
        assert list(out.iterdir()) == []
    with locked_folder(out, "again"):           # released on exit
        pass
    assert list(out.iterdir()) == []


@pytest.mark.parametrize("kind", ["fifo", "device", "folder", "symlink"])
def test_an_output_that_is_not_a_regular_file_is_refused_with_overwrite_and_kept(kind, tmp_path):
    out = tmp_path / "layout.json"
    if kind == "fifo":
        os.mkfifo(out)
    elif kind == "device":
        out = Path("/dev/null")
    elif kind == "folder":
        out.mkdir()
    else:
        (tmp_path / "real.json").write_text("mine")
        out.symlink_to(tmp_path / "real.json")
    before = os.lstat(out)
    r = runner.invoke(app, ["layout", "--out", str(out), "--overwrite"])
    assert r.exit_code == 2, r.output
    assert str(out) in r.output and len(r.output.strip().splitlines()) == 1
    after = os.lstat(out)
    assert (stat.S_IFMT(after.st_mode), after.st_ino) == (stat.S_IFMT(before.st_mode), before.st_ino)
    if kind == "symlink":
        assert (tmp_path / "real.json").read_text() == "mine"


def test_the_check_holds_until_the_rename(run, tmp_path, monkeypatch):
    """A file that appears while the export is computed (another export into the same
    path) is not replaced without --overwrite: the check is made again under the lock."""
    import ctgplan.reports.commands.export as ex

    out = tmp_path / "x.csv"
    real = ex.export_text

    def racing(*a, **k):
        out.write_text("the other command's export\n")
        return real(*a, **k)
    monkeypatch.setattr(ex, "export_text", racing)
    r = runner.invoke(app, ["export", str(run), "--format", "csv", "--out", str(out)])
    assert r.exit_code == 2 and "already exists" in r.output
    assert out.read_text() == "the other command's export\n"


def test_a_writer_holding_the_folder_makes_a_single_file_output_wait_its_turn(tmp_path):
    out = tmp_path / "layout.json"
    with locked_folder(tmp_path, "another"):
        r = runner.invoke(app, ["layout", "--out", str(out)])
    assert r.exit_code == 2 and "another ctgplan process" in r.output
    assert not out.exists()


@pytest.mark.parametrize("umask", [0o022, 0o002, 0o077])
def test_outputs_follow_the_umask(umask, tmp_path):
    old = os.umask(umask)
    try:
        p = write_bytes(tmp_path / "a.txt", "x")
        r = runner.invoke(app, ["layout", "--out", str(tmp_path / "l.json")])
    finally:
        os.umask(old)
    assert r.exit_code == 0
    for f in (p, tmp_path / "l.json"):
        assert stat.S_IMODE(f.stat().st_mode) == 0o666 & ~umask


def test_a_long_legal_name_is_written(tmp_path):
    out = tmp_path / ("n" * 250 + ".json")
    r = runner.invoke(app, ["layout", "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert out.stat().st_size > 100 and sorted(p.name for p in tmp_path.iterdir()) == [out.name]


@pytest.mark.parametrize("name", ["-", "n" * 256])
def test_names_that_are_not_files_are_refused(name, tmp_path):
    with pytest.raises(OutputError):
        with locked_file(tmp_path / name if name != "-" else Path("-"), False, "t"):
            pass
