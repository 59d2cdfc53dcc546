"""``rtsim export`` (issue 33): a recording's signals as CSV and Parquet, equal to the
FlightRecord's columns; the same vocabulary from the Python side; a killed run exports what
it holds and says so; bad input is one line, exit 2, nothing written."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pyarrow.csv as pcsv
import pyarrow.parquet as pq
import pytest

from flight_sw.recorder import FSW_GROUPS
from links.rr_log import RAD2DEG
from rt_sim.cli.main import main
from rt_sim.plant import kernel as plant
from rt_sim.record.batch import record_flight
from rt_sim.record.entities import PLANT_GROUPS
from rt_sim.record.table import (column_name, flight_table, read_csv, recording_table,
                                 write_table)

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = ROOT / "recordings" / "golden" / "nominal-predictive" / "run.rrd"


@pytest.fixture(scope="module")
def nominal(tmp_path_factory, flight):
    rec = flight("nominal")
    d = tmp_path_factory.mktemp("export")
    return rec, record_flight(rec, d / "nominal.rrd", run_id="export-1")


def _exported(path: Path, capsys, *extra) -> Path:
    assert main(["export", str(path), *extra]) == 0
    out = capsys.readouterr().out
    assert "exported" in out
    return Path(out.strip().rsplit(" to ", 1)[1])


def _col(table, name) -> np.ndarray:
    return table.column(name).to_numpy(zero_copy_only=False).astype(np.float64)


def test_csv_and_parquet_give_every_signal_at_every_frame(nominal, capsys, tmp_path):
    rec, rrd = nominal
    csv = _exported(rrd, capsys, "--out", str(tmp_path / "n.csv"))
    par = _exported(rrd, capsys, "--to", "parquet", "--out", str(tmp_path / "n.parquet"))
    want = flight_table(rec)
    n = rec.truth.shape[0]
    assert want.t_ns.size == n + 1                 # t_0 (telemetry) .. t_n (truth)
    for got in (read_csv(csv), pq.read_table(par)):
        assert got.column_names == ["frame", "sim_time_s", *want.columns]
        assert got.num_rows == n + 1
        assert np.array_equal(got.column("frame").to_numpy(), np.arange(n + 1))
        for name, vals in want.columns.items():
            assert np.array_equal(_col(got, name), vals, equal_nan=True), name
        # and against the FlightRecord's own arrays: truth at t_{k+1}, telemetry at t_k
        assert np.array_equal(_col(got, "plant/trajectory/alt_ft")[1:], rec.truth[:, plant.T_ALT])
        assert np.array_equal(_col(got, "plant/aero/qalpha/qalpha_deg_psf")[1:],
                              rec.truth[:, plant.T_QALPHA])
        assert np.array_equal(_col(got, "fsw/estimate/thrust/thrust_est_lbf")[:-1],
                              rec.fsw["thrust_est_lbf"])
        assert np.array_equal(_col(got, "fsw/alpha/alpha_cmd_deg")[:-1],
                              rec.fsw["alpha_cmd_rad"] * RAD2DEG, equal_nan=True)
    # a plain pyarrow reader needs only the count the first line gives
    first = csv.read_text().splitlines()[0]
    skip = int(first.split()[3])
    plain = pcsv.read_csv(csv, read_options=pcsv.ReadOptions(skip_rows=skip))
    assert plain.num_rows == n + 1


def test_the_metadata_is_the_runs(nominal, capsys, tmp_path):
    rec, rrd = nominal
    par = _exported(rrd, capsys, "--out", str(tmp_path / "m.parquet"))
    meta = {k.decode(): v.decode() for k, v in pq.read_schema(par).metadata.items()}
    assert meta["rtsim.scenario_toml"] == rec.scenario.to_toml()
    assert "nsteer = 25" in meta["rtsim.fsw_params"]
    assert meta["rtsim.run_id"] == "export-1" and meta["rtsim.complete"] == "true"
    assert meta["rtsim.scenario"] == "nominal" and meta["rtsim.steering"] == "predictive"
    assert len(meta["rtsim.git_commit"].split()[0]) in (40, len("unknown"))
    field = pq.read_schema(par).field("plant/aero/qalpha/qalpha_deg_psf")
    assert field.metadata[b"unit"] == b"deg psf" and field.metadata[b"entity"] == b"/plant/aero/qalpha"
    csv = _exported(rrd, capsys, "--out", str(tmp_path / "m.csv"))
    head = [ln for ln in csv.read_text().splitlines() if ln.startswith("#")]
    assert "# run_id: export-1" in head and f"# git_commit: {meta['rtsim.git_commit']}" in head
    assert "#   nsteer = 25" in head and '#   name = "nominal"' in head
    assert any(ln.startswith("# units:") and "plant/trajectory/alt_ft [ft]" in ln for ln in head)


def test_one_vocabulary_from_the_python_side(nominal):
    """A FlightRecord's table and its recording's read back: the same columns, the same
    values; every truth column and every telemetry group has its column."""
    rec, rrd = nominal
    a, b = flight_table(rec), recording_table(rrd)
    assert list(a.columns) == list(b.columns)
    assert np.array_equal(a.t_ns, b.t_ns)
    for name in a.columns:
        assert np.array_equal(a.columns[name], b.columns[name], equal_nan=True), name
    names = set(a.columns)
    for g in (*PLANT_GROUPS, *FSW_GROUPS):
        assert {column_name(g.entity, s) for s in g.series} <= names, g.entity


def test_entities_selects_a_subtree(nominal, capsys, tmp_path):
    _rec, rrd = nominal
    csv = _exported(rrd, capsys, "--entities", "plant/aero", "--out", str(tmp_path / "a.csv"))
    cols = read_csv(csv).column_names
    assert cols[:2] == ["frame", "sim_time_s"] and cols[2:]
    assert all(c.startswith("plant/aero/") for c in cols[2:])


# ---- a killed run ---------------------------------------------------------------------------

KILLED = textwrap.dedent("""
    import sys, time
    import numpy as np
    from flight_sw.recorder import FswRecorder
    from rt_sim.plant import kernel as plant
    from rt_sim.record.live import PlantRecorder
    pr = PlantRecorder("killed", "rid-killed", sys.argv[1], flush_rows=25)
    fr = FswRecorder(**pr.fsw_recorder_args(), flush_rows=25)
    row = np.zeros(plant.N_TRUTH)
    for k in range(100000):
        row[plant.T_ALT] = k
        pr.add_frame(k, (k + 1) * 0.01, row, (0.0, 0.0), {})
        fr.add_step(k, k * 0.01, {"gamma_rad": 0.5, "phase": 1.0})
        if k == 150:
            pr.flush()
            fr.flush()                # frames 0..150 in both files: then both are killed
            print("flushed", flush=True)
        time.sleep(0.002)
""")


def test_a_killed_runs_parts_export_what_they_hold_and_say_so(tmp_path, capsys):
    path = tmp_path / "killed.rrd"
    p = subprocess.Popen([sys.executable, "-c", KILLED, str(path)], cwd=ROOT,
                         stdout=subprocess.PIPE, text=True)
    try:
        assert p.stdout.readline().strip() == "flushed"
    finally:
        os.kill(p.pid, signal.SIGKILL)
        p.wait(timeout=10)
        p.stdout.close()
    assert (tmp_path / "killed.fsw.rrd").is_file()       # never merged
    assert main(["export", str(path)]) == 0
    cap = capsys.readouterr()
    assert "partial recording" in cap.err and "killed.fsw.rrd" in cap.err
    assert "no footer" in cap.err
    t = read_csv(tmp_path / "killed.csv")
    alt = _col(t, "plant/trajectory/alt_ft")
    alt = alt[np.isfinite(alt)]
    assert alt.size >= 151 and np.array_equal(alt[:151], np.arange(151.0))
    gamma = _col(t, "fsw/nav/gamma_deg")
    assert np.isfinite(gamma).sum() >= 151
    assert gamma[np.isfinite(gamma)][0] == pytest.approx(np.degrees(0.5))
    meta = [ln for ln in (tmp_path / "killed.csv").read_text().splitlines()[:8]]
    assert "# complete: false" in meta


# ---- bad input --------------------------------------------------------------------------------

def _one_line_error(argv, capsys) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    return err


def test_bad_recordings_are_one_line_and_nothing_is_written(nominal, tmp_path, capsys):
    _rec, rrd = nominal
    data = rrd.read_bytes()
    (tmp_path / "cut.rrd").write_bytes(data[: len(data) // 3])
    (tmp_path / "text.rrd").write_bytes(b'{"not": "a recording"}')
    (tmp_path / "empty.rrd").write_bytes(b"")
    before = sorted(os.listdir(tmp_path))
    cases = (("nope.rrd", "not found"), ("cut.rrd", "truncated"),
             ("text.rrd", "not a Rerun recording"), ("empty.rrd", "empty"))
    for name, words in cases:
        for fmt in ("csv", "parquet"):
            err = _one_line_error(["export", str(tmp_path / name), "--to", fmt], capsys)
            assert words in err and name in err, err
        # rtsim view refuses them the same way, before any viewer starts
        err = _one_line_error(["view", str(tmp_path / name), "--web"], capsys)
        assert words in err and name in err, err
    # a recording of another program (a golden's, app rtsim-golden)
    err = _one_line_error(["export", str(GOLDEN), "--out", str(tmp_path / "g.csv")], capsys)
    assert "rtsim-golden" in err
    err = _one_line_error(["export", str(rrd), "--out", str(tmp_path / "no" / "x.csv")], capsys)
    assert "does not exist" in err
    err = _one_line_error(["export", str(rrd), "--entities", "/nothing/here",
                           "--out", str(tmp_path / "x.csv")], capsys)
    assert "no scalar signal under /nothing/here" in err
    assert sorted(os.listdir(tmp_path)) == before


def test_a_failed_write_leaves_nothing_behind(nominal, tmp_path, monkeypatch):
    _rec, rrd = nominal
    table = recording_table(rrd)
    out = tmp_path / "x.parquet"
    out.write_bytes(b"the previous export")

    def broken(tab, where, **kw):
        Path(where).write_bytes(b"half")
        raise OSError("disk full")
    monkeypatch.setattr(pq, "write_table", broken)
    with pytest.raises(OSError):
        write_table(table, out, "parquet")
    assert out.read_bytes() == b"the previous export"
    assert sorted(os.listdir(tmp_path)) == ["x.parquet"]


def test_salvage_exports_what_precedes_the_cut(nominal, tmp_path, capsys):
    """A file cut inside a message: refused, naming --salvage; with it, the whole messages
    before the cut, each signal in it equal to the flight's, and the cut said."""
    rec, rrd = nominal
    data = rrd.read_bytes()
    cut = tmp_path / "cut.rrd"
    cut.write_bytes(data[: len(data) * 2 // 3])
    err = _one_line_error(["export", str(cut)], capsys)
    assert "truncated" in err and "--salvage" in err
    assert not (tmp_path / "cut.csv").exists()
    assert main(["export", str(cut), "--salvage"]) == 0
    assert "cut short" in capsys.readouterr().err
    got = read_csv(tmp_path / "cut.csv")
    want = flight_table(rec)
    names = got.column_names[2:]
    assert 10 <= len(names) < len(want.columns)              # some signals, not all
    t_ns = np.round(got.column("sim_time_s").to_numpy() * 1e9).astype(np.int64)
    at = np.searchsorted(want.t_ns, t_ns)
    assert np.array_equal(want.t_ns[at], t_ns)
    for name in names:
        assert np.array_equal(_col(got, name), want.columns[name][at], equal_nan=True), name
