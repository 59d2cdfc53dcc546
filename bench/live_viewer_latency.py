"""Issue 34's live-viewer goal, measured: Rerun's latency figure in headless Chromium
(software rendering, a 1600 x 1000 window) at 10, 20, 30 and 40 s of a realtime nominal
flight with ``--viewer web``.

    .venv/bin/python -m bench.live_viewer_latency OUT_DIR [--viewport WxH] [--set KEY=VALUE ...]

RTSIM_LIVE_EVERY / RTSIM_LIVE_BLOCKS in the environment set what the live stream gets
(links/rr_log.py).

The viewer draws everything, its latency figure included, into one WebGL canvas: there is no
DOM to read it from. So at each reading this saves the page (``t10.png`` ...) and its top
bar, enlarged 3x (``t10-top.png`` ...), where the figure is drawn, and prints beside it what
the page reports through the Viewer Control API: the newest sim time it holds, and the
plant's sim time then (their difference: how far the data it has ingested trails the
flight). Every process is on 127.0.0.1, bounded, and ended by its pid.
"""
from __future__ import annotations

import io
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

READ_AT_S = (10.0, 20.0, 30.0, 40.0)
VIEWPORT = {"width": 1600, "height": 1000}
HOST = "127.0.0.1"


def main(argv: list[str]) -> int:
    out = Path(argv[0])
    out.mkdir(parents=True, exist_ok=True)
    extra = argv[1:]
    viewport = dict(VIEWPORT)
    if extra[:1] == ["--viewport"]:
        w, h = extra[1].split("x")
        viewport, extra = {"width": int(w), "height": int(h)}, extra[2:]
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

    def wait(pattern, timeout_s=240.0):
        t_end = time.monotonic() + timeout_s
        while time.monotonic() < t_end:
            for t, x in list(lines):
                m = re.search(pattern, x)
                if m:
                    return t, m
            time.sleep(0.05)
        raise SystemExit(f"no {pattern!r}:\n" + "\n".join(x for _t, x in lines))
    import playwright.sync_api as pw
    from PIL import Image
    readings = []
    profile = tempfile.mkdtemp(prefix="rtsim-chromium-")
    try:
        _t, m = wait(r"web viewer: (http://127\.0\.0\.1:\d+/\?url=\S+)")
        t_start, _ = wait(r"flight started")
        with pw.sync_playwright() as play:
            ctx = play.chromium.launch_persistent_context(
                profile, executable_path=CHROMIUM, headless=True, args=FLAGS, viewport=viewport)
            ctx.route("**/*", lambda r: r.continue_() if r.request.url.startswith(
                (f"http://{HOST}:", "data:", "blob:")) else r.abort())
            page = ctx.new_page()
            page.goto(m.group(1), wait_until="load", timeout=60_000)
            page.wait_for_function("() => !!window._handle", timeout=90_000)
            for t_read in READ_AT_S:
                while time.monotonic() - t_start - START_LEAD_S < t_read:
                    time.sleep(0.05)
                plant_t = time.monotonic() - t_start - START_LEAD_S
                png = page.screenshot()
                raw = page.evaluate(STATE_JS)
                r = None if raw is None else sim_time_range(bytes(raw))
                name = f"t{t_read:.0f}"
                (out / f"{name}.png").write_bytes(png)
                img = Image.open(io.BytesIO(png))
                top = img.crop((0, 0, img.width, 40))
                top.resize((top.width * 3, top.height * 3)).save(out / f"{name}-top.png")
                held = None if r is None else r[1]
                readings.append({"at_s": round(plant_t, 2), "viewer_sim_time_s": held,
                                 "ingest_lag_s": None if held is None else round(plant_t - held, 2)})
                print(strict_json.dumps(readings[-1]), flush=True)
            ctx.close()
    finally:
        shutil.rmtree(profile, ignore_errors=True)
        try:
            os.kill(p.pid, signal.SIGTERM)
            p.wait(timeout=60)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    text = "\n".join(x for _t, x in lines)
    late = re.search(r"late commands\s+(\d+)", text)
    print(f"late commands {late.group(1) if late else '?'}")
    strict_json.write(out / "readings.json", readings, indent=1)
    (out / "rtsim.txt").write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
