"""Rerun recordings (issue 5): values read back with rerun's own reader equal the summary's,
every signal is recorded, two processes end in one recording id, files verify, and a killed
run leaves a loadable file."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import tomllib
from pathlib import Path

import numpy as np
import pytest

from flight_sw.recorder import FSW_GROUPS, PHASE_NAMES, FswRecorder, logged_tlm_keys
from links.messages import FRAME_S
from rt_sim.plant import kernel as plant
from rt_sim.record.blueprint import view_entities
from rt_sim.record.batch import record_flight
from rt_sim.record.entities import PLANT_GROUPS
from rt_sim.record.files import (entity_paths, merge_recordings, read_scalars, recording_ids, verify_recording)
from rt_sim.record.live import PlantRecorder

ROOT = Path(__file__).resolve().parents[2]
REL = 1e-6


def _tee_to_files(tmp_path):
    """A TeeStream whose file and live streams both write files (file.rrd, live.rrd), to be
    read back."""
    import rerun as rr

    from links.rr_log import TeeStream
    streams = []
    for name in ("file", "live"):
        r = rr.RecordingStream("rtsim", recording_id="tee")
        r.set_sinks(rr.FileSink(str(tmp_path / f"{name}.rrd")))
        streams.append(r)
    return TeeStream(*streams)

def _q_burnout_and_max_qalpha(path, t_bo):
    d = read_scalars(path, "/plant/aero")
    t_q, q = d["/plant/aero/q"]
    t_qa, qa = d["/plant/aero/qalpha"]
    flown = t_qa <= t_bo + 1e-9
    return float(np.interp(t_bo, t_q, q[:, 0])), float(np.max(qa[flown, 0]))


def _assert_matches_summary(path, summary):
    q_bo, qa_max = _q_burnout_and_max_qalpha(path, summary["t_burnout_s"])
    assert q_bo == pytest.approx(summary["q_burnout_psf"], rel=REL)
    assert qa_max == pytest.approx(summary["max_qalpha_deg_psf"], rel=REL)


@pytest.fixture(scope="module")
def batch_file(tmp_path_factory, flight):
    rec = flight("nominal")
    return rec, record_flight(rec, tmp_path_factory.mktemp("rec") / "nominal.rrd", run_id="t1")


def test_batch_recording_equals_summary(batch_file):
    rec, path = batch_file
    _assert_matches_summary(path, rec.summary)
    assert len(recording_ids(path)) == 1


def test_the_views_reference_lines_are_the_limits_the_code_flies(batch_file):
    """q-alpha's 10,000 / 12,000 deg psf, the scenario's targeted q, the nozzle's stops and
    the command deadline: drawn from the values the plant and the flight software use, over
    the whole flight."""
    import math

    from links.messages import COMMAND_DELAY_NS
    from rt_sim.plant.vehicle import ACT_POS_LIMIT_RAD
    rec, path = batch_file
    d = read_scalars(path)
    stop = math.degrees(ACT_POS_LIMIT_RAD)
    for entity, values in (("/plant/aero/qalpha_limits", [10_000.0, 12_000.0]),
                           ("/plant/aero/q_target", [rec.scenario["fsw.q_desired_psf"]]),
                           ("/plant/nozzle_limits", [stop, -stop]),
                           ("/link/deadline", [COMMAND_DELAY_NS / 1000.0])):
        t, v = d[entity]
        assert v.tolist() == [values, values], entity
        assert t[0] == 0.0 and t[-1] == pytest.approx(rec.truth_t_s[-1]), entity


def test_batch_recording_has_every_signal_and_the_blueprint_entities(batch_file):
    rec, path = batch_file
    # every truth column and every telemetry key has a home (a new one must be mapped)
    covered = sorted(s for g in PLANT_GROUPS for s in g.sources)
    assert covered == list(range(plant.N_TRUTH))
    assert set(rec.fsw) <= logged_tlm_keys(), set(rec.fsw) - logged_tlm_keys()
    paths = entity_paths(path)
    missing = view_entities(True) - paths      # batch records frame timing under /link too
    assert not missing
    assert {"/meta/run", "/meta/scenario", "/meta/fsw_params", "/meta/versions"} <= paths
    d = read_scalars(path)
    assert d["/fsw/predictive/gamma"][1].shape == (len(rec.predictive_updates), 4)
    # degrees for display, NaN-free truth; gamma_p hidden until steering starts
    t, gamma = d["/plant/gamma"]
    assert gamma[-1, 0] == pytest.approx(rec.summary["gamma_burnout_deg"], abs=0.5)
    t_s, steer = d["/fsw/steering"]
    assert np.all(np.isnan(steer[t_s < 11.9]))
    assert np.all(np.isfinite(steer[t_s > 12.2]))


def test_batch_recording_metadata_is_the_resolved_scenario(batch_file):
    import rerun.chunk as rc
    rec, path = batch_file
    texts = {}
    for ch in rc.RrdReader(str(path)).stream().to_chunks():
        if ch.entity_path.startswith("/meta/"):
            rb = ch.to_record_batch()
            col = next(n for n in rb.schema.names if n.endswith("TextDocument:text"))
            texts[ch.entity_path] = rb.column(col).to_pylist()[0][0]
    assert texts["/meta/scenario"] == rec.scenario.to_toml()
    assert tomllib.loads(texts["/meta/scenario"])["name"] == "nominal"
    assert "nsteer = 25" in texts["/meta/fsw_params"]
    assert "rerun-sdk: 0.41" in texts["/meta/versions"]
    assert "run_id" in texts["/meta/run"]


def test_recording_passes_rerun_verify(batch_file):
    ok, out = verify_recording(batch_file[1])
    assert ok, out


def test_phase_names_match_the_flight_software():
    from flight_sw import core
    assert PHASE_NAMES == core.PHASE_NAMES


def test_flight_software_recorder_does_not_import_the_plant():
    code = ("import sys, flight_sw.recorder; "
            "bad = [m for m in sys.modules if m == 'rt_sim' or m.startswith('rt_sim.')]; "
            "assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], cwd=ROOT, check=True, timeout=60)


# ---- two processes, one recording ------------------------------------------------------------

FSW_PROCESS = textwrap.dedent("""
    # The flight-software side of a linked run, in its own process: it gets the recording id
    # and its part path from the plant, as flight_sw/__main__.py would.
    import json, sys
    from flight_sw.recorder import FswRecorder
    from rt_sim.run.flight import fly_batch          # only to replay a flight's telemetry
    from rt_sim.scenario import load_scenario
    args = json.loads(sys.argv[1])
    rec = fly_batch(load_scenario("nominal"))
    keys = list(rec.fsw)
    ups = rec.predictive_updates
    with FswRecorder(**args) as r:
        for k, t in enumerate(rec.fsw_t_s):
            tlm = {key: float(rec.fsw[key][k]) for key in keys}
            r.add_step(k, float(t), tlm, [u for u in ups if u.t_a_s <= t + 1e-9])
""")


def test_two_processes_end_in_one_recording(tmp_path, flight):
    rec = flight("nominal")
    path = tmp_path / "linked.rrd"
    pr = PlantRecorder("linked-1", None, path, scenario=rec.scenario, mode="lockstep")
    import json
    fsw = subprocess.Popen([sys.executable, "-c", FSW_PROCESS, json.dumps(pr.fsw_recorder_args())],
                           cwd=ROOT)
    for k in range(rec.truth.shape[0]):
        pr.add_frame(k, float(rec.truth_t_s[k]), rec.truth[k], rec.nozzle_cmd[k],
                     {"lateness_us": 5.0, "compute_us": 40.0, "round_trip_us": 120.0,
                      "late": 0, "dropped": 0})
    assert fsw.wait(timeout=180) == 0
    out = pr.close(record=rec)
    assert out == path and not pr.fsw_part.exists()
    assert recording_ids(path) == [pr.recording_id]
    paths = entity_paths(path)
    assert {"/plant/aero/q", "/fsw/steering", "/fsw/predictive/q", "/link/timing",
            "/fsw/estimate/error_pct", "/plant/space/path"} <= paths
    assert not (view_entities(True) - paths)
    # compacted as merged: a few chunks per entity, not one per entity every FLUSH_ROWS frames
    # (about 3,400 for this flight), which a viewer would ingest one by one
    from rt_sim.record.files import chunk_count
    assert chunk_count(path) <= 3 * len(paths), chunk_count(path)
    _assert_matches_summary(path, rec.summary)
    d = read_scalars(path, "/fsw")
    t, thrust = d["/fsw/estimate/thrust"]
    assert np.allclose(thrust[:, 0], rec.fsw["thrust_est_lbf"], rtol=1e-12)
    assert d["/fsw/predictive/gamma"][1].shape[0] == len(rec.predictive_updates)
    ok, msg = verify_recording(path)
    assert ok, msg


def test_fsw_recorder_without_update_list_logs_applied_updates(tmp_path, flight):
    rec = flight("nominal")
    path = tmp_path / "fsw.rrd"
    with FswRecorder("rid-x", path, flush_rows=25) as r:
        for k, t in enumerate(rec.fsw_t_s):
            r.add_step(k, float(t), {key: float(v[k]) for key, v in rec.fsw.items()})
    d = read_scalars(path)
    applied = np.unique(rec.fsw["gamma_sim1_rad"][np.isfinite(rec.fsw["gamma_sim1_rad"])]).size
    assert d["/fsw/predictive/gamma"][1].shape[0] == applied
    assert d["/fsw/nav"][1].shape[0] == len(rec.fsw_t_s)       # nothing lost in the staggering
    assert {g.entity for g in FSW_GROUPS} <= set(d)


# ---- interrupted runs -------------------------------------------------------------------------

KILLED = textwrap.dedent("""
    import sys, time
    import numpy as np
    from links.messages import FRAME_S
    from rt_sim.plant.kernel import N_TRUTH
    from rt_sim.record.live import PlantRecorder
    pr = PlantRecorder("killed", "rid-killed", sys.argv[1], flush_rows=25)
    row = np.zeros(N_TRUTH)
    for k in range(100000):
        row[0] = k
        pr.add_frame(k, (k + 1) * FRAME_S, row, (0.0, 0.0), {})
        if k == 200:
            pr.flush()                # frames 0..200 written to the file: then we are killed
            print("flushed", flush=True)
        time.sleep(0.002)
""")


def test_killed_run_leaves_a_loadable_file(tmp_path):
    path = tmp_path / "killed.rrd"
    p = subprocess.Popen([sys.executable, "-c", KILLED, str(path)], cwd=ROOT,
                         stdout=subprocess.PIPE, text=True)
    try:
        assert p.stdout.readline().strip() == "flushed"      # an explicit flush, no sleep
    finally:
        os.kill(p.pid, signal.SIGKILL)
        p.wait(timeout=10)
        p.stdout.close()
    ok, msg = verify_recording(path, check_footers=False)
    assert ok, msg
    t, alt = read_scalars(path, "/plant/trajectory")["/plant/trajectory"]
    assert alt.shape[0] >= 201 and np.all(np.diff(alt[:, 0]) == 1.0)   # all it flushed
    assert alt[0, 0] == 0.0
    # a merge (what close() would have done) rewrites it with its footer
    merge_recordings([path], path)
    ok, msg = verify_recording(path)
    assert ok, msg
    assert recording_ids(path) == ["rid-killed"]


def test_cli_batch_fly_records_and_prints_the_path(tmp_path, capsys):
    from rt_sim.cli.main import main
    out = tmp_path / "cli.rrd"
    assert main(["fly", "nominal", "--mode", "batch", "--record", str(out), "--viewer", "none"]) == 0
    assert f"recording: {out}" in capsys.readouterr().out
    ok, msg = verify_recording(out)
    assert ok, msg


def test_default_record_path_is_timestamped_under_recordings():
    import datetime as dt

    from rt_sim.record.meta import default_record_path
    p = default_record_path("nominal", "predictive", dt.datetime(2026, 12, 12, 5, 30, 0))
    assert p == Path("recordings/20261212-053000-nominal-predictive.rrd")


def test_a_cut_short_fsw_part_still_merges(tmp_path):
    part = tmp_path / "x.fsw.rrd"
    with FswRecorder("rid-cut", part, flush_rows=25) as r:
        for k in range(500):
            r.add_step(k, k * FRAME_S, {"gamma_rad": 1.0, "phase": 1.0})
    size = part.stat().st_size
    with open(part, "r+b") as f:                # a killed FSW process: the tail never written
        f.truncate(size * 2 // 3)
    pr = PlantRecorder("cut", "rid-cut", tmp_path / "x.rrd", flush_rows=25)
    for k in range(100):
        pr.add_frame(k, (k + 1) * FRAME_S, np.zeros(plant.N_TRUTH), (0.0, 0.0), {})
    out = pr.close()                            # merges x.fsw.rrd, the default part
    assert recording_ids(out) == ["rid-cut"] and not part.exists()
    d = read_scalars(out)
    assert d["/plant/trajectory"][1].shape[0] == 100 and d["/fsw/nav"][1].shape[0] > 0
    ok, msg = verify_recording(out)
    assert ok, msg


def test_column_logger_sends_every_n_rows(tmp_path):
    import rerun as rr

    from links.rr_log import ColumnLogger
    rec = rr.RecordingStream("rtsim", recording_id="cl")
    rec.set_sinks(rr.FileSink(str(tmp_path / "cl.rrd")))
    log = ColumnLogger(rec, "/x/wide", ["a", "b"], flush_rows=7)
    for k in range(30):
        log.add(k * FRAME_S, (k, 2 * k))
    log.flush()
    rec.disconnect()
    t, v = read_scalars(tmp_path / "cl.rrd")["/x/wide"]
    assert v.shape == (30, 2) and np.array_equal(v[:, 1], 2 * np.arange(30))
    assert np.allclose(t, np.arange(30) * FRAME_S)


def test_the_live_stream_carries_only_its_entities_and_the_file_every_one(tmp_path, monkeypatch):
    """With a live set (RTSIM_LIVE, links/rr_log.py): a RowRecorder's groups outside it, and
    time-stamped sends to entities outside it, go to the file only; static data to both; the
    file keeps every frame of every group."""
    import rerun as rr

    from links import rr_log
    from links.rr_log import LIVE_EVERY, RowRecorder, group, send_rows
    monkeypatch.setattr(rr_log, "LIVE_ENTITIES", rr_log.live_set_of("/x/a"))
    tee = _tee_to_files(tmp_path)
    rows = RowRecorder(tee, (group("/x/a", ("a", 0)), group("/x/b", ("b", 1))), (0, 1),
                       flush_rows=7)
    for k in range(60):
        rows.add(k * 0.01, np.array([k, 2.0 * k]))
    rows.flush()
    send_rows(tee, "/x/c", np.array([3]), np.array([30_000_000]), np.array([[1.0]]))
    tee.log("/meta/note", rr.TextDocument("both"), static=True)
    tee.log("/x/d", rr.TextDocument("file only"), static=True)
    tee.flush()
    tee.disconnect()
    file, live = (read_scalars(tmp_path / f"{n}.rrd") for n in ("file", "live"))
    assert sorted(file) == ["/x/a", "/x/b", "/x/c"]
    assert np.array_equal(file["/x/b"][1][:, 0], 2.0 * np.arange(60))
    assert sorted(live) == ["/live/x"]                 # the live groups, merged: one chunk a send
    t_live, v_live = live["/live/x"]
    assert np.array_equal(v_live[:, 0], np.arange(0, 60, LIVE_EVERY))
    assert np.allclose(t_live, np.arange(0, 60, LIVE_EVERY) * 0.01)
    live_paths = entity_paths(tmp_path / "live.rrd")
    assert "/meta/note" in live_paths and "/x/d" not in live_paths
    assert {"/meta/note", "/x/d"} <= entity_paths(tmp_path / "file.rrd")


def test_the_live_entity_merges_the_chosen_groups_series():
    """links/rr_log.py live_entity: the chosen groups' series one after the other, under
    /live/<top level>, and visible() shows exactly one group's series."""
    from links.rr_log import live_entity
    from rt_sim.record.entities import PLANT_GROUPS
    chosen = {"/plant/gamma", "/plant/nozzle"}
    m = live_entity(PLANT_GROUPS, lambda e: e in chosen)
    assert m.entity == "/live/plant"
    assert m.group.series == ("gamma_deg", "gamma_elev_deg", "pitch_deg", "yaw_deg")
    assert m.visible({"/plant/nozzle"}) == [False, False, True, True]
    assert live_entity(PLANT_GROUPS, lambda e: False) is None


def test_the_live_layout_shows_what_the_live_stream_carries():
    """rt_sim/record/blueprint.py live_blueprint: its views are the full layout's views that
    hold a live entity (one per set of live entities in a tab), so every key entity is drawn
    in its first tab and no view is empty; RTSIM_LIVE=all gives the full layout."""
    from links.rr_log import LIVE_KEY, live_set_of
    from rt_sim.record.blueprint import build_blueprint, live_blueprint

    def views(bp):
        return [(tab.name, view.name) for tab in bp.root_container.contents
                for view in tab.contents]

    from rt_sim.record.blueprint import live_entities
    live = live_blueprint(True, lambda e: e in LIVE_KEY)
    merged = live_entities(lambda e: e in LIVE_KEY)
    assert {e for m in merged for e, _sl in m.parts} == LIVE_KEY
    tabs = live.root_container.contents
    assert [t.name for t in tabs] == ["Flight", "Run"]        # nothing shown twice
    drawn = {str(e) for v in tabs[0].contents for e in v.contents}
    assert drawn == {m.entity for m in merged}
    assert len(tabs[0].contents) < len(build_blueprint(True).root_container.contents[0].contents)
    assert live_set_of("all") is None and live_set_of(None) == LIVE_KEY
    assert live_set_of(" /a, /b ") == {"/a", "/b"}
    assert views(live_blueprint(True, None)) == views(build_blueprint(True))     # RTSIM_LIVE=all


@pytest.mark.parametrize("live_blocks", [1, 3])
def test_the_live_stream_gets_every_fifth_frame_and_the_file_every_frame(tmp_path, live_blocks,
                                                                         monkeypatch):
    """A TeeStream (links/rr_log.py): the per-frame rows of a RowRecorder go whole to the file
    stream and, for frames k % LIVE_EVERY == 0 only, to the live one (here a file too, to be
    read back), every LIVE_BLOCKS blocks and at the flush; everything else (a log call) to
    both."""
    import rerun as rr

    from links import rr_log
    from links.rr_log import LIVE_EVERY, RowRecorder, group
    monkeypatch.setattr(rr_log, "LIVE_BLOCKS", live_blocks)
    monkeypatch.setattr(rr_log, "LIVE_ENTITIES", None)         # RTSIM_LIVE=all
    tee = _tee_to_files(tmp_path)
    rows = RowRecorder(tee, (group("/x/wide", ("a", 0), ("b", 1)),), (0, 1), flush_rows=7)
    for k in range(100):
        rows.add(k * FRAME_S, np.array([k, 2.0 * k]))
    rows.flush()
    tee.log("/x/note", rr.TextDocument("both"), static=True)
    tee.flush()
    tee.disconnect()
    t_file, v_file = read_scalars(tmp_path / "file.rrd")["/x/wide"]
    t_live, v_live = read_scalars(tmp_path / "live.rrd")["/x/wide"]
    assert np.array_equal(v_file[:, 0], np.arange(100))
    assert np.array_equal(v_live[:, 0], np.arange(0, 100, LIVE_EVERY))
    assert np.allclose(t_live, np.arange(0, 100, LIVE_EVERY) * FRAME_S)
    for name in ("file", "live"):
        assert "/x/note" in entity_paths(tmp_path / f"{name}.rrd")
