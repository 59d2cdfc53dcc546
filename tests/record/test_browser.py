"""The web viewer in a real browser (issue 5): headless Chromium (Debian's ``chromium``, driven
by playwright, software rendering with ``&renderer=webgl``) opens a recorded nominal flight;
the blueprint's views must show data. Saves docs/screenshot-nominal.png.

What is detectable: the viewer draws everything, titles included, into one WebGL canvas (no
DOM, no accessibility tree), so the check is on the screenshot's pixels: the Flight tab is a
4 x 3 grid of views, and every time-series cell must hold line pixels of the series colours
(truth blues/greens, flight-software oranges/reds, link purple: links/rr_log.py; the 3D
path's blue), which the welcome screen or an empty view never has. The page may only reach 127.0.0.1: any other request is counted
(and refused) - there must be none, the CSP proxy having made the browser refuse them itself.
"""
from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

from links.rr_log import FSW_COLORS, LINK_COLORS, TRUTH_COLORS
from rt_sim.record.batch import record_flight
from rt_sim.record.space import PATH_COLOR
from rt_sim.record.viewer import HOST, start_viewer

pytestmark = pytest.mark.browser       # make test-fast leaves these out

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = os.environ.get("RTSIM_CHROMIUM", "/usr/bin/chromium")
SCREENSHOT = ROOT / "docs" / "screenshot-nominal.png"
VIEWPORT = {"width": 1600, "height": 1000}
WAIT_S = 90.0
FLAGS = ["--no-sandbox", "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--no-first-run", "--disable-quic"]



@pytest.fixture(scope="module", autouse=True)
def playwright(require):
    """The browser driver; without it or the browser skip, under CI=true fail (conftest)."""
    try:
        import playwright.sync_api as pw
    except ImportError:
        pw = None
    require(pw is not None, "playwright not installed (pip install playwright; no "
            "`playwright install` needed)")
    require(Path(CHROMIUM).is_file(), f"{CHROMIUM} missing (apt-get install -y chromium, "
            "or RTSIM_CHROMIUM=/path/to/chromium)")
    return pw


def colour_cells(png: bytes, rows: int = 3, cols: int = 4, palette=None) -> np.ndarray:
    """(rows, cols): pixels in each grid cell close to a series colour (of ``palette``;
    default: the series colours and the 3D path's)."""
    import io

    from PIL import Image
    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(np.int32)
    h, w, _ = img.shape
    top, bottom = int(0.08 * h), int(0.96 * h)          # below the tab bar, above the time bar
    if palette is None:
        palette = TRUTH_COLORS[:2] + FSW_COLORS[:2] + LINK_COLORS[:2] + (PATH_COLOR,)
    palette = np.array(palette)
    dist = np.abs(img[:, :, None, :] - palette[None, None, :, :]).sum(-1).min(-1)
    hits = dist < 40
    counts = np.zeros((rows, cols), dtype=int)
    for r in range(rows):
        for c in range(cols):
            y0 = top + (bottom - top) * r // rows
            y1 = top + (bottom - top) * (r + 1) // rows
            x0, x1 = w * c // cols, w * (c + 1) // cols
            counts[r, c] = int(hits[y0:y1, x0:x1].sum())
    return counts


def test_web_viewer_renders_the_nominal_flight(flight, tmp_path, playwright):
    rrd = record_flight(flight("nominal"), tmp_path / "nominal.rrd")
    viewer = start_viewer("web", (rrd,))
    outside: list[str] = []
    profile = tempfile.mkdtemp(prefix="rtsim-chromium-")
    try:
        with playwright.sync_playwright() as pw:
            ctx = pw.chromium.launch_persistent_context(
                profile, executable_path=CHROMIUM, headless=True, args=FLAGS, viewport=VIEWPORT)
            try:
                def guard(route):
                    url = route.request.url
                    if url.startswith(f"http://{HOST}:") or url.startswith(("data:", "blob:")):
                        route.continue_()
                    else:
                        outside.append(url)
                        route.abort()
                ctx.route("**/*", guard)
                page = ctx.new_page()
                page.goto(viewer.web_url, wait_until="load", timeout=60_000)
                t_end = time.monotonic() + WAIT_S
                counts = None
                while time.monotonic() < t_end:
                    page.wait_for_timeout(3000)     # playwright's wait: the guard answers
                    png = page.screenshot()
                    counts = colour_cells(png)
                    # every view of the grid shows lines
                    plots = counts.ravel()
                    if np.all(plots > 150):
                        break
                # the README's picture is refreshed on request only: a test run leaves the
                # checkout as it found it
                target = SCREENSHOT if os.environ.get("RTSIM_UPDATE_SCREENSHOT") else \
                    tmp_path / "nominal.png"      # pytest's, not a file left in /tmp
                target.parent.mkdir(exist_ok=True)
                target.write_bytes(png)
            finally:
                ctx.close()
    finally:
        viewer.stop()
        shutil.rmtree(profile, ignore_errors=True)
    assert counts is not None
    plots = counts.ravel()
    assert np.all(plots > 150), f"views without data (series-colour pixels per cell):\n{counts}"
    assert not outside, f"the page tried to leave the machine: {outside}"


# ---- the live viewer during a realtime flight, and a finished recording in `rtsim view` -------
#
# The viewer's own state, read from the page: the served index.html keeps its WebHandle as
# ``window._handle``, whose ``viewer_state()`` returns the Viewer Control API's GetStateResponse
# (protobuf). Field numbers as rerun 0.41 writes them: response.3 = recording, recording.2 =
# timeline, timeline.1 = name (a message holding the string), timeline.3 = {1: start, 2: end}
# (ns on a duration timeline). A change of those shows up as "never reported a sim_time range".

LIVE_STOP_S = 25.0                  # a realtime flight of at least 20 s
LIVE_VIEWPORT = {"width": 1024, "height": 640}
START_LEAD_S = 0.1                  # rt_sim.run.clock.START_LEAD_NS: frame 0 this long after the line
STATE_JS = "() => window._handle ? Array.from(window._handle.viewer_state()) : null"


def _varint(b: bytes, i: int) -> tuple[int, int]:
    x = shift = 0
    while True:
        c = b[i]
        i += 1
        x |= (c & 0x7F) << shift
        shift += 7
        if c < 0x80:
            return x, i


def _fields(b: bytes) -> list[tuple[int, object]]:
    """One protobuf message's (field number, value): ints for varints, bytes otherwise."""
    out, i = [], 0
    while i < len(b):
        key, i = _varint(b, i)
        num, wire = key >> 3, key & 7
        if wire == 0:
            v, i = _varint(b, i)
        elif wire == 2:
            n, i = _varint(b, i)
            v, i = b[i:i + n], i + n
        elif wire in (1, 5):
            n = 8 if wire == 1 else 4
            v, i = b[i:i + n], i + n
        else:
            raise ValueError(f"protobuf wire type {wire}")
        out.append((num, v))
    return out


def sim_time_range(state: bytes) -> tuple[float, float] | None:
    """(start, end) s of the ``sim_time`` timeline the viewer holds, None before any data."""
    for num, rec in _fields(state):
        if num != 3:
            continue
        for n2, tl in _fields(rec):
            if n2 != 2:
                continue
            d = dict(_fields(tl))
            if b"sim_time" in d.get(1, b"") and 3 in d:
                r = dict(_fields(d[3]))
                return r.get(1, 0) * 1e-9, r.get(2, 0) * 1e-9
    return None


class Browser:
    """Headless Chromium on one page, refusing (and counting) anything beyond 127.0.0.1."""

    def __init__(self, pw, viewport=VIEWPORT):
        self.profile = tempfile.mkdtemp(prefix="rtsim-chromium-")
        self.outside: list[str] = []
        self._pw = pw.sync_playwright().start()
        self.ctx = self._pw.chromium.launch_persistent_context(
            self.profile, executable_path=CHROMIUM, headless=True, args=FLAGS, viewport=viewport)
        self.ctx.route("**/*", self._guard)
        self.page = self.ctx.new_page()

    def _guard(self, route):
        url = route.request.url
        if url.startswith(f"http://{HOST}:") or url.startswith(("data:", "blob:")):
            route.continue_()
        else:
            self.outside.append(url)
            route.abort()

    def pause(self, ms: int) -> None:
        """Wait ``ms`` in playwright's own wait. The guard above is answered in this
        process, and only while it is inside a playwright call: in ``time.sleep`` every
        request of the page waits, the viewer's gRPC data among them."""
        self.page.wait_for_timeout(ms)

    def open(self, url: str) -> None:
        self.page.goto(url, wait_until="load", timeout=60_000)
        self.page.wait_for_function("() => !!window._handle", timeout=90_000)

    def sim_range(self):
        raw = self.page.evaluate(STATE_JS)
        return None if raw is None else sim_time_range(bytes(raw))

    def close(self) -> None:
        try:
            self.ctx.close()
        finally:
            self._pw.stop()
            shutil.rmtree(self.profile, ignore_errors=True)


def _end_by_pid(p: subprocess.Popen, sig=signal.SIGTERM, timeout_s: float = 30.0) -> int:
    """rtsim ends its viewer on SIGTERM; if it does not, its group and itself by pid."""
    import psutil
    try:
        kids = [c.pid for c in psutil.Process(p.pid).children(recursive=True)]
    except psutil.Error:
        kids = []
    try:
        os.kill(p.pid, sig)
        rc = p.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        rc = p.wait(timeout=10)
    except ProcessLookupError:
        rc = p.wait(timeout=10)
    for pid in kids:                        # the rerun binary runs in its own session
        try:
            os.killpg(pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
    return rc


def _rtsim(args: list[str]):
    import threading
    env = dict(os.environ)
    env.pop("DISPLAY", None)
    env.pop("WAYLAND_DISPLAY", None)
    p = subprocess.Popen([sys.executable, "-m", "rt_sim.cli", *args], cwd=ROOT, env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                         start_new_session=True)
    lines: list[tuple[float, str]] = []

    def read():
        for line in p.stdout:
            lines.append((time.monotonic(), line.rstrip("\n")))
    p.reader = threading.Thread(target=read, daemon=True)      # joined once p has ended
    p.reader.start()
    return p, lines


def _wait_line(p, lines, pattern: str, timeout_s: float, browser=None):
    """The first line of ``p`` matching ``pattern`` (its arrival time, the match); with a
    ``browser`` open, waiting in its ``pause``."""
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        for t, text in list(lines):
            m = re.search(pattern, text)
            if m:
                return t, m
        if p.poll() is not None and not any(re.search(pattern, x) for _t, x in lines):
            break
        if browser is None:
            time.sleep(0.05)
        else:
            browser.pause(50)
    raise AssertionError(f"no {pattern!r} within {timeout_s} s:\n" + "\n".join(x for _t, x in lines))


@pytest.fixture(scope="module")
def live_flight(playwright, tmp_path_factory):
    """A realtime nominal flight of LIVE_STOP_S with the web viewer, the page opened in
    Chromium as soon as the flight has started. Samples (plant sim time, viewer's latest
    sim_time) every 0.5 s until the flight ends; the plant's sim time is the wall clock since
    its "flight started" line less START_LEAD_S (late frames would make it smaller, so the
    lag measured is, if anything, too large)."""
    rrd = tmp_path_factory.mktemp("live") / "live.rrd"
    # the viewer is under test here, not the realtime budget: Chromium on the same 2 cores
    # can make a few commands late, and that must not fail the viewer's test
    p, lines = _rtsim(["fly", "nominal", "--mode", "realtime", "--viewer", "web",
                       "--record", str(rrd), "--set", f"run.stop_s={LIVE_STOP_S}",
                       "--set", "run.max_late_commands=100000"])
    browser = None
    samples: list[tuple[float, float]] = []
    try:
        t_url, m = _wait_line(p, lines, r"web viewer: (http://127\.0\.0\.1:\d+/\?url=\S+)", 180)
        browser = Browser(playwright, LIVE_VIEWPORT)      # at once, as a user would
        browser.open(m.group(1))
        t_open = time.monotonic()
        # the clock waits for the page to connect (--viewer-wait)
        t_start, _ = _wait_line(p, lines, r"flight started", 180 - (t_open - t_url), browser)
        t_seen, _ = _wait_line(p, lines, r"^rtsim: viewer connected after", 1)
        assert t_url < t_seen < t_start, "the flight starts once the page has connected"
        t_open -= t_start + START_LEAD_S
        while not any(x.startswith("recording: ") for _t, x in lines):
            now = time.monotonic()
            plant_t = now - t_start - START_LEAD_S
            if plant_t > LIVE_STOP_S + 60:
                raise AssertionError("the flight did not end")
            r = browser.sim_range()
            plant_t = 0.5 * (plant_t + time.monotonic() - t_start - START_LEAD_S)
            if r is not None and plant_t < LIVE_STOP_S - 0.05:
                samples.append((plant_t, r[1]))
                if len(samples) == 30:                 # mid-flight: what the user sees live
                    browser.page.screenshot(path=str(rrd.parent / "live.png"))
            browser.pause(500)
        outside = list(browser.outside)
    finally:
        if browser is not None:
            browser.close()
        rc = _end_by_pid(p)
        p.reader.join(30)            # its last lines ("viewer stopped") may still be in the pipe
    text = "\n".join(x for _t, x in lines)
    return {"rrd": rrd, "samples": samples, "t_open": t_open, "rc": rc, "text": text,
            "outside": outside}


def test_a_live_flight_with_the_web_viewer_open_flies_and_stays_on_loopback(live_flight):
    """The page reports the live recording's time during the flight, the flight is ok, the
    viewer stops with its line, and the page never tries to leave the machine."""
    s = np.array(live_flight["samples"]).reshape(-1, 2)
    assert len(s), f"the viewer never reported a sim_time range\n{live_flight['text']}"
    assert live_flight["rc"] == 0, live_flight["text"]
    assert "rtsim: viewer stopped" in live_flight["text"]
    assert not live_flight["outside"], f"the page tried to leave the machine: {live_flight['outside']}"


def test_live_viewer_follows_the_flight_while_it_flies(live_flight):
    """The page shows the flight as it happens: data arrives while the plant is still flying,
    and the viewer's latest sim time only moves forward and keeps moving (it is later in the
    last sample than in the first). Events and order, not a lag bound: how far it trails (0.4-0.5
    s on a quiet machine, 12 s with software rendering beside a second suite) is a speed
    figure, printed here and measured where the machine is quiet."""
    s = np.array(live_flight["samples"]).reshape(-1, 2)
    assert len(s) >= 3, f"the viewer reported a sim_time range too seldom\n{live_flight['text']}"
    lag = s[:, 0] - s[:, 1]
    print(f"page opened at plant t={live_flight['t_open']:.1f} s; first data at "
          f"t={s[0, 0]:.1f} s; lag median {np.median(lag):.2f} s, all: {np.round(lag, 2).tolist()}")
    assert s[0, 0] < LIVE_STOP_S                       # data came before the flight ended
    assert np.all(np.diff(s[:, 1]) >= 0.0), s[:, 1]    # never goes back
    assert s[-1, 1] > s[0, 1], s[:, 1]                 # and follows the flight
    assert np.all(s[:, 1] <= LIVE_STOP_S + 1e-6)


def test_finished_realtime_recording_loads_whole_in_rtsim_view(live_flight, playwright):
    """`rtsim view --web` of the realtime flight's recording: its whole sim_time range gets
    into the viewer (a compacted file; 3,372 chunks took the page over 40 s: how long it
    takes is printed, not asserted)."""
    from rt_sim.record.files import chunk_count, read_scalars
    rrd = live_flight["rrd"]
    end = max(float(t[-1]) for t, _v in read_scalars(rrd).values())
    assert end >= LIVE_STOP_S - 0.02
    n_chunks = chunk_count(rrd)
    p, lines = _rtsim(["view", str(rrd), "--web"])
    browser = None
    try:
        _t, m = _wait_line(p, lines, r"web viewer: (http://127\.0\.0\.1:\d+/\?url=\S+)", 60)
        browser = Browser(playwright, VIEWPORT)
        browser.open(m.group(1))
        t_end = time.monotonic() + 120
        t_first = r = None
        while time.monotonic() < t_end:
            r = browser.sim_range()
            now = time.monotonic()
            if r is not None and t_first is None:
                t_first = now
            if r is not None and r[1] >= end - 1e-6:
                break
            browser.pause(200)
        assert t_first is not None, "the viewer never reported a sim_time range"
        took = now - t_first
        print(f"rtsim view: {n_chunks} chunks; whole range (0-{end:.2f} s) {took:.1f} s after "
              f"the first data; range then {r}")
        assert r is not None and r[1] >= end - 1e-6, (took, r, end, n_chunks)
    finally:
        if browser is not None:
            browser.close()
        _end_by_pid(p)


# ---- rtsim compare: two flights in one viewer ----------------------------------------------------

def test_compare_opens_both_flights_on_every_view(flight, tmp_path, playwright):
    """`rtsim compare PRED.rrd LOG.rrd --web`: a predictive and a logarithmic nominal flight
    in one viewer; every time-series view of the Flight tab holds both runs, the first in
    blues, the second in oranges (rt_sim/record/compare.py RUN_PALETTES; where the two
    flights agree the second's line covers the first's and its legend entry still shows)."""
    from rt_sim.record.compare import RUN_PALETTES
    pred = record_flight(flight("nominal"), tmp_path / "pred.rrd")
    log = record_flight(flight("nominal", "fsw.steering=logarithmic"), tmp_path / "log.rrd")
    p, lines = _rtsim(["compare", str(pred), str(log), "--web"])
    browser = None
    both = None
    try:
        _t, m = _wait_line(p, lines, r"web viewer: (http://127\.0\.0\.1:\d+/\?url=\S+)", 90)
        assert "run1 nominal/predictive/" in m.string and "run2 nominal/logarithmic/" in m.string
        browser = Browser(playwright, VIEWPORT)
        browser.open(m.group(1))
        t_end = time.monotonic() + WAIT_S
        while time.monotonic() < t_end:
            browser.pause(3000)
            png = browser.page.screenshot()
            runs = [colour_cells(png, palette=RUN_PALETTES[i][:3]) for i in (0, 1)]
            both = np.minimum(*runs)
            both[0, 1] = 10**6                 # the list of runs, where the 3D view was
            if np.all(both > 25):
                break
        target = ROOT / "docs" / "screenshot-compare.png" if os.environ.get(
            "RTSIM_UPDATE_SCREENSHOT") else tmp_path / "compare.png"
        target.write_bytes(png)
        outside = list(browser.outside)
    finally:
        if browser is not None:
            browser.close()
        _end_by_pid(p)
    assert both is not None
    print(f"pixels of the rarer run per Flight-tab cell:\n{both}")
    assert np.all(both > 25), f"views without both runs (pixels of the rarer run per cell):\n{both}"
    assert not outside, f"the page tried to leave the machine: {outside}"
