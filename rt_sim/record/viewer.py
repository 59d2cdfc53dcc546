"""Viewer processes: the native Rerun viewer, the web viewer, or none; loopback only.

Every server is started through the ``rerun`` CLI binary with ``--bind 127.0.0.1`` (rerun's
own serving calls default to all interfaces), in its own process group so that stopping it ends the
binary and anything it started. Analytics: ``rerun analytics disable`` switches them off in the
user's config; the children are also started with ``CI=1``, which makes rerun's analytics
pipeline stand down whatever the config says (re_analytics/native/pipeline.rs), so nothing
leaves the machine even on a fresh account.

The web viewer's own page, once in a browser, would call out too (tel.rerun.io analytics,
api.github.com, app.rerun.io, Google fonts: measured with headless Chromium; the wasm viewer
has no switch for it). So the page is served through ``CspProxy``, which adds a
Content-Security-Policy letting the page connect to 127.0.0.1 only: the browser itself refuses
every other request.

Modes: ``spawn`` (native window; only with a display: else the web viewer, with a note),
``web`` (web viewer over HTTP plus the gRPC data endpoint, URL printed), ``none``.
Live data: SDK streams connect to ``Viewer.grpc_url`` (``rr.GrpcSink``).
"""
from __future__ import annotations

import http.client
import http.server
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.parse
from dataclasses import dataclass, field
from pathlib import Path

from links.procfs import inodes_connected_to, socket_inodes
from links.zenoh_config import free_loopback_port
from rt_sim.record.binary import child_env, rerun_binary

HOST = "127.0.0.1"
MODES = ("spawn", "web", "none")
START_TIMEOUT_S = 20.0
# The page may load its own scripts and wasm, and connect to loopback only (its gRPC data).
CSP = ("default-src 'self' data: blob:; "
       "script-src 'self' 'unsafe-inline' 'unsafe-eval' 'wasm-unsafe-eval' blob:; "
       "style-src 'self' 'unsafe-inline'; font-src 'self' data:; img-src 'self' data: blob:; "
       "worker-src 'self' blob:; frame-src 'none'; "
       f"connect-src 'self' http://{HOST}:* ws://{HOST}:* data: blob:")


def has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _listening(port: int) -> bool:
    try:
        with socket.create_connection((HOST, port), timeout=0.2):
            return True
    except OSError:
        return False


class CspProxy:
    """Serves rerun's web-viewer page and assets from ``upstream_port`` on 127.0.0.1, adding
    the loopback-only Content-Security-Policy (module docstring). Assets are cached: the wasm
    is fetched from rerun once."""

    def __init__(self, upstream_port: int, port: int = 0):
        cache: dict[str, tuple[int, list, bytes]] = {}
        lock = threading.Lock()

        class Handler(http.server.BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def do_GET(self):                              # noqa: N802 (http.server's name)
                with lock:
                    hit = cache.get(self.path)
                if hit is None:
                    try:
                        hit = _fetch(upstream_port, self.path)
                    except OSError as exc:
                        self.send_error(502, f"rerun web viewer: {exc}")
                        return
                    if hit[0] == 200:
                        with lock:
                            cache[self.path] = hit
                status, headers, body = hit
                self.send_response(status)
                for k, v in headers:
                    self.send_header(k, v)
                self.send_header("Content-Security-Policy", CSP)
                self.send_header("Content-Length", str(len(body)))
                self.end_headers()
                self.wfile.write(body)

            def log_message(self, *args):                  # quiet
                pass

        self.server = http.server.ThreadingHTTPServer((HOST, port), Handler)
        self.server.daemon_threads = True
        self.port = self.server.server_address[1]
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)
        self.thread.start()

    def stop(self) -> None:
        self.server.shutdown()
        self.server.server_close()


_HOP = {"connection", "keep-alive", "transfer-encoding", "content-length",
        "content-security-policy", "server", "date"}


def _fetch(port: int, path: str) -> tuple[int, list, bytes]:
    conn = http.client.HTTPConnection(HOST, port, timeout=30)
    try:
        conn.request("GET", path, headers={"Accept-Encoding": "gzip"})
        resp = conn.getresponse()
        body = resp.read()                 # raw: a gzip body stays gzip, headers say so
        headers = [(k, v) for k, v in resp.getheaders() if k.lower() not in _HOP]
        return resp.status, headers, body
    finally:
        conn.close()


@dataclass
class Viewer:
    """A running viewer process (native or web) bound to 127.0.0.1."""

    mode: str                      # "spawn" or "web"
    proc: subprocess.Popen
    grpc_port: int
    web_port: int | None = None             # the page (the CSP proxy's port)
    temp_files: list = field(default_factory=list)
    proxy: CspProxy | None = None
    rerun_web_port: int | None = None       # rerun's own page server, behind the proxy

    @property
    def grpc_url(self) -> str:
        """Where SDK streams send live data (``rr.GrpcSink(url)``)."""
        return f"rerun+http://{HOST}:{self.grpc_port}/proxy"

    @property
    def web_url(self) -> str | None:
        """The page to open; None for the native viewer. WebGL is the safe default renderer
        (WebGPU crashes on software rasterizers)."""
        if self.web_port is None:
            return None
        q = urllib.parse.quote(self.grpc_url, safe="")
        return f"http://{HOST}:{self.web_port}/?url={q}&renderer=webgl"

    @property
    def pids(self) -> list[int]:
        """The binary and its children, for tests that inspect the sockets."""
        try:
            import psutil
            p = psutil.Process(self.proc.pid)
            return [p.pid] + [c.pid for c in p.children(recursive=True)]
        except Exception:
            return [self.proc.pid]

    def alive(self) -> bool:
        return self.proc.poll() is None

    def watchers(self, own_pids) -> int:
        """Connections to the data port from processes other than ``own_pids`` (rtsim and the
        flight software it started, whose recorders stream here): the viewers watching."""
        return len(inodes_connected_to(self.grpc_port) - socket_inodes(own_pids))

    def hold_for_watcher(self, wait_s: float, settle_s: float, own_pids,
                         announce=None) -> str | None:
        """Before the clock starts (the web viewer): wait up to ``wait_s`` for a page opened
        on ``web_url`` to connect, then ``settle_s`` more for it to take in the start-up data,
        so it is drawing by frame 0.

        Why: a software-rendered page spends its first seconds of data compiling and laying
        out (bench/live_viewer_latency.py); flown at once, those seconds are the flight's
        first ones, and the page trails by 2-5 s at 10 s of flight. Returns what happened, for
        the summary (None: no wait asked). Ctrl-C ends the wait as it ends a flight."""
        if wait_s <= 0 or self.mode != "web":
            return None     # the native viewer rtsim started is itself the watcher
        say = announce or (lambda line: print(line, flush=True))
        say(f"rtsim: the clock starts once a viewer has connected (up to {wait_s:g} s, then "
            f"{settle_s:g} s for the page to take in the start-up; --viewer-wait 0: at once)")
        t0 = time.monotonic()
        while self.watchers(own_pids) == 0:
            if time.monotonic() - t0 >= wait_s or not self.alive():
                say(f"rtsim: no viewer connected within {wait_s:g} s: flying without one "
                    "(the recording keeps every frame)")
                return f"none connected within {wait_s:g} s"
            time.sleep(0.1)
        seen_s = time.monotonic() - t0
        say(f"rtsim: viewer connected after {seen_s:.1f} s; the clock starts in {settle_s:g} s")
        time.sleep(settle_s)
        return f"connected after {seen_s:.1f} s, clock held {settle_s:g} s more"

    def describe(self) -> str:
        if self.mode == "web":
            return f"web viewer: {self.web_url}"
        return f"native viewer (data at {self.grpc_url})"

    def wait_until_interrupted(self, duration_s: float | None = None, announce=None,
                               ready=None) -> bool:
        """Keep serving until Ctrl-C or SIGTERM (rt_sim.cli maps it to KeyboardInterrupt), or
        ``duration_s`` (tests), then stop the server and say so in one line (stderr).

        Returns True if interrupted. The interrupt is consumed here: it ends the serving, not
        the run, so a caller keeps the exit status of what it served (a good flight stays 0).
        A second signal while the server is being stopped is ignored, so the stop completes
        and leaves no viewer process behind.
        """
        t_end = None if duration_s is None else time.monotonic() + duration_s
        interrupted = False
        try:
            if ready is not None:
                # the "Ctrl-C to stop" line, said inside: a signal right after it ends the
                # serving, not the run (said before it, one that landed in between made a
                # good flight's exit 130)
                ready()
            while self.alive() and (t_end is None or time.monotonic() < t_end):
                time.sleep(0.2)
        except KeyboardInterrupt:
            interrupted = True
        finally:
            exited = self.proc.poll()
            with _signals_ignored():
                self.stop()
        say = announce or (lambda line: print(line, file=sys.stderr, flush=True))
        say("rtsim: viewer stopped" if exited is None else
            f"rtsim: viewer exited by itself (status {exited})")
        return interrupted

    def stop(self, timeout_s: float = 5.0) -> None:
        """End the viewer's whole process group: SIGTERM, then SIGKILL after ``timeout_s``."""
        if self.proc.poll() is None:
            for sig in (signal.SIGTERM, signal.SIGKILL):
                try:
                    os.killpg(self.proc.pid, sig)
                except ProcessLookupError:
                    break
                try:
                    self.proc.wait(timeout=timeout_s)
                    break
                except subprocess.TimeoutExpired:
                    continue
        else:
            try:                      # children left behind by an exited binary
                os.killpg(self.proc.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        if self.proxy is not None:
            self.proxy.stop()
            self.proxy = None
        for f in self.temp_files:
            Path(f).unlink(missing_ok=True)
        self.temp_files.clear()


class _signals_ignored:
    """SIGINT and SIGTERM ignored inside the block (main thread only; elsewhere a no-op)."""

    def __enter__(self):
        self.saved = []
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self.saved.append((sig, signal.signal(sig, signal.SIG_IGN)))
        return self

    def __exit__(self, *exc):
        for sig, handler in self.saved:
            signal.signal(sig, handler)


def resolve_mode(mode: str, *, quiet: bool = False) -> str:
    """``spawn`` needs a display; without one it falls back to ``web`` (one-line note)."""
    if mode not in MODES:
        raise ValueError(f"--viewer {mode}: expected one of {', '.join(MODES)}")
    if mode == "spawn" and not has_display():
        if not quiet:
            print("rtsim: no display (DISPLAY/WAYLAND_DISPLAY unset): using the web viewer instead",
                  file=sys.stderr)
        return "web"
    return mode


def start_viewer(mode: str, files: tuple = (), *, grpc_port: int = 0, web_port: int = 0,
                 quiet: bool = False) -> Viewer | None:
    """Start a viewer (``mode`` spawn/web/none) on 127.0.0.1, optionally loading ``files``.

    Returns once its gRPC port (and web page) accept connections; None for ``none``.
    ``web_port``: the page's port (0: any free one).
    """
    mode = resolve_mode(mode, quiet=quiet)
    if mode == "none":
        return None
    last_err = ""
    for _attempt in range(3):          # a picked free port can be taken before rerun binds it
        gp = grpc_port or free_loopback_port()
        wp = free_loopback_port() if mode == "web" else None     # rerun's page server, proxied
        cmd = [rerun_binary(), "--bind", HOST, "--port", str(gp)]
        if mode == "web":
            cmd += ["--serve-web", "--web-viewer-port", str(wp)]
        cmd += [str(f) for f in files]
        # stderr to an unlinked temporary file, not a pipe: a native viewer outlives rtsim,
        # and a pipe nobody reads would block it, or end it with SIGPIPE once rtsim exits
        with tempfile.TemporaryFile() as err:
            proc = subprocess.Popen(cmd, env=child_env(), stdin=subprocess.DEVNULL,
                                    stdout=subprocess.DEVNULL, stderr=err, start_new_session=True)
            viewer = Viewer(mode, proc, gp, None, rerun_web_port=wp)
            t_end = time.monotonic() + START_TIMEOUT_S
            while time.monotonic() < t_end and proc.poll() is None:
                if _listening(gp) and (wp is None or _listening(wp)):
                    if wp is not None:
                        try:
                            viewer.proxy = CspProxy(wp, web_port)
                        except OSError:
                            viewer.stop()
                            raise
                        viewer.web_port = viewer.proxy.port
                    return viewer
                time.sleep(0.05)
            viewer.stop()
            err.seek(0)
            last_err = err.read().decode(errors="replace").strip()[-400:]
        if grpc_port:
            break
    raise RuntimeError(f"rerun viewer did not start ({' '.join(cmd)}): {last_err}")


def view_temporary(write, web: bool, prefix: str) -> Viewer:
    """``write(path)`` a recording to a temporary file and open it in a viewer (web on
    127.0.0.1, or native) that removes the file when it stops; the file is removed at once
    if writing or starting fails."""
    fd, name = tempfile.mkstemp(prefix=prefix, suffix=".rrd")
    os.close(fd)
    path = Path(name)
    try:
        write(path)
        viewer = start_viewer("web" if web else "spawn", (path,))
    except BaseException:
        path.unlink(missing_ok=True)
        raise
    viewer.temp_files.append(path)
    return viewer


def _say(line: str) -> None:
    print(line, flush=True)


def view(recording_path: str | Path, web: bool, *, duration_s: float | None = None,
         announce=_say) -> int:
    """``rtsim view RECORDING [--web]``: open a recording with the rtsim blueprint.

    rtsim recordings carry their blueprint; one without (another tool's, or a part file) gets
    the rtsim blueprint from a temporary ``.rbl`` loaded after it. Serves until Ctrl-C (the
    native viewer: until its window is closed).
    """
    from rt_sim.record.blueprint import save_blueprint
    from rt_sim.record.files import read_recording
    path = Path(recording_path)
    if not path.is_file():
        raise ValueError(f"recording {path}: not found")
    files: list = recording_parts(path)
    if len(files) == 1:
        # an empty, truncated or non-Rerun file: one line before any viewer starts (a killed
        # run's parts are opened together as they are)
        read_recording(path, prefix="/meta/")
    if not _has_blueprint(files[0]):
        fd, rbl = tempfile.mkstemp(prefix="rtsim-", suffix=".rbl")
        os.close(fd)
        save_blueprint(rbl, linked=True)
        files.append(rbl)
    try:
        viewer = start_viewer("web" if web else "spawn", tuple(files))
    finally:
        if "viewer" not in locals():
            for f in files:
                if not str(f).endswith(".rrd"):
                    Path(f).unlink(missing_ok=True)
    parts = [f for f in files if str(f).endswith(".rrd")]
    viewer.temp_files.extend(f for f in files if f not in parts)
    shown = " + ".join(str(f) for f in parts)
    viewer.wait_until_interrupted(duration_s, ready=lambda: announce(
        f"{viewer.describe()}  ({shown}; Ctrl-C to stop)"))
    return 0


def recording_parts(path: Path) -> list[Path]:
    """The files of one run's recording: ``path``, and the flight software's part beside it
    when a killed run left it unmerged (``run.rrd`` + ``run.fsw.rrd``; given the part, the
    plant's file first). The viewer loads them into one recording (the same recording id)."""
    from rt_sim.record.meta import FSW_PART_SUFFIX, fsw_part_path
    if path.name.endswith(FSW_PART_SUFFIX):
        main = path.with_name(path.name[:-len(FSW_PART_SUFFIX)] + ".rrd")
        return [main, path] if main.is_file() else [path]
    part = fsw_part_path(path)
    return [path, part] if part.is_file() and part.stat().st_size > 0 else [path]


def _has_blueprint(path: Path) -> bool:
    import warnings

    import rerun.chunk as rc
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return bool(rc.RrdReader(str(path)).blueprints())
    except Exception:
        return False
