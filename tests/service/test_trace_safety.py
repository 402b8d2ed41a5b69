"""Issue 14, items 1 and 2: a trace survives a second service, a failed start, a full disk and SIGKILL.

Every service here is ``ipd run`` as a subprocess over real UDP on 127.0.0.1; the full disk is a real
200 KiB tmpfs (root), or, where mounting is not permitted, a file-size limit (RLIMIT_FSIZE) on the
service process, which fails its writes with EFBIG the way a full disk fails them with ENOSPC.
"""

from __future__ import annotations

import contextlib
import json
import os
import resource
import signal
import subprocess
import sys
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from service_harness import IPD_EXE, set_behavior, status, wait_for

from ipd.cli.send import OcuClient
from ipd.service.trace import TraceWriter, read_trace

FULL_DISK_BYTES = 200 * 1024


def ipd(*args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*IPD_EXE, *args], capture_output=True, text=True, timeout=timeout)


class Service:
    """``ipd run`` recording ``trace``, logging to ``log``, serving /metrics on a free port."""

    def __init__(
        self, trace: Path, log: Path, *extra: str, bind: str = "127.0.0.1:0", fsize: int | None = None
    ):
        self.trace, self.log = trace, log
        args = [*IPD_EXE, "run", "--bind", bind, "--print-address", "--speed", "20", "--http", "127.0.0.1:0"]
        args += ["--record", str(trace), "--log", str(log), *extra]

        def limit() -> None:  # the fallback full disk: writes past fsize fail with EFBIG, not SIGXFSZ
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
            resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, fsize))

        self.proc = subprocess.Popen(
            args,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            preexec_fn=limit if fsize else None,
        )
        line = self.proc.stdout.readline() if self.proc.stdout else ""
        if not line:
            raise RuntimeError(
                f"service did not start: {self.proc.stderr.read() if self.proc.stderr else ''}"
            )
        printed = json.loads(line)
        host, port = printed["bound"].rsplit(":", 1)
        self.to, self.http = (host, int(port)), printed.get("http")

    def ocu(self) -> OcuClient:
        return OcuClient(self.to, timeout=5.0)

    def metrics(self) -> str:
        with urllib.request.urlopen(f"http://{self.http}/metrics", timeout=10) as reply:
            return reply.read().decode()

    def status_page(self) -> dict[str, Any]:
        with urllib.request.urlopen(f"http://{self.http}/status", timeout=10) as reply:
            return json.loads(reply.read())

    def log_lines(self) -> list[dict[str, Any]]:
        if not self.log.exists():
            return []
        return [json.loads(x) for x in self.log.read_text().splitlines() if x.strip()]

    def stop(self, sig: int = signal.SIGTERM) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            return self.proc.wait(timeout=30)
        finally:
            for stream in (self.proc.stdout, self.proc.stderr):
                if stream:
                    stream.close()


def _climb(service: Service) -> None:
    with service.ocu() as ocu:
        assert ocu.command(set_behavior(1), 99)["accepted"]


def _ticks(path: Path) -> list[dict[str, Any]]:
    """The tick lines so far (a line being written as we read may be cut: left out)."""
    return [line for line in read_trace(path, on_cut=lambda note: None) if line["kind"] == "tick"]


# ---------------------------------------------------------------------------------- item 1: no clobber
def test_a_second_service_refuses_the_trace_the_first_is_writing(tmp_path):
    shared = tmp_path / "shared.jsonl"
    first = Service(shared, tmp_path / "first.log")
    try:
        _climb(first)
        wait_for(lambda: len(_ticks(shared)) > 40, "the first service's ticks")
        before = shared.stat().st_size
        second = ipd("run", "--bind", "127.0.0.1:0", "--no-http", "--record", str(shared), "--max-ticks", "5")
        assert second.returncode == 2
        assert second.stderr.count("\n") == 1 and "Traceback" not in second.stderr
        assert "shared.jsonl exists" in second.stderr and "--overwrite" in second.stderr
        wait_for(lambda: shared.stat().st_size > before, "the first service writing on")
    finally:
        assert first.stop() == 0
    data = shared.read_bytes()
    assert b"\0" not in data and data.endswith(b"\n")
    done = ipd("replay", str(shared), "--json")
    assert done.returncode == 0 and json.loads(done.stdout)["identical"] is True


def test_a_failed_bind_leaves_no_file_even_with_overwrite(tmp_path):
    first = Service(tmp_path / "a.jsonl", tmp_path / "a.log")
    try:
        taken = f"{first.to[0]}:{first.to[1]}"
        for extra in ([], ["--overwrite"]):
            done = ipd("run", "--bind", taken, "--no-http", "--record", str(tmp_path / "b.jsonl"), *extra)
            assert done.returncode == 2 and done.stderr.count("\n") == 1
            assert f"cannot bind {taken}" in done.stderr
            assert not (tmp_path / "b.jsonl").exists()
    finally:
        first.stop()


def test_overwrite_replaces_a_trace_and_its_old_parts(tmp_path):
    path = tmp_path / "t.jsonl"
    with TraceWriter(path, header={"run": "old"}, max_bytes=4096) as writer:
        for k in range(200):
            writer.write({"tick": k, "pad": "x" * 60})
    assert (tmp_path / "t.jsonl.1").exists()
    done = ipd("run", "--bind", "127.0.0.1:0", "--no-http", "--record", str(path), "--max-ticks", "10")
    assert done.returncode == 2 and "exists" in done.stderr
    assert next(read_trace(path))["run"] == "old"
    done = ipd(
        "run", "--bind", "127.0.0.1:0", "--no-http", "--record", str(path), "--max-ticks", "10", "--overwrite"
    )
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.jsonl"]  # the old parts are gone with it
    assert [line["tick"] for line in _ticks(path)] == list(range(10))


def test_a_missing_folder_is_an_error_not_created(tmp_path):
    target = tmp_path / "no" / "such" / "x.jsonl"
    done = ipd("run", "--bind", "127.0.0.1:0", "--no-http", "--record", str(target), "--max-ticks", "1")
    assert done.returncode == 2 and done.stderr.count("\n") == 1
    assert "does not exist" in done.stderr and not (tmp_path / "no").exists()


# ---------------------------------------------------------------------------------- item 2: full disk
@contextlib.contextmanager
def full_disk(tmp_path: Path) -> Iterator[tuple[Path, int | None]]:
    """(a folder on a 200 KiB filesystem, None), or (a plain folder, a file-size limit) without mount."""
    mnt = tmp_path / "small"
    mnt.mkdir()
    mounted = (
        os.geteuid() == 0
        and subprocess.run(
            ["mount", "-t", "tmpfs", "-o", f"size={FULL_DISK_BYTES}", "tmpfs", str(mnt)], capture_output=True
        ).returncode
        == 0
    )
    try:
        yield mnt, (None if mounted else FULL_DISK_BYTES)
    finally:
        if mounted:
            subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


def test_writer_on_a_full_disk_stops_recording_and_keeps_whole_lines(tmp_path):
    with full_disk(tmp_path) as (mnt, fsize):
        if fsize is not None:
            pytest.skip("mounting a tmpfs is not permitted here (the service test covers RLIMIT_FSIZE)")
        notes: list[tuple[str, dict[str, Any]]] = []
        path = mnt / "t.jsonl"
        writer = TraceWriter(
            path, header={"profile": "andros"}, notify=lambda kind, **kw: notes.append((kind, kw))
        )
        for k in range(1000):  # ~300 KB: more than the disk holds
            writer.write({"tick": k, "pad": "x" * 300})
        writer.close()
        assert writer.error == "No space left on device" and not writer.recording
        assert [kind for kind, _ in notes] == ["recording_stopped"]  # said once
        data = path.read_bytes()
        assert data.endswith(b"\n")
        ticks = _ticks(path)
        assert [line["tick"] for line in ticks] == list(range(len(ticks)))
        assert writer.lines_dropped == 1000 - len(ticks) > 0


def test_a_full_disk_mid_climb_stops_the_recording_not_the_service(tmp_path):
    with full_disk(tmp_path) as (mnt, fsize):
        trace = mnt / "climb.jsonl"
        service = Service(trace, tmp_path / "service.log", fsize=fsize)
        try:
            _climb(service)
            stopped = wait_for(
                lambda: [x for x in service.log_lines() if x["event"] == "recording_stopped"],
                "recording_stopped",
            )
            # The service goes on: it answers, ticks, and keeps climbing.
            with service.ocu() as ocu:
                assert status(ocu)[0] == 1  # ready
            page = service.status_page()
            assert (
                page["recording"]["recording"] is False and page["recording"]["error"] == stopped[0]["error"]
            )
            # ... and the climb completes, though nothing of it is recorded any more.
            done = wait_for(lambda: service.status_page()["last_result"], "the climb's result")
            assert done["result"] == "SUCCESS" and done["steps"] == 12
            dropped = [
                float(x.split()[-1])
                for x in service.metrics().splitlines()
                if x.startswith("ipd_trace_lines_dropped")
            ]
            assert dropped and dropped[0] > 20
        finally:
            assert service.stop() == 0
        assert len(stopped) == 1 and stopped[0]["level"] == "error"
        assert stopped[0]["error"] in ("No space left on device", "File too large")
        assert sum(x["event"] == "recording_stopped" for x in service.log_lines()) == 1  # logged once
        stopped_log = next(x for x in service.log_lines() if x["event"] == "stopped")
        assert stopped_log["trace"]["lines_dropped"] > 20
        # The file stays readable: every complete tick replays identically, plot and dot take it.
        assert trace.read_bytes().endswith(b"\n")
        done = ipd("replay", str(trace), "--json")
        assert done.returncode == 0, done.stderr
        out = json.loads(done.stdout)
        assert out["identical"] is True and out["ticks"] == len(_ticks(trace)) > 50
        assert ipd("dot", "--trace", str(trace), "-o", str(tmp_path / "t.dot")).returncode == 0
        plotted = ipd("plot", str(trace), "-o", str(tmp_path / "t.png"))
        assert plotted.returncode == 0, plotted.stderr


def test_sigkill_mid_climb_loses_no_complete_tick(tmp_path):
    trace = tmp_path / "killed.jsonl"
    service = Service(trace, tmp_path / "service.log")
    try:
        _climb(service)
        wait_for(lambda: len(_ticks(trace)) > 200, "200 ticks")
    finally:
        service.stop(signal.SIGKILL)
    ticks = _ticks(trace)
    assert [line["tick"] for line in ticks] == list(range(len(ticks)))
    assert list(read_trace(trace))[-1]["kind"] == "tick"  # no end line: it was killed
    done = ipd("replay", str(trace), "--json")
    assert done.returncode == 0 and json.loads(done.stdout)["identical"] is True


@pytest.mark.parametrize("verb", ["replay", "dot", "plot"])
def test_replay_dot_and_plot_take_a_trace_whose_last_line_is_cut(tmp_path, verb):
    path = tmp_path / "t.jsonl"
    assert ipd("sim", "ascend", "--rise", "7", "--run", "11", "--steps", "2", "--heading", "0",
               "--max-time", "6", "--record", str(path)).returncode in (0, 1)  # fmt: skip
    data = path.read_bytes()
    path.write_bytes(data[: len(data) - 300])  # the end line and part of the last tick line
    args = {
        "replay": ["replay", str(path)],
        "dot": ["dot", "--trace", str(path), "-o", str(tmp_path / "t.dot")],
        "plot": ["plot", str(path), "-o", str(tmp_path / "t.png")],
    }[verb]
    done = ipd(*args)
    assert done.returncode == 0, done.stderr
    assert done.stderr.count("\n") == 1 and "dropped the last line" in done.stderr
    assert f"ipd {verb}: {path}:" in done.stderr


def test_a_binary_file_is_one_line_not_a_traceback(tmp_path):
    junk = tmp_path / "junk.jsonl"
    junk.write_bytes(bytes(range(256)) * 8)
    for args in (
        ["replay", str(junk)],
        ["dot", "--trace", str(junk)],
        ["plot", str(junk), "-o", str(tmp_path / "x.png")],
    ):
        done = ipd(*args)
        assert done.returncode == 2 and done.stderr.count("\n") == 1 and "Traceback" not in done.stderr, (
            done.stderr
        )


if __name__ == "__main__":  # pragma: no cover
    sys.exit(pytest.main([__file__, "-q"]))


# ------------------------------------------------------------------------- item 3: flood and rotation
def test_a_udp_flood_of_garbage_is_counted_not_recorded_one_by_one(tmp_path):
    import random
    import socket

    import jaus_codec as jc

    trace = tmp_path / "flood.jsonl"
    service = Service(trace, tmp_path / "service.log")
    rng = random.Random(7)
    garbage = [bytes(rng.randrange(256) for _ in range(rng.randrange(1, 64))) for _ in range(50)]
    elsewhere = jc.encode(
        jc.QueryComponentStatus(), destination=jc.Address(9, 9, 99, 1), source=jc.Address(2, 1, 40, 1)
    )
    sent = 0
    try:
        _climb(service)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            for i in range(20_000):
                sock.sendto(garbage[i % len(garbage)] if i % 2 else elsewhere, service.to)
                sent += 1
        result = wait_for(lambda: service.status_page()["last_result"], "the climb's result")
        assert result["result"] == "SUCCESS" and result["steps"] == 12
    finally:
        assert service.stop() == 0
    stopped = next(x for x in service.log_lines() if x["event"] == "stopped")
    dropped = sum(stopped["dropped_before_tick"].values())  # the kernel may drop more, uncounted
    assert dropped > 0 and dropped + stopped["queue_overflow"] <= sent
    every = list(read_trace(trace))
    lines = [line for line in every if line["kind"] == "tick"]
    noted = [line["inbound_dropped"] for line in every if "inbound_dropped" in line]  # the end line too
    assert sum(n.get("malformed", 0) + n.get("unroutable", 0) for n in noted) == dropped
    samples = [s for n in noted for s in n["sample"]]
    seconds = {int(s["t"]) for s in samples}
    assert len(samples) <= 8 * len(seconds) and all(len(s["head"]) <= 32 for s in samples)
    assert not any(bytes.fromhex(i["hex"]) in garbage for line in lines for i in line["inbound"])
    # Bytes kept: the trace grew by the counts and samples, not by a record per datagram.
    # Bytes kept: a count per tick and at most 8 samples a second, however fast the flood comes.
    noted_bytes = sum(len(json.dumps(n, separators=(",", ":"))) for n in noted)
    assert noted_bytes <= 60 * len(noted) + 200 * len(samples)
    print(f"flood: {dropped} dropped over {len(seconds)} s, {noted_bytes} bytes kept for them in the trace")
    log = service.log_lines()
    notes = [x for x in log if x["event"] == "datagrams_dropped"]
    assert 1 <= len(notes) <= len(seconds) + 1  # at most one line a second
    assert len(log) < 2_000  # not one line a datagram
    done = ipd("replay", str(trace), "--json")
    assert done.returncode == 0 and json.loads(done.stdout)["identical"] is True


def test_a_udp_flood_of_unauthorised_commands_is_nakd_counted_not_recorded_one_by_one(tmp_path):
    import socket
    import time

    import jaus_codec as jc
    from jaus_codec import framing as jf

    trace = tmp_path / "flood.jsonl"
    service = Service(trace, tmp_path / "service.log")
    intruder = jc.Address(3, 1, 40, 1)  # an OCU that never took control
    commands = [
        jc.encode(message, destination=jc.Address(1, 1, 99, 1), source=intruder, ack_nak=1)
        for message in (jc.Standby(), jc.Shutdown(), jc.SetBehavior(behavior=2, presence_vector=0))
    ]
    sent, naks = 0, 0
    try:
        _climb(service)  # the first OCU is in control
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            sock.setblocking(False)
            start = time.perf_counter()
            for i in range(20_000):
                sock.sendto(commands[i % len(commands)], service.to)
                sent += 1
            elapsed = time.perf_counter() - start
            wait_for(
                lambda: service.status_page()["counters"].get("not_in_control_before_tick", 0) > 0, "refusals"
            )
            with contextlib.suppress(BlockingIOError):
                while True:
                    _, (reply,) = jf.unwrap_all(sock.recv(2048))  # in the framing sent: raw
                    header, _ = jc.decode(reply)
                    assert header.ack_nak == 2 and header.source == jc.Address(1, 1, 99, 1)
                    naks += 1
        result = wait_for(lambda: service.status_page()["last_result"], "the climb's result")
        assert result["result"] == "SUCCESS" and result["steps"] == 12  # the flood stopped nothing
        refusal = service.status_page()["last_refusal"]
        assert refusal["source"] == str(intruder) and refusal["reason"].startswith(
            "not in control (held by 2.1"
        )
    finally:
        assert service.stop() == 0
    assert naks > 0  # the intruder hears its NAKs (its socket buffer holds only some)
    stopped = next(x for x in service.log_lines() if x["event"] == "stopped")
    refused = stopped["dropped_before_tick"]["not_in_control"]
    assert 0 < refused <= sent - stopped["queue_overflow"]  # the kernel may drop more, uncounted
    every = list(read_trace(trace))
    ticks = [line for line in every if line["kind"] == "tick"]
    noted = [line["inbound_dropped"] for line in every if "inbound_dropped" in line]  # the end line too
    assert sum(n.get("not_in_control", 0) for n in noted) == refused
    # None of them is a record of its own: not an inbound datagram, not a refused event, not a NAK.
    assert not any(bytes.fromhex(i["hex"]) in commands for line in ticks for i in line["inbound"])
    assert not any(e.get("source") == str(intruder) for line in ticks for e in line["events"])
    assert sum(len(line["outbound"]) for line in ticks) < len(ticks) * 4  # reports, no NAK each
    samples = [s for n in noted for s in n["sample"]]
    seconds = {int(s["t"]) for s in samples}
    assert len(samples) <= 8 * len(seconds) and {s["why"] for s in samples} == {"not_in_control"}
    noted_bytes = sum(len(json.dumps(n, separators=(",", ":"))) for n in noted)
    assert noted_bytes <= 60 * len(noted) + 200 * len(samples)
    flood_bytes = refused * len(commands[0])
    rate = sent * len(commands[0]) / elapsed
    span = [line["t"] for line in every if "inbound_dropped" in line]
    print(
        f"unauthorised flood: {sent} sent at ~{sent / elapsed:.0f}/s ({rate:.0f} B/s),"
        f" {refused} refused before the tick ({flood_bytes} B) on {len(noted)} lines over"
        f" {span[-1] - span[0]:.1f} s of ticks; {noted_bytes} B kept for them in the trace;"
        f" trace {trace.stat().st_size} B for {len(ticks)} ticks"
    )
    log = service.log_lines()
    assert not any(x["event"] == "refused" and x.get("source") == str(intruder) for x in log)
    notes = [x for x in log if x["event"] == "datagrams_dropped"]
    assert 1 <= len(notes) <= len(seconds) + 1  # at most one line a second, with the counts
    assert len(log) < 2_000
    done = ipd("replay", str(trace), "--json")
    assert done.returncode == 0 and json.loads(done.stdout)["identical"] is True


def test_refused_commands_in_the_tick_are_logged_rate_limited():
    """The refusals the tick still makes (bad parameters, a wrong state) are logged at most ten a
    second, the rest summed in one ``suppressed`` line (the trace keeps every one)."""
    import io

    from ipd.service.server import EventLog, configure_logging

    stream = io.StringIO()
    writer = configure_logging(stream)
    log = EventLog()
    for k in range(100):  # four seconds of controller time, 25 refusals a second
        log({"event": "refused", "t": k / 25, "message": "SetBehavior", "reason": "stairs out of range"})
    log.flush()
    writer.close()
    lines = [json.loads(x) for x in stream.getvalue().splitlines()]
    refused = [x for x in lines if x["event"] == "refused"]
    suppressed = [x for x in lines if x["event"] == "suppressed"]
    assert len(refused) == 4 * 10 and [x["suppressed"] for x in suppressed] == [15] * 4


def test_rotation_that_deletes_the_head_says_so_and_replay_refuses_in_one_line(tmp_path):
    trace = tmp_path / "rot.jsonl"
    done = ipd(
        "run", "--bind", "127.0.0.1:0", "--no-http", "--record", str(trace), "--trace-max-bytes", "65536",
        "--max-ticks", "2000", "--speed", "1000", "--log", str(tmp_path / "service.log"),
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    log = [json.loads(x) for x in (tmp_path / "service.log").read_text().splitlines()]
    deleted = [x for x in log if x["event"] == "part_deleted"]
    assert deleted and deleted[0]["part"] == 0
    newest = next(read_trace(trace, follow_rotation=False))
    assert newest["deleted"]["parts"] == len(deleted)
    first = _ticks(trace)[0]["tick"]
    assert newest["deleted"]["before_tick"] == first > 0
    refused = ipd("replay", str(trace))
    assert refused.returncode == 2 and refused.stderr.count("\n") == 1
    assert f"the trace starts at tick {first}" in refused.stderr
    assert (
        ipd("dot", "--trace", str(trace), "-o", str(tmp_path / "t.dot")).returncode == 0
    )  # the rest still shows


def test_trace_max_bytes_below_a_sane_minimum_is_refused():
    done = ipd("run", "--bind", "127.0.0.1:0", "--no-http", "--trace-max-bytes", "4096")
    assert done.returncode == 2 and "--trace-max-bytes" in done.stderr and done.stderr.count("\n") == 1


def test_the_stop_sent_on_shutdown_is_not_recorded_as_a_tick(tmp_path):
    trace = tmp_path / "t.jsonl"
    service = Service(trace, tmp_path / "service.log")
    try:
        _climb(service)
        wait_for(lambda: any(x["command"]["linear_x_pct"] for x in _ticks(trace)[-5:]), "the robot driving")
    finally:
        assert service.stop(signal.SIGINT) == 0
    *_, last, end = read_trace(trace)
    assert end["kind"] == "end" and end["reason"] == "SIGINT"
    assert end["stop_sent"] == {"linear_x_pct": 0.0, "rotational_z_pct": 0.0, "front_track_pct": 0.0,
                                "rear_track_pct": 0.0}  # fmt: skip
    assert last["kind"] == "tick" and last["state"] == "Ready_Executing_Behavior1"
    done = ipd("replay", str(trace), "--json")
    assert done.returncode == 0 and json.loads(done.stdout)["identical"] is True
