from __future__ import annotations

import json
import subprocess
import sys

from ipd.hardware.sim.tracegen import TraceSpec, generate


def ipd(*args):
    return subprocess.run([sys.executable, "-m", "ipd", "stairs", *args], capture_output=True, text=True)


def test_json_summary_counts_the_trace(tmp_path):
    tr = generate(TraceSpec(mode="flight", steps=12, seed=3))
    path = tmp_path / "trace.csv"
    tr.write_csv(path)
    out = ipd(str(path), "--json")
    assert out.returncode == 0, out.stderr
    summary = json.loads(out.stdout.strip().splitlines()[-1])
    assert summary["count"] == tr.count and summary["end_of_world"] is None
    assert [e["delta"] for e in summary["events"]] == [e.delta for e in tr.events]
    assert set(summary["events"][0]) >= {"t", "delta", "count"}


def test_descend_reports_end_of_world(tmp_path):
    tr = generate(TraceSpec(mode="descend", steps=4, seed=1))
    path = tmp_path / "d.csv"
    tr.write_csv(path)
    summary = json.loads(ipd(str(path), "--json", "--descend").stdout.strip().splitlines()[-1])
    assert summary["end_of_world"] is not None and summary["events"][0]["delta"] == 1


def test_bad_file_one_line_exit_2(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,front_adc,rear_adc\n0.0,100,100\n0.05,abc,100\n")
    out = ipd(str(bad))
    assert out.returncode == 2 and "row 3" in out.stderr and len(out.stderr.strip().splitlines()) == 1
    missing = ipd(str(tmp_path / "nope.csv"))
    assert missing.returncode == 2 and "Traceback" not in missing.stderr
    hdr = tmp_path / "h.csv"
    hdr.write_text("time,a\n1,2\n")
    assert ipd(str(hdr)).returncode == 2


def test_spreadsheet_exports_with_a_bom_crlf_and_reordered_columns_count_the_same(tmp_path):
    """A CSV saved by a spreadsheet: UTF-8 byte-order mark, CRLF line ends, columns in another order."""
    trace = generate(TraceSpec(steps=5, seed=3))
    plain = tmp_path / "plain.csv"
    trace.write_csv(plain)
    rows = plain.read_text().strip().splitlines()
    header = rows[0].split(",")
    i_t, i_f, i_r = header.index("t"), header.index("front_adc"), header.index("rear_adc")
    lines = ["rear_adc,t,front_adc"] + [
        ",".join((c[i_r], c[i_t], c[i_f])) for c in (r.split(",") for r in rows[1:])
    ]
    exported = tmp_path / "exported.csv"
    exported.write_bytes(b"\xef\xbb\xbf" + "\r\n".join(lines).encode() + b"\r\n")
    a, b = ipd(str(plain), "--json"), ipd(str(exported), "--json")
    assert a.returncode == b.returncode == 0, b.stderr
    assert (
        json.loads(a.stdout.splitlines()[-1])["count"] == json.loads(b.stdout.splitlines()[-1])["count"] == 5
    )
