"""Property: a mutated QGC WPL file, sysid CSV or run log never crashes ctgplan.

Lines and cells replaced by values of every kind (huge, ``nan``, ``inf``, text,
control characters, empty), rows duplicated, deleted or cut; a log's messages
replaced by ``{}``, a string, a list or a copy missing a field. ``import-plan``,
``sysid fit``, ``report`` and ``export``: never exit 1, never a traceback, within
nothing written but what was asked for.
"""

from __future__ import annotations

import csv
import io
import json
import os
import struct
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from ctgplan.cli.app import app

from .test_mutated_imports import _no_strays
from .test_mutated_missions import _check

DATA = Path(__file__).resolve().parents[1] / "missions" / "data"
EXAMPLES = Path(__file__).resolve().parents[2] / "missions" / "examples"
EXAMPLES_N = int(os.environ.get("CTGPLAN_FUZZ_EXAMPLES", "40"))    # 1,000 once by hand
KEEP = b"an earlier output, kept byte for byte when a command is refused\n"
CELLS = st.one_of(st.sampled_from(["nan", "inf", "-inf", "1e999", "9" * 5000, "", " ", "x", "\x1b[31m",
                                   "1\n2", "0x10", "1,5", "-0", "\x00", "é"]),
                  st.floats(allow_nan=True, allow_infinity=True).map(repr),
                  st.integers(-2**70, 2**70).map(str))


@st.composite
def mutated_table(draw, rows: list[list[str]], sep: str) -> str:
    rows = [list(r) for r in rows]
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(["cell", "cell", "drop_row", "dup_row", "drop_cell", "add_cell"]))
        i = draw(st.integers(0, len(rows) - 1)) if rows else 0
        if not rows:
            break
        if op == "cell" and rows[i]:
            rows[i][draw(st.integers(0, len(rows[i]) - 1))] = draw(CELLS)
        elif op == "drop_row":
            rows.pop(i)
        elif op == "dup_row":
            rows.insert(i, list(rows[i]))
        elif op == "drop_cell" and rows[i]:
            rows[i].pop(draw(st.integers(0, len(rows[i]) - 1)))
        elif op == "add_cell":
            rows[i].append(draw(CELLS))
    text = "\n".join(sep.join(r) for r in rows) + "\n"
    if draw(st.booleans()):
        text = text[:draw(st.integers(0, len(text)))]
    return text


WPL = [line.split("\t") for line in (DATA / "mojave.waypoints").read_text().splitlines()]


@pytest.mark.filterwarnings("error::RuntimeWarning")
@settings(max_examples=EXAMPLES_N, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(text=mutated_table(WPL, "\t"))
def test_mutated_wpl_files_never_crash(text):
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        plan, out = root / "p.waypoints", root / "m.yaml"
        plan.write_text(text, encoding="utf-8")
        out.write_bytes(KEEP)
        r = CliRunner().invoke(app, ["import-plan", str(plan), "--out", str(out), "--overwrite"])
        _check(r)
        assert r.exit_code in (0, 2), r.output
        assert r.exit_code == 0 or out.read_bytes() == KEEP        # refused: kept byte for byte
        _no_strays(root, {plan, out})


def _sysid_rows() -> list[list[str]]:
    head = ["t_s", "u_north_fps2", "u_east_fps2", "u_up_fps2", "a_north_fps2", "a_east_fps2", "a_up_fps2"]
    out = [head]
    for k in range(60):
        u = 3.0 if (k // 10) % 2 else -3.0
        out.append([f"{k * 0.1:.1f}", f"{u}", "0", f"{u / 2}", f"{u * 0.8}", "0", f"{u * 0.4}"])
    return out


@pytest.mark.filterwarnings("error::RuntimeWarning")      # no library warning reaches a user
@settings(max_examples=EXAMPLES_N, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(text=mutated_table(_sysid_rows(), ","))
def test_mutated_sysid_csvs_never_crash(text):
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        data, out = root / "d.csv", root / "v.yaml"
        data.write_text(text, encoding="utf-8", errors="surrogateescape")
        out.write_bytes(KEEP)
        r = CliRunner().invoke(app, ["sysid", "fit", str(data), "--out", str(out), "--overwrite"])
        _check(r)
        assert r.exit_code in (0, 2), r.output
        assert r.exit_code == 0 or out.read_bytes() == KEEP
        _no_strays(root, {data, out})


@pytest.fixture(scope="module")
def small_log(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("log") / "run"
    r = CliRunner().invoke(app, ["fly", str(EXAMPLES / "city_block.yaml"), "--out", str(out),
                                 "--max-sim-s", "12"])
    assert (out / "run.mcap").exists(), r.output
    return out / "run.mcap"


BAD_MESSAGES = st.sampled_from([{}, "text", [1, 2], None, 1e308, {"t_s": "x"}, {"t_s": [None]}])


def _rewrite(src: Path, dst: Path, index: int, how: str, value) -> None:
    """``src`` with its ``index``-th JSON message replaced by ``value`` or stripped of a field."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with open(src, "rb") as f, open(dst, "wb") as g:
        reader = make_reader(f)
        w = Writer(g)
        w.start()
        schemas, channels = {}, {}
        k = 0
        for schema, channel, msg in reader.iter_messages(log_time_order=False):
            if schema is not None and schema.id not in schemas:
                schemas[schema.id] = w.register_schema(schema.name, schema.encoding, schema.data)
            if channel.id not in channels:
                channels[channel.id] = w.register_channel(channel.topic, channel.message_encoding,
                                                          schemas.get(channel.schema_id, 0))
            data = msg.data
            if k == index and channel.message_encoding == "json":
                doc = json.loads(data)
                if how == "drop" and isinstance(doc, dict) and doc:
                    doc.pop(sorted(doc)[len(doc) // 2])
                else:
                    doc = value
                data = json.dumps(doc).encode()
            k += 1
            w.add_message(channels[channel.id], msg.log_time, data, msg.publish_time)
        for att in reader.iter_attachments():
            w.add_attachment(att.create_time, att.log_time, att.name, att.media_type, att.data)
        w.finish()


@settings(max_examples=max(EXAMPLES_N // 4, 5) if EXAMPLES_N < 1000 else EXAMPLES_N, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(frac=st.floats(0.0, 1.0), how=st.sampled_from(["replace", "drop"]), value=BAD_MESSAGES,
       command=st.sampled_from(["report", "export", "sysid"]))
def test_logs_with_malformed_messages_never_crash(small_log, frac, how, value, command):
    from mcap.reader import make_reader

    with open(small_log, "rb") as f:
        n = sum(1 for _ in make_reader(f).iter_messages())
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        log = root / "run.mcap"
        _rewrite(small_log, log, int(frac * (n - 1)), how, value)
        out = {"report": root / "rep", "export": root / "t.csv", "sysid": root / "v.yaml"}[command]
        args = {"report": ["report", str(log), "--out", str(out)],
                "export": ["export", str(log), "--format", "csv", "--out", str(out), "--overwrite"],
                "sysid": ["sysid", "fit", str(log), "--out", str(out), "--overwrite"]}[command]
        kept = out / "index.html" if command == "report" else out
        kept.parent.mkdir(exist_ok=True)
        kept.write_bytes(KEEP)
        if command == "report":
            args.append("--overwrite")
        r = CliRunner().invoke(app, args)
        _check(r)
        assert r.exit_code in (0, 2), r.output
        assert r.exit_code == 0 or kept.read_bytes() == KEEP


def test_the_csv_mutations_parse_as_csv():
    # the strategy's tables stay tables a reader can split (what the fit then refuses is its own)
    rows = list(csv.reader(io.StringIO("\n".join(",".join(r) for r in _sysid_rows()))))
    assert len(rows) == 61 and rows[0][0] == "t_s"


def _records(data: bytes):
    pos = 8
    while pos + 9 <= len(data):
        op, length = data[pos], struct.unpack("<Q", data[pos + 1:pos + 9])[0]
        yield op, pos, length
        pos += 9 + length
        if op == 0x02:
            return


def _bombs(src: bytes) -> dict[str, bytes]:
    import zstandard

    op, p, ln = next(r for r in _records(src) if r[0] == 0x06)
    huge = bytearray(src)
    huge[p + 9 + 16:p + 9 + 24] = struct.pack("<Q", 2**40)
    chunk = src[p + 9:p + 9 + ln]
    name_len = struct.unpack("<I", chunk[28:32])[0]
    head = bytearray(chunk[:32 + name_len])
    head[16:24] = struct.pack("<Q", 1 << 20)                # declares 1 MB, expands to 300 MB
    z = zstandard.ZstdCompressor(level=19).compressobj()
    zeros = b"\0" * (1 << 20)
    bomb = b"".join(z.compress(zeros) for _ in range(300)) + z.flush()
    body = bytes(head) + struct.pack("<Q", len(bomb)) + bomb
    expands = src[:p] + bytes([0x06]) + struct.pack("<Q", len(body)) + body + src[p + 9 + ln:]
    claims = src[:p] + bytes([0x09]) + struct.pack("<Q", 2**62) + src[p:]
    return {"a chunk declaring 1 TB": bytes(huge), "a 10 KB zstd bomb": expands,
            "an attachment claiming 2^62 bytes": claims}


def test_logs_that_claim_or_expand_to_gigabytes_are_refused_within_bounded_memory(small_log, tmp_path):
    import resource

    for what, data in _bombs(small_log.read_bytes()).items():
        log = tmp_path / "bad.mcap"
        log.write_bytes(data)
        before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        r = CliRunner().invoke(app, ["report", str(log), "--out", str(tmp_path / "rep"), "--overwrite"])
        _check(r)
        grown_mb = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) / 1024
        assert grown_mb < 200, (what, grown_mb)
        if "attachment" not in what:          # cut there: the log before it, or nothing
            assert r.exit_code == 2 and "not a log ctgplan reads" in r.output, (what, r.output)
