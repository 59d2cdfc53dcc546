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
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

from links.rr_log import FSW_COLORS, LINK_COLORS, TRUTH_COLORS
from rt_sim.recording import PATH_COLOR, record_flight
from rt_sim.viewer import HOST, start_viewer

ROOT = Path(__file__).resolve().parent.parent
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


def colour_cells(png: bytes, rows: int = 3, cols: int = 4) -> np.ndarray:
    """(rows, cols): pixels in each grid cell close to a series colour."""
    import io

    from PIL import Image
    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(np.int32)
    h, w, _ = img.shape
    top, bottom = int(0.08 * h), int(0.96 * h)          # below the tab bar, above the time bar
    # series colours and the 3D path's
    palette = np.array(TRUTH_COLORS[:2] + FSW_COLORS[:2] + LINK_COLORS[:2] + (PATH_COLOR,))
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
                    time.sleep(3.0)
                    png = page.screenshot()
                    counts = colour_cells(png)
                    # every view of the grid but the text log (cell 11) shows lines
                    plots = counts.ravel()[:11]
                    if np.all(plots > 150):
                        break
                # the README's picture is refreshed on request only: a test run leaves the
                # checkout as it found it
                target = SCREENSHOT if os.environ.get("RTSIM_UPDATE_SCREENSHOT") else \
                    Path(profile).with_suffix(".png")
                target.parent.mkdir(exist_ok=True)
                target.write_bytes(png)
            finally:
                ctx.close()
    finally:
        viewer.stop()
        shutil.rmtree(profile, ignore_errors=True)
    assert counts is not None
    plots = counts.ravel()[:11]
    assert np.all(plots > 150), f"views without data (series-colour pixels per cell):\n{counts}"
    assert not outside, f"the page tried to leave the machine: {outside}"
