"""The live viewer's floor, without a flight: a synthetic stream to rtsim's web viewer.

    E=1 V=1 P=1 .venv/bin/python -m bench.live_viewer_floor OUT_DIR

E entities of S series each, sent every P s (R rows a send), drawn by a layout of V
time-series views (PLAY: the time panel's play state), opened in headless Chromium with
software rendering at 1600 x 1000 (bench/live_viewer_latency.py). At 10, 20, 30 and 40 s it
prints the frames the viewer has drawn so far, Rerun's latency figure (tesseract), how far the
data the page holds trails the last send, and the load average. Everything on 127.0.0.1, the
viewer ended by its pid.
"""
import io, os, shutil, sys, tempfile, threading, time
from pathlib import Path
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import numpy as np, rerun as rr, rerun.blueprint as rrb
from rt_sim.record.viewer import start_viewer, HOST
from tests.record.test_browser import CHROMIUM, FLAGS, STATE_JS, sim_time_range
from bench.live_viewer_latency import FRAMES_INIT_JS, read_figure
from links.rr_log import send_rows

def main():
    E, S, P, R, V, T = (int(os.environ.get("E", 1)), int(os.environ.get("S", 2)),
                        float(os.environ.get("P", 1)), int(os.environ.get("R", 4)),
                        int(os.environ.get("V", 1)), float(os.environ.get("T", 40)))
    play = os.environ.get("PLAY", "following")
    if len(sys.argv) < 2 or sys.argv[1].startswith("-"):   # --help: not a folder to make
        print(__doc__)
        sys.exit(0 if sys.argv[1:2] in (["-h"], ["--help"]) else 2)
    out = sys.argv[1]; os.makedirs(out, exist_ok=True)
    viewer = start_viewer("web")
    rec = rr.RecordingStream("rtsim", recording_id="synth" + str(time.time()))
    rec.set_sinks(rr.GrpcSink(viewer.grpc_url))
    ents = [f"/e{i}" for i in range(E)]
    views = [rrb.TimeSeriesView(name=f"v{j}", origin="/", contents=[ents[j % E]]) for j in range(V)]
    rec.send_blueprint(rrb.Blueprint(rrb.Grid(*views, grid_columns=4 if V > 9 else 3 if V > 4 else 2 if V > 1 else 1),
        rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline="sim_time", play_state=play, state="collapsed"), auto_views=False),
        make_active=True, make_default=True)
    for e in ents:
        rec.log(e, rr.SeriesLines(names=[f"s{k}" for k in range(S)]), static=True)
    stop = threading.Event()
    t0 = time.monotonic()
    def sender():
        n = 0
        while not stop.is_set():
            t_next = t0 + (n + 1) * P
            time.sleep(max(0, t_next - time.monotonic()))
            t = n * P + np.arange(R) * (P / R)
            fr = np.round(t / 0.01).astype(np.int64)
            ns = np.round(t * 1e9).astype(np.int64)
            for i, e in enumerate(ents):
                send_rows(rec, e, fr, ns, np.sin(t[:, None] + np.arange(S)[None, :] + i))
            n += 1
    th = threading.Thread(target=sender, daemon=True); th.start()
    import playwright.sync_api as pw
    from PIL import Image
    readings = []
    prof = tempfile.mkdtemp()
    try:
        with pw.sync_playwright() as p:
            ctx = p.chromium.launch_persistent_context(prof, executable_path=CHROMIUM, headless=True,
                                                       args=FLAGS, viewport={"width": 1600, "height": 1000})
            ctx.route("**/*", lambda r: r.continue_() if r.request.url.startswith((f"http://{HOST}:", "data:", "blob:")) else r.abort())
            page = ctx.new_page(); page.add_init_script(FRAMES_INIT_JS)
            page.goto(viewer.web_url, wait_until="load", timeout=60000)
            page.wait_for_function("() => !!window._handle", timeout=90000)
            for ta in (10, 20, 30, 40):
                if ta > T: break
                while time.monotonic() - t0 < ta: page.wait_for_timeout(50)   # the guard answers here
                now = time.monotonic() - t0
                raw = page.evaluate(STATE_JS); r = None if raw is None else sim_time_range(bytes(raw))
                png = page.screenshot()
                img = Image.open(io.BytesIO(png)); top = img.crop((0, 0, img.width, 40))
                name = f"{out}/t{ta}"
                img.save(name + ".png"); top.resize((top.width * 3, top.height * 3)).save(name + "-top.png")
                frames = page.evaluate("() => window.__frames || 0")
                readings.append(dict(at=round(now, 1), held=None if r is None else r[1], frames=frames,
                                     load=round(os.getloadavg()[0], 2), name=name))
            ctx.close()
    finally:
        stop.set(); viewer.stop(); shutil.rmtree(prof, ignore_errors=True)
    for r in readings:
        r["lat"], _ = read_figure(r.pop("name") + "-top.png")
        r["lag"] = None if r["held"] is None else round(r["at"] - P - r["held"], 1)
    print(f"E={E} S={S} P={P} R={R} V={V} play={play}: " + " | ".join(
        f"{r['at']:.0f}s frames {r['frames']} lat {r['lat']} lag {r['lag']} load {r['load']}" for r in readings), flush=True)


if __name__ == "__main__":
    main()
