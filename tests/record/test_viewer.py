"""Viewer serving (issue 5): the web viewer and its data endpoint on 127.0.0.1 only, both
answer, everything stops. Every server here is ours and stopped within bounded time."""
from __future__ import annotations

import http.client
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from rt_sim.record.batch import record_flight
from rt_sim.record.files import recording_ids
from rt_sim.record.viewer import HOST, resolve_mode, start_viewer
from conftest import default_sigint, listening

ROOT = Path(__file__).resolve().parents[2]
GRPC_READ = "/rerun.sdk_comms.v1alpha1.MessageProxyService/ReadMessages"


@pytest.fixture(scope="module")
def nominal_rrd(tmp_path_factory, flight):
    return record_flight(flight("nominal"), tmp_path_factory.mktemp("view") / "nominal.rrd")


def tree(pid: int) -> list[int]:
    try:
        p = psutil.Process(pid)
        return [pid] + [c.pid for c in p.children(recursive=True)]
    except psutil.NoSuchProcess:
        return []


def get_page(port: int, path: str = "/") -> tuple[int, dict, bytes]:
    c = http.client.HTTPConnection(HOST, port, timeout=20)
    try:
        c.request("GET", path)
        r = c.getresponse()
        return r.status, {k.lower(): v for k, v in r.getheaders()}, r.read()
    finally:
        c.close()


def read_data(grpc_port: int, origin_port: int) -> tuple[int, str, bytes]:
    """The first bytes of the gRPC-web message stream, as the browser page asks for them."""
    c = http.client.HTTPConnection(HOST, grpc_port, timeout=20)
    try:
        c.request("POST", GRPC_READ, body=b"\x00\x00\x00\x00\x00",
                  headers={"content-type": "application/grpc-web+proto", "x-grpc-web": "1",
                           "Origin": f"http://{HOST}:{origin_port}"})
        r = c.getresponse()
        return r.status, r.getheader("content-type", ""), r.read1(65536)
    finally:
        c.close()


def assert_loopback_only(sockets):
    assert sockets, "no listening socket found"
    bad = [s for s in sockets if s[0] != HOST]
    assert not bad, f"listening beyond 127.0.0.1: {bad}"


def test_web_viewer_serves_on_loopback_only_and_answers(nominal_rrd):
    v = start_viewer("web", (nominal_rrd,))
    pids = v.pids
    try:
        rerun_sockets = listening(pids)
        assert_loopback_only(rerun_sockets)
        ports = {p for _ip, p, _pid in rerun_sockets}
        assert v.grpc_port in ports and v.rerun_web_port in ports
        # the page itself is served by this process (the CSP proxy): loopback too
        own = [s for s in listening([os.getpid()]) if s[1] == v.web_port]
        assert own and all(ip == HOST for ip, _p, _pid in own)

        status, headers, body = get_page(v.web_port)
        assert status == 200 and b"<html" in body.lower() and b"re_viewer" in body
        assert "connect-src 'self' http://127.0.0.1:*" in headers["content-security-policy"]
        assert v.web_url.startswith(f"http://{HOST}:{v.web_port}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1")

        status, ctype, data = read_data(v.grpc_port, v.web_port)
        assert status == 200 and ctype.startswith("application/grpc-web")
        assert recording_ids(nominal_rrd)[0].encode() in data
    finally:
        v.stop()
    assert not v.alive()
    assert not [p for p in pids if psutil.pid_exists(p) and psutil.Process(p).status() != "zombie"]


def test_spawn_falls_back_to_web_without_a_display(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert resolve_mode("spawn") == "web"
    assert "no display" in capsys.readouterr().err
    assert resolve_mode("none") == "none"
    with pytest.raises(ValueError):
        resolve_mode("bogus")


def _run_until_url(cmd: list[str], timeout_s: float = 120.0):
    env = dict(os.environ)
    env.pop("DISPLAY", None)
    env.pop("WAYLAND_DISPLAY", None)
    p = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, start_new_session=True, preexec_fn=default_sigint)
    t_end = time.monotonic() + timeout_s
    lines = []
    while time.monotonic() < t_end:
        line = p.stdout.readline()
        if not line:
            break
        lines.append(line)
        m = re.search(r"(http://127\.0\.0\.1:(\d+)/\?url=\S+)", line)
        if m:
            return p, m.group(1), int(m.group(2)), lines
    _stop(p)
    raise AssertionError(f"no URL printed: {''.join(lines)} {p.stderr.read()}")


def _stop(p: subprocess.Popen) -> int:
    """Ctrl-C as a user would (SIGINT to the group), then make sure, by process group."""
    try:
        os.killpg(p.pid, signal.SIGINT)
        rc = p.wait(timeout=20)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        rc = p.wait(timeout=10)
    except ProcessLookupError:
        rc = p.wait(timeout=10)
    for f in (p.stdout, p.stderr):
        if f is not None:
            f.close()
    return rc


def test_cli_fly_viewer_web_serves_loopback_only(tmp_path):
    out = tmp_path / "fly.rrd"
    p, url, web_port, lines = _run_until_url(
        [sys.executable, "-m", "rt_sim.cli.main", "fly", "nominal", "--mode", "batch",
         "--viewer", "web", "--record", str(out)])
    try:
        assert any(f"recording: {out}" in line for line in lines)
        pids = tree(p.pid)
        assert len(pids) >= 2                      # rtsim and the rerun binary
        assert_loopback_only(listening(pids))
        status, _h, body = get_page(web_port)
        assert status == 200 and b"re_viewer" in body
        grpc_port = int(re.search(r"127\.0\.0\.1%3A(\d+)%2Fproxy", url).group(1))
        status, ctype, data = read_data(grpc_port, web_port)
        assert status == 200 and ctype.startswith("application/grpc-web") and data
    finally:
        rc = _stop(p)
    assert rc == 0
    time.sleep(0.5)
    assert not [q for q in pids if psutil.pid_exists(q) and psutil.Process(q).status() != "zombie"]
    assert out.is_file()


def test_cli_view_web_opens_a_recording(nominal_rrd):
    p, url, web_port, _lines = _run_until_url(
        [sys.executable, "-m", "rt_sim.cli.main", "view", str(nominal_rrd), "--web"])
    try:
        pids = tree(p.pid)
        assert_loopback_only(listening(pids))
        assert get_page(web_port)[0] == 200
        grpc_port = int(re.search(r"127\.0\.0\.1%3A(\d+)%2Fproxy", url).group(1))
        status, _ct, data = read_data(grpc_port, web_port)
        assert status == 200 and recording_ids(nominal_rrd)[0].encode() in data
    finally:
        assert _stop(p) == 0


def test_spawn_is_native_with_a_display(monkeypatch):
    monkeypatch.setenv("DISPLAY", ":0")
    assert resolve_mode("spawn") == "spawn"


# ---- a linked flight's viewer: announced before the clock, stopped by SIGTERM afterwards -------

class Lines:
    """A child's merged stdout/stderr, read by a thread: every line with its arrival time."""

    def __init__(self, p: subprocess.Popen):
        import threading
        self.p = p
        self.lines: list[tuple[float, str]] = []
        self._cond = threading.Condition()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.p.stdout:
            with self._cond:
                self.lines.append((time.monotonic(), line.rstrip("\n")))
                self._cond.notify_all()
        with self._cond:
            self.lines.append((time.monotonic(), None))
            self._cond.notify_all()

    def wait_for(self, pattern: str, timeout_s: float) -> re.Match:
        """The first line matching ``pattern``, waiting at most ``timeout_s``."""
        t_end = time.monotonic() + timeout_s
        i = 0
        with self._cond:
            while True:
                while i < len(self.lines):
                    text = self.lines[i][1]
                    if text is None:
                        raise AssertionError(f"exited before {pattern!r}:\n{self.text()}")
                    m = re.search(pattern, text)
                    if m:
                        return m
                    i += 1
                left = t_end - time.monotonic()
                if left <= 0:
                    raise AssertionError(f"no {pattern!r} within {timeout_s} s:\n{self.text()}")
                self._cond.wait(left)

    def text(self) -> str:
        return "\n".join(t for _, t in self.lines if t is not None)


def _fly(args: list[str]) -> tuple[subprocess.Popen, Lines]:
    env = dict(os.environ)
    env.pop("DISPLAY", None)
    env.pop("WAYLAND_DISPLAY", None)
    p = subprocess.Popen([sys.executable, "-m", "rt_sim.cli", "fly", "nominal", *args], cwd=ROOT,
                         env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                         start_new_session=True)
    return p, Lines(p)


def _end(p: subprocess.Popen, pids: list[int]) -> None:
    """Teardown: whatever of ours is still running, by pid (rtsim's group, the viewer's)."""
    for pid in [p.pid, *pids]:
        try:
            os.killpg(pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
    try:
        p.wait(timeout=10)
    finally:
        p.stdout.close()


def _alive(pids) -> list[int]:
    return [q for q in pids if psutil.pid_exists(q) and psutil.Process(q).status() != "zombie"]


def _rerun_pids(pid: int) -> list[int]:
    """The rerun binary among ``pid``'s children, and its own children."""
    out = []
    for c in psutil.Process(pid).children(recursive=True):
        try:
            if os.path.basename(c.exe()) == "rerun" or any(
                    os.path.basename(a.exe()) == "rerun" for a in c.parents()):
                out.append(c.pid)
        except psutil.Error:
            pass
    return out


URL_LINE = r"web viewer: (http://127\.0\.0\.1:(\d+)/\?url=\S+)"


def test_linked_flight_serves_the_viewer_before_the_clock_starts(tmp_path):
    """With ``--fsw external`` the plant waits for a flight software that never comes: the
    clock has not started, yet the URL is out and both the page and the data endpoint
    answer. SIGTERM then ends rtsim and its viewer."""
    p, out = _fly(["--mode", "realtime", "--viewer", "web", "--viewer-wait", "0", "--fsw", "external",
                   "--record", str(tmp_path / "never.rrd")])
    pids: list[int] = []
    try:
        m = out.wait_for(URL_LINE, 120)
        out.wait_for(r"waiting for a flight software", 30)
        pids = _rerun_pids(p.pid)
        assert pids, "no rerun viewer process under rtsim"
        url, web_port = m.group(1), int(m.group(2))
        status, _h, body = get_page(web_port)
        assert status == 200 and b"re_viewer" in body
        grpc_port = int(re.search(r"127\.0\.0\.1%3A(\d+)%2Fproxy", url).group(1))
        status, ctype, _data = read_data(grpc_port, web_port)
        assert status == 200 and ctype.startswith("application/grpc-web")
        assert "flight started" not in out.text()
        os.kill(p.pid, signal.SIGTERM)
        rc = p.wait(timeout=30)
        assert rc == 130, out.text()
        time.sleep(0.5)
        assert not _alive(pids), f"viewer processes left: {_alive(pids)}"
    finally:
        _end(p, pids)


def test_the_clock_waits_for_a_viewer_to_connect_and_settle(tmp_path):
    """``--viewer web``: frame 0 waits until a viewer holds a connection to the data port,
    then ``--viewer-settle`` more. rtsim's own recorders stream to that port too, and must
    not count: 2 s after the wait is announced, with only they connected, no flight; once a
    client (here a plain TCP connection, as a page's gRPC-web stream is) connects, it flies,
    and its summary says when the viewer came."""
    import socket
    p, out = _fly(["--mode", "lockstep", "--viewer", "web", "--viewer-settle", "0.5",
                   "--set", "run.stop_s=0.5", "--record", str(tmp_path / "held.rrd")])
    pids: list[int] = []
    try:
        m = out.wait_for(URL_LINE, 120)
        grpc_port = int(re.search(r"127\.0\.0\.1%3A(\d+)%2Fproxy", m.group(1)).group(1))
        out.wait_for(r"^rtsim: the clock starts once a viewer has connected \(up to 30 s, "
                     r"then 0\.5 s", 120)
        pids = _rerun_pids(p.pid)
        time.sleep(2.0)
        assert "flight started" not in out.text(), out.text()
        with socket.create_connection(("127.0.0.1", grpc_port), timeout=5):
            t_connect = time.monotonic()
            out.wait_for(r"^rtsim: viewer connected after \d+\.\d s; the clock starts in 0\.5 s", 30)
            out.wait_for(r"flight started", 30)
            started = [t for t, x in out.lines if x and "flight started" in x][0]
            assert started - t_connect >= 0.5            # the settle
            out.wait_for(r"^viewer\s+connected after \d+\.\d s, clock held 0\.5 s more$", 60)
            out.wait_for(re.escape(m.group(1)) + r"\s+\(Ctrl-C to stop\)", 60)   # serving now
            os.kill(p.pid, signal.SIGTERM)               # end the serving
            rc = p.wait(timeout=30)
            assert rc == 0, f"exit {rc}\n{out.text()}"
    finally:
        _end(p, pids)


def test_sigterm_after_the_flight_stops_the_viewer_and_keeps_the_status(tmp_path):
    """After the summary a web viewer serves until Ctrl-C/SIGTERM; the signal ends the
    serving (one line, ``rtsim: viewer stopped``), the rerun processes go with it, and the
    exit status is the flight's (0), not 130."""
    rrd = tmp_path / "served.rrd"
    p, out = _fly(["--mode", "lockstep", "--viewer", "web", "--viewer-wait", "1",
                   "--set", "run.stop_s=2", "--record", str(rrd)])
    pids: list[int] = []
    try:
        first = out.wait_for(URL_LINE, 120)
        # no page opened: the clock waits its 1 s for one, says so, and flies
        out.wait_for(r"^rtsim: no viewer connected within 1 s: flying without one", 120)
        out.wait_for(r"flight started", 120)
        out.wait_for(r"^viewer\s+none connected within 1 s$", 120)     # and the summary
        pids = _rerun_pids(p.pid)
        out.wait_for(r"^frames\s+200$", 120)                  # the summary's last line
        out.wait_for(re.escape(first.group(1)) + r"\s+\(Ctrl-C to stop\)", 60)
        assert _alive(pids), "the viewer should still serve after the flight"
        assert get_page(int(first.group(2)))[0] == 200
        os.kill(p.pid, signal.SIGTERM)
        rc = p.wait(timeout=30)
        time.sleep(0.5)
        text = out.text()
        assert rc == 0, text
        assert text.count("rtsim: viewer stopped") == 1, text
        assert "rtsim: interrupted" not in text
        assert not _alive(pids), f"viewer processes left: {_alive(pids)}"
        assert rrd.is_file()
    finally:
        _end(p, pids)


def test_the_viewers_q_alpha_lines_are_the_limits_they_name():
    """links cannot import either side: its q-alpha lines are held to the flight software's
    command limit and the airframe's design load here."""
    from flight_sw.config import FSW_SCHEMA
    from links.rr_log import QALPHA_LIMITS_DEG_PSF
    from rt_sim.plant.vehicle import QALPHA_DESIGN_LIMIT_DEG_PSF
    assert QALPHA_LIMITS_DEG_PSF == (FSW_SCHEMA["fsw.qalpha_limit_deg_psf"].default,
                                     QALPHA_DESIGN_LIMIT_DEG_PSF)


class _FakeViewer:
    """What cmd_fly needs of a viewer, and whether it was stopped."""
    mode = "web"

    def __init__(self):
        self.stopped = 0

    def describe(self) -> str:
        return "web viewer: http://127.0.0.1:1/"

    def wait_until_interrupted(self, duration_s=None, announce=None, ready=None) -> bool:
        self.stopped += 1
        return False


def test_a_ctrl_c_before_the_serving_still_ends_the_viewer(monkeypatch):
    """The viewer runs in a session of its own, so a Ctrl-C that lands after the flight but
    before the serving (while the summary prints) must stop it on the way out: it once left
    a rerun server running after rtsim had exited 130."""
    from rt_sim.cli import main as cli
    from rt_sim.run.flight import fly_batch
    from rt_sim.scenario import load_scenario

    rec = fly_batch(load_scenario("nominal", {"run.stop_s": 0.5}))
    viewer = rec.viewer = _FakeViewer()
    monkeypatch.setattr(cli, "fly_scenario", lambda scn, opts: rec)

    def ctrl_c(summary):
        raise KeyboardInterrupt
    monkeypatch.setattr(cli, "format_summary", ctrl_c)
    assert cli.main(["fly", "nominal", "--mode", "lockstep", "--viewer", "web"]) == 130
    assert viewer.stopped == 1


def test_rtsim_view_opens_a_killed_runs_parts_together(tmp_path, monkeypatch, nominal_rrd):
    """A killed run leaves ``run.rrd`` and ``run.fsw.rrd`` unmerged: ``rtsim view`` of either
    hands both to one viewer (the plant's first); a run without a part opens alone."""
    import shutil
    from rt_sim.record import viewer as v
    run = tmp_path / "run.rrd"
    part = tmp_path / "run.fsw.rrd"
    shutil.copy(nominal_rrd, run)
    shutil.copy(nominal_rrd, part)
    opened = []

    class FakeViewer:
        temp_files: list = []

        def describe(self):
            return "viewer"

        def wait_until_interrupted(self, _s, ready=None):
            if ready is not None:        # the real one says its line as it starts serving
                ready()
    monkeypatch.setattr(v, "start_viewer", lambda mode, files: opened.append(files) or FakeViewer())
    said = []
    assert v.view(run, web=True, announce=said.append) == 0
    assert v.view(part, web=True, announce=said.append) == 0
    assert [tuple(f for f in files if str(f).endswith(".rrd")) for files in opened] == \
        [(run, part), (run, part)]
    assert f"{run} + {part}" in said[0]
    part.unlink()
    opened.clear()
    v.view(run, web=True, announce=said.append)
    assert [f for f in opened[0] if str(f).endswith(".rrd")] == [run]
