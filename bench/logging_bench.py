"""Logging benchmark (issue 5): what recording costs a frame, and a batch flight's recording
time beside its flying time.

    python -m bench.logging_bench            # prints the results
    from bench.logging_bench import run; run(results)   # appends {name, value, unit, baseline}

Per frame: the plant's ``PlantRecorder.add_frame`` and the flight software's
``FswRecorder.add_step`` fed a nominal flight's rows as fast as they go (the worst case: rerun's
batcher thread competes with the caller; real time leaves it 10 ms a frame), writing a file.
The mean includes the ``send_columns`` calls staggered over the frames after each flush, so it
is the amortized cost; p99 and max show the frames that carry a send. Then the plant's again
at the real 10 ms pace, beside a null frame measured the same way (on these shared machines a
thread woken from sleep runs Python several times slower than a hot loop; the null frame
shows how much of that is the machine). Baselines: the 10 ms frame (target: under 5 % = 500
us), and the naive way, one ``rr.log`` per signal per frame, measured in the same run. Batch: ``record_flight`` of a 45 s flight beside ``fly_batch``'s
wall time (target: recording no longer than flying).
"""
from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from links.messages import FRAME_S
ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from rt_sim import strict_json

FRAME_US = 10_000.0
NAIVE_FRAMES = 300
PACED_FRAMES = 600                 # 6 s at the real 10 ms pace


def _paced(fn, n: int) -> np.ndarray:
    """ns per call of ``fn(k)`` called every 10 ms (sleep, then spin to the frame start), as
    the real-time executive would: a sleeping thread wakes up slower than a hot loop runs."""
    ns = np.empty(n, dtype=np.int64)
    clock = time.perf_counter_ns
    t_next = time.perf_counter()
    for k in range(n):
        t_next += FRAME_US * 1e-6
        while time.perf_counter() < t_next - 5e-4:
            time.sleep(2e-4)
        while time.perf_counter() < t_next:
            pass
        t0 = clock()
        fn(k)
        ns[k] = clock() - t0
    return ns


def paced_cost(rec, tmp: Path) -> tuple[dict, dict]:
    """PlantRecorder.add_frame at the real pace, beside a null frame (the row copy alone)."""
    from rt_sim.record.live import PlantRecorder
    buf = np.empty((50, rec.truth.shape[1]))

    def null(k):
        buf[k % 50] = rec.truth[k]
    base = _stats_us(_paced(null, PACED_FRAMES))
    pr = PlantRecorder("bench-paced", None, tmp / "paced.rrd", scenario=rec.scenario, mode="bench")
    stats = {"lateness_us": 3.0, "compute_us": 30.0, "round_trip_us": 110.0, "late": 0, "dropped": 0}
    st = _stats_us(_paced(lambda k: pr.add_frame(k, float(rec.truth_t_s[k]), rec.truth[k],
                                                 rec.nozzle_cmd[k], stats), PACED_FRAMES))
    pr.close()
    return st, base


def _stats_us(ns: np.ndarray) -> dict[str, float]:
    us = ns / 1000.0
    return {"mean": float(us.mean()), "p99": float(np.percentile(us, 99)), "max": float(us.max())}


def plant_cost(rec, tmp: Path) -> tuple[dict, float]:
    from rt_sim.record.live import PlantRecorder
    pr = PlantRecorder("bench", None, tmp / "plant.rrd", scenario=rec.scenario, mode="bench")
    n = rec.truth.shape[0]
    stats = {"lateness_us": 3.0, "compute_us": 30.0, "round_trip_us": 110.0, "late": 0, "dropped": 0}
    ns = np.empty(n, dtype=np.int64)
    clock = time.perf_counter_ns
    for k in range(n):
        row, cmd, t = rec.truth[k], rec.nozzle_cmd[k], float(rec.truth_t_s[k])
        t0 = clock()
        pr.add_frame(k, t, row, cmd, stats)
        ns[k] = clock() - t0
    t0 = time.perf_counter()
    pr.close()
    return _stats_us(ns), time.perf_counter() - t0


def fsw_cost(rec, tmp: Path) -> tuple[dict, float]:
    from flight_sw.recorder import FswRecorder
    keys = list(rec.fsw)
    rows = [{key: float(rec.fsw[key][k]) for key in keys} for k in range(len(rec.fsw_t_s))]
    ups = rec.predictive_updates
    seen = [[u for u in ups if u.t_a_s <= t + 1e-9] for t in rec.fsw_t_s]  # the growing list
    r = FswRecorder("bench", tmp / "fsw.rrd")
    ns = np.empty(len(rows), dtype=np.int64)
    clock = time.perf_counter_ns
    for k, tlm in enumerate(rows):
        t, u = float(rec.fsw_t_s[k]), seen[k]
        t0 = clock()
        r.add_step(k, t, tlm, u)
        ns[k] = clock() - t0
    t0 = time.perf_counter()
    r.close()
    return _stats_us(ns), time.perf_counter() - t0


def naive_cost(rec, tmp: Path) -> dict:
    """One rr.log per truth signal per frame, with the two set_time calls: the baseline."""
    import rerun as rr
    from rt_sim.plant.kernel import TRUTH_NAMES
    s = rr.RecordingStream("rtsim-bench", recording_id="naive")
    s.set_sinks(rr.FileSink(str(tmp / "naive.rrd")))
    ns = np.empty(NAIVE_FRAMES, dtype=np.int64)
    clock = time.perf_counter_ns
    for k in range(NAIVE_FRAMES):
        row = rec.truth[k]
        t0 = clock()
        s.set_time("frame", sequence=k + 1)
        s.set_time("sim_time", duration=float(rec.truth_t_s[k]))
        for i, name in enumerate(TRUTH_NAMES):
            s.log(f"/naive/{name}", rr.Scalars(float(row[i])))
        ns[k] = clock() - t0
    s.disconnect()
    return _stats_us(ns)


def batch_cost(tmp: Path) -> tuple[float, float, float]:
    from rt_sim.run.flight import fly_batch
    from rt_sim.record.batch import record_flight
    from rt_sim.scenario import load_scenario
    scn = load_scenario("nominal", ["run.extra_s=1.8"])          # 43.2 s burn + 1.8 s = 45 s
    fly_batch(scn)                                              # numba and rerun warm
    t0 = time.perf_counter()
    rec = fly_batch(scn)
    fly_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    record_flight(rec, tmp / "batch.rrd")
    rec_s = time.perf_counter() - t0
    return fly_s, rec_s, rec.truth.shape[0] * FRAME_S


def run(results: list) -> list:
    """Measure and append ``{name, value, unit, baseline}`` dicts to ``results``."""
    from rt_sim.run.flight import fly_batch
    from rt_sim.scenario import load_scenario
    rec = fly_batch(load_scenario("nominal"))
    frame = {"name": "frame_period", "value": FRAME_US, "unit": "us"}
    budget = {"name": "target_5pct_of_frame", "value": 0.05 * FRAME_US, "unit": "us"}
    with tempfile.TemporaryDirectory(prefix="rtsim-logbench-") as d:
        tmp = Path(d)
        naive = naive_cost(rec, tmp)
        plant, plant_close = plant_cost(rec, tmp)
        fsw, fsw_close = fsw_cost(rec, tmp)
        paced, paced_null = paced_cost(rec, tmp)
        fly_s, rec_s, flight_s = batch_cost(tmp)
    naive_b = {"name": "naive_rr_log_per_signal_mean", "value": round(naive["mean"], 2), "unit": "us"}
    for who, st, close_s in (("plant", plant, plant_close), ("fsw", fsw, fsw_close)):
        results.append({"name": f"logging.{who}_per_frame_mean", "value": round(st["mean"], 2),
                        "unit": "us", "baseline": naive_b})
        results.append({"name": f"logging.{who}_per_frame_pct", "value": round(100 * st["mean"] / FRAME_US, 3),
                        "unit": "% of frame", "baseline": {"name": "target", "value": 5.0, "unit": "%"}})
        results.append({"name": f"logging.{who}_per_frame_p99", "value": round(st["p99"], 1),
                        "unit": "us", "baseline": budget})
        results.append({"name": f"logging.{who}_per_frame_max", "value": round(st["max"], 1),
                        "unit": "us", "baseline": frame})
        results.append({"name": f"logging.{who}_close", "value": round(close_s * 1e3, 1),
                        "unit": "ms", "baseline": None})
    for q in ("mean", "p99", "max"):
        results.append({"name": f"logging.plant_paced_{q}", "value": round(paced[q], 1), "unit": "us",
                        "baseline": {"name": f"null_frame_paced_{q}", "value": round(paced_null[q], 1),
                                     "unit": "us"}})
    results.append({"name": "logging.naive_per_frame_mean", "value": round(naive["mean"], 2),
                    "unit": "us", "baseline": frame})
    results.append({"name": "logging.batch_record_45s_flight", "value": round(rec_s, 3), "unit": "s",
                    "baseline": {"name": "fly_batch_wall_same_flight", "value": round(fly_s, 3),
                                 "unit": "s"}})
    results.append({"name": "logging.batch_record_vs_flight_time", "value": round(rec_s / flight_s, 5),
                    "unit": "s per s flown", "baseline": {"name": "target", "value": 1.0,
                                                          "unit": "s per s flown"}})
    return results


if __name__ == "__main__":
    out = run([])
    for r in out:
        b = r.get("baseline") or {}
        print(f"{r['name']:<40} {r['value']:>12} {r['unit']:<14} | {b.get('name', '')} "
              f"{b.get('value', '')} {b.get('unit', '')}")
    if "--json" in sys.argv:
        print(strict_json.dumps(out, indent=2))
