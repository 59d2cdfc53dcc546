"""Issue 34's live-viewer goal, measured: Rerun's latency figure in headless Chromium
(software rendering, a 1600 x 1000 window) at 10, 20, 30 and 40 s of a realtime nominal
flight with ``--viewer web``.

    .venv/bin/python -m bench.live_viewer_latency OUT_DIR [--viewport WxH] [--at 10,20,...]
        [--late-open] [rtsim fly options: --viewer-wait S, --set KEY=VALUE ...]

RTSIM_LIVE_EVERY / RTSIM_LIVE_BLOCKS in the environment set what the live stream gets
(links/rr_log.py).

The viewer draws everything, its latency figure included, into one WebGL canvas: there is no
DOM to read it from. So at each reading this saves the page (``t10.png`` ...) and its top
bar, enlarged 3x (``t10-top.png`` ...), where the figure is drawn, and prints beside it what
the page reports through the Viewer Control API: the newest sim time it holds, and the
plant's sim time then (their difference: how far the data it has ingested trails the
flight). Every process is on 127.0.0.1, bounded, and ended by its pid.

Beside each reading: the figure read from the top bar by ``tesseract`` when it is installed
(Debian's ``tesseract-ocr``; Rerun draws it only while the latency is large enough: none
drawn with data arriving is a small latency, and figures from 0.3 s up have been read; without
tesseract the summary says so, and the ``tNN-top.png`` images are there to look at), the
frames the viewer has drawn so far (it takes in new data in its frames, at most about 10 ms
of it per frame) and the page's main-thread busy time
(Chrome's TaskDuration), and the machine's load average. ``--at 10,20,end`` chooses the readings (s of flight;
``end``: 0.3 s before the flight's last frame). The page is opened as soon as rtsim prints
its URL, as a user would: rtsim holds the clock until it has connected and settled
(``--viewer-wait``, ``--viewer-settle``; pass ``--viewer-wait 0`` to fly at once).
``--late-open`` opens it only once the flight has started (with ``--viewer-wait 0``: a page
opened mid-flight).

Every wait here is playwright's own (``pause``): the loopback guard (``ctx.route``) is
answered in this process, so while it sat in ``time.sleep`` the page's requests, its gRPC
data among them, waited too. That held the page off its data until the first reading, and
was most of the 10 s reading's 5-80 s latency before this was found.
"""
from __future__ import annotations

import io
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from rt_sim import strict_json  # noqa: E402
from tests.record.test_browser import (CHROMIUM, FLAGS, START_LEAD_S, STATE_JS,  # noqa: E402
                                       sim_time_range)

READ_AT = ("10", "20", "30", "40", "end")
END_LEAD_S = 0.3                    # the "end" reading: this long before the last frame
# frames the viewer asks for (eframe draws each in a requestAnimationFrame callback)
FRAMES_INIT_JS = """(() => { window.__frames = 0; const raf = window.requestAnimationFrame.bind(window);
  window.requestAnimationFrame = cb => { window.__frames++; return raf(cb); }; })()"""
LATENCY_RE = re.compile(r"(\d+(?:[.,]\d+)?)\s*(ms|s)\b[^\n]{0,3}latency|latency:?\s*(\d+(?:[.,]\d+)?)\s*(ms|s)\b",
                        re.IGNORECASE)


def flight_end_s(sets: list[str]) -> float:
    """The sim time of the nominal flight's last frame with these ``--set`` options."""
    from rt_sim.run.flight import build_truth_model
    from rt_sim.run.loop import frames_to_fly
    from rt_sim.scenario import load_scenario
    from links.messages import FRAME_S
    scn = load_scenario("nominal", sets)
    return frames_to_fly(scn, build_truth_model(scn)) * FRAME_S


def read_figure(png: Path) -> tuple[float | None, str]:
    """(Rerun's latency figure in s, or None if none is drawn; the text read) by tesseract."""
    exe = shutil.which("tesseract")
    if exe is None:
        return None, "(tesseract not installed)"
    text = subprocess.run([exe, str(png), "-"], capture_output=True, text=True).stdout
    text = " ".join(text.split())
    m = LATENCY_RE.search(text)
    if not m:
        return None, text
    num, unit = (m.group(1), m.group(2)) if m.group(1) else (m.group(3), m.group(4))
    v = float(num.replace(",", "."))
    return (v / 1000.0 if unit.lower() == "ms" else v), text
VIEWPORT = {"width": 1600, "height": 1000}
HOST = "127.0.0.1"


def pause(page=None, ms: int = 50) -> None:
    """Wait ``ms``; with a page, in playwright's own wait, which keeps its events flowing.
    The loopback guard (``ctx.route``) is answered in this process: while it sleeps in
    ``time.sleep`` no request of the page gets through, the viewer's gRPC data among them."""
    if page is None:
        time.sleep(ms / 1000.0)
    else:
        page.wait_for_timeout(ms)


def main(argv: list[str]) -> int:
    if not argv or argv[0].startswith("-"):      # --help, or options before OUT_DIR
        print(__doc__)
        return 0 if argv[:1] in (["-h"], ["--help"]) else 2
    out = Path(argv[0])
    out.mkdir(parents=True, exist_ok=True)
    extra = argv[1:]
    viewport = dict(VIEWPORT)
    read_at = READ_AT
    open_at_url = True
    while extra[:1] in (["--viewport"], ["--at"], ["--late-open"]):
        if extra[0] == "--late-open":
            open_at_url, extra = False, extra[1:]
            continue
        if extra[0] == "--viewport":
            w, h = extra[1].split("x")
            viewport = {"width": int(w), "height": int(h)}
        else:
            read_at = tuple(extra[1].split(","))
        extra = extra[2:]
    sets = [extra[i + 1] for i, a in enumerate(extra[:-1]) if a == "--set"]
    t_last = flight_end_s(sets)
    at_s = [t_last - END_LEAD_S if a == "end" else float(a) for a in read_at]
    env = dict(os.environ)
    env.pop("DISPLAY", None)
    env.pop("WAYLAND_DISPLAY", None)
    p = subprocess.Popen([sys.executable, "-m", "rt_sim.cli", "fly", "nominal", "--mode",
                          "realtime", "--viewer", "web", "--record", str(out / "live.rrd"),
                          "--set", "run.max_late_commands=100000", *extra], cwd=ROOT, env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                         start_new_session=True)
    lines: list[tuple[float, str]] = []
    threading.Thread(target=lambda: [lines.append((time.monotonic(), ln.rstrip()))
                                     for ln in p.stdout], daemon=True).start()

    def wait(pattern, timeout_s=240.0, page=None):
        t_end = time.monotonic() + timeout_s
        while time.monotonic() < t_end:
            for t, x in list(lines):
                m = re.search(pattern, x)
                if m:
                    return t, m
            pause(page)
        raise SystemExit(f"no {pattern!r}:\n" + "\n".join(x for _t, x in lines))
    import playwright.sync_api as pw
    from PIL import Image
    readings = []
    profile = tempfile.mkdtemp(prefix="rtsim-chromium-")
    try:
        _t, m = wait(r"web viewer: (http://127\.0\.0\.1:\d+/\?url=\S+)")
        if not open_at_url:
            t_start, _ = wait(r"flight started")
        with pw.sync_playwright() as play:
            ctx = play.chromium.launch_persistent_context(
                profile, executable_path=CHROMIUM, headless=True, args=FLAGS, viewport=viewport)
            ctx.route("**/*", lambda r: r.continue_() if r.request.url.startswith(
                (f"http://{HOST}:", "data:", "blob:")) else r.abort())
            page = ctx.new_page()
            cdp = ctx.new_cdp_session(page)          # the page's main-thread busy time
            cdp.send("Performance.enable")
            page.add_init_script(FRAMES_INIT_JS)
            page.goto(m.group(1), wait_until="load", timeout=60_000)
            page.wait_for_function("() => !!window._handle", timeout=90_000)
            if open_at_url:
                t_start, _ = wait(r"flight started", page=page)
            for label, t_read in zip(read_at, at_s):
                while time.monotonic() - t_start - START_LEAD_S < t_read:
                    pause(page)
                plant_t = time.monotonic() - t_start - START_LEAD_S
                raw = page.evaluate(STATE_JS)
                r = None if raw is None else sim_time_range(bytes(raw))
                name = "tend" if label == "end" else f"t{t_read:.0f}"
                try:                             # seconds when the page draws slowly
                    png = page.screenshot(timeout=60_000)
                except pw.Error as exc:          # a page that draws no frame in a minute
                    png = None
                    print(f"no screenshot at {t_read:.0f} s: {str(exc).splitlines()[0]}", flush=True)
                shot_t = time.monotonic() - t_start - START_LEAD_S
                if png is not None:
                    (out / f"{name}.png").write_bytes(png)
                    img = Image.open(io.BytesIO(png))
                    top = img.crop((0, 0, img.width, 40))
                    top.resize((top.width * 3, top.height * 3)).save(out / f"{name}-top.png")
                busy = {x["name"]: x["value"] for x in cdp.send("Performance.getMetrics")["metrics"]}
                held = None if r is None else r[1]
                readings.append({"page_busy_s": round(busy.get("TaskDuration", math.nan), 2),
                                 "frames": page.evaluate("() => window.__frames"),
                                 "at_s": round(plant_t, 2), "viewer_sim_time_s": held,
                                 "ingest_lag_s": None if held is None else round(plant_t - held, 2),
                                 "screenshot_at_s": round(shot_t, 2),
                                 "load_avg_1min": round(os.getloadavg()[0], 2), "name": name})
                print(strict_json.dumps(readings[-1]), flush=True)
            ctx.close()
        wait(r"Ctrl-C to stop", 120.0)      # the flight's summary (its late commands) is out
    finally:
        shutil.rmtree(profile, ignore_errors=True)
        try:
            os.kill(p.pid, signal.SIGTERM)
            p.wait(timeout=60)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    for r in readings:                  # read after the flight: tesseract takes a core
        top = out / f"{r['name']}-top.png"
        r["latency_figure_s"], r["top_text"] = read_figure(top) if top.is_file() else (None, "")
    text = "\n".join(x for _t, x in lines)
    late = re.search(r"late commands\s+(\d+)", text)
    print(f"late commands {late.group(1) if late else '?'}")
    load = f"load average at the end {os.getloadavg()[0]:.2f}"
    if shutil.which("tesseract") is None:      # nothing was read: "-" would claim none drawn
        print("latency figure: not read (tesseract not installed): look at "
              + ", ".join(f"{r['name']}-top.png" for r in readings) + f" in {out}; {load}")
    else:
        print("latency figure (s; - : none drawn): " + "  ".join(
            f"{r['at_s']:.0f}: {'-' if r['latency_figure_s'] is None else r['latency_figure_s']}"
            for r in readings) + f"; {load}")
    strict_json.write(out / "readings.json", readings, indent=1)
    (out / "rtsim.txt").write_text(text)
    return 0


def run(results: list) -> None:
    """``make bench``: one realtime nominal flight with the page opened at its URL (skipped,
    with a line, without Chromium or tesseract: ``make browser`` installs Chromium)."""
    if not (Path(CHROMIUM).is_file() and shutil.which("tesseract")):
        print("# live viewer: skipped (no chromium or no tesseract)", file=sys.stderr)
        return
    with tempfile.TemporaryDirectory(prefix="rtsim-live-bench-") as d:
        main([d])
        readings = json.loads((Path(d) / "readings.json").read_text())
        text = (Path(d) / "rtsim.txt").read_text()
    late = re.search(r"late commands\s+(\d+)", text)
    figures = [r["latency_figure_s"] for r in readings if r["latency_figure_s"] is not None]
    results.append({"name": "live_viewer_readings_over_1s", "value": float(sum(
        f > 1.0 for f in figures)), "unit": f"of {len(readings)} readings",
        "baseline": {"name": "target", "value": 0.0, "unit": "readings"}})
    results.append({"name": "live_viewer_worst_latency_figure", "value": float(max(
        figures, default=0.0)), "unit": "s (0: none drawn)",
        "baseline": {"name": "target", "value": 1.0, "unit": "s"}})
    results.append({"name": "live_viewer_flight_late_commands",
                    "value": float(late.group(1)) if late else math.nan, "unit": "commands",
                    "baseline": {"name": "target", "value": 0.0, "unit": "commands"}})


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
