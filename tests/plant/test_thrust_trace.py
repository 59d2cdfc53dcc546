"""Your motor's trace (issue 33): a CSV of time and vacuum thrust as the truth profile; the
nominal profile written as a trace flies bit-identical to ``nominal``; a bad trace is one
line naming the file and row, exit 2, nothing written."""
from __future__ import annotations

import json

import numpy as np
import pytest

from rt_sim.cli.main import main
from rt_sim.plant.thrust import (M0_SLUG, MF_SLUG, nominal_profile, sawtooth_profile,
                                 thrust_mass_at)
from rt_sim.plant.thrust_trace import (PROPELLANT_TOL, TraceError, trace_profile, write_trace)
from rt_sim.run.flight import fly_batch
from rt_sim.scenario import load_scenario


def _trace_sets(path) -> list[str]:
    return ["propulsion.profile=trace", f"propulsion.trace_file={path}"]


def test_the_nominal_profile_as_a_trace_flies_bit_identical(tmp_path, flight):
    path = write_trace(tmp_path / "nominal.csv", nominal_profile(), "Fig. 2-2, written out")
    nominal = flight("nominal")
    traced = fly_batch(load_scenario("nominal", _trace_sets(path)))
    assert np.array_equal(traced.model.thrust_tab, nominal.model.thrust_tab)
    assert np.array_equal(traced.truth, nominal.truth)
    assert np.array_equal(traced.nozzle_cmd, nominal.nozzle_cmd)
    assert set(traced.fsw) == set(nominal.fsw)
    for key, vals in nominal.fsw.items():
        assert np.array_equal(traced.fsw[key], vals, equal_nan=True), key
    for key in ("q_burnout_psf", "q_err_psf", "max_qalpha_deg_psf", "t_burnout_s"):
        assert traced.summary[key] == nominal.summary[key], key


def test_a_dense_trace_is_the_same_motor(tmp_path):
    """The sawtooth resampled every 0.05 s on its own segments (thrust linear between rows):
    the plant's thrust and mass at any time are the sawtooth's, to rounding."""
    saw = sawtooth_profile()
    t = np.unique(np.concatenate([saw[:, 0], np.arange(0.0, saw[-1, 0], 0.05)]))
    dense = np.column_stack([t, np.interp(t, saw[:, 0], saw[:, 1]), np.zeros_like(t)])
    tab = trace_profile(write_trace(tmp_path / "dense.csv", dense))
    assert tab.shape[0] == t.size
    for ts in np.linspace(0.0, saw[-1, 0] + 1.0, 997):
        f_a, m_a = thrust_mass_at(tab, ts)
        f_b, m_b = thrust_mass_at(saw, ts)
        assert f_a == pytest.approx(f_b, rel=1e-12, abs=1e-6)
        assert m_a == pytest.approx(m_b, rel=1e-9)
    assert tab[-1, 2] == pytest.approx(MF_SLUG, rel=1e-9)


def _write(tmp_path, rows, header="t_s,thrust_vac_lbf", name="motor.csv"):
    p = tmp_path / name
    p.write_text("# a test motor\n" + header + "\n" + "\n".join(rows) + "\n")
    return p


def _nominal_rows(scale=1.0):
    return [f"{float(t)!r},{float(f) * scale!r}" for t, f in nominal_profile()[:, :2]]


# (rows, header, words in the error, the file line it names); line 1 is the comment, 2 the
# header, 3 the first row
BAD = {
    "not monotonic": (["0.0,0.0", "1.0,101020.26", "0.5,101020.26", "43.2,0.0"], None,
                      "not after the previous row's", 5),
    "negative": (["0.0,0.0", "1.0,-5.0", "43.2,0.0"], None, "negative", 4),
    "not a number": (["0.0,0.0", "1.0,lots", "43.2,0.0"], None, "expected two numbers", 4),
    "late start": (["0.5,0.0", "43.2,0.0"], None, "starts at ignition", 3),
    "other units": (["0.0,0.0", "43.2,0.0"], "time_ms,thrust_N", "header must be", 2),
    "too much propellant": (_nominal_rows(1.05), None, "burnt more than the vehicle holds", 5),
    "too little propellant": (_nominal_rows(0.95), None, "ends with propellant left", 6),
}


@pytest.mark.parametrize("case", BAD)
def test_a_bad_trace_is_one_line_naming_file_and_row(case, tmp_path, capsys):
    rows, header, words, line = BAD[case]
    path = _write(tmp_path, rows, header or "t_s,thrust_vac_lbf")
    summary = tmp_path / "summary.json"
    for argv in (["fly", "nominal", "--mode", "batch", "--no-record", "--summary", str(summary),
                  *sum((["--set", s] for s in _trace_sets(path)), [])],
                 ["show", "nominal", *sum((["--set", s] for s in _trace_sets(path)), [])]):
        assert main(argv) == 2
        cap = capsys.readouterr()
        err = cap.err.strip()
        assert len(err.splitlines()) == 1 and "Traceback" not in err, err
        assert f"{path}:{line}:" in err and words in err, err
        assert cap.out == ""
    assert not summary.exists()


def test_the_propellant_check_has_its_tolerance(tmp_path):
    """Within PROPELLANT_TOL of the vehicle's load: flown, its burnout mass its own."""
    scale = 1.0 + PROPELLANT_TOL / 2
    tab = trace_profile(_write(tmp_path, _nominal_rows(scale)))
    burnt = M0_SLUG - tab[-1, 2]
    assert burnt == pytest.approx((M0_SLUG - MF_SLUG) * scale, rel=1e-12)
    with pytest.raises(TraceError):
        trace_profile(_write(tmp_path, _nominal_rows(1.0 + 2 * PROPELLANT_TOL), name="b.csv"))


def test_missing_file_and_misplaced_key(tmp_path, capsys):
    assert main(["show", "nominal", *sum((["--set", s] for s in
                                          _trace_sets(tmp_path / "none.csv")), [])]) == 2
    assert "none.csv: not found" in capsys.readouterr().err
    assert main(["show", "nominal", "--set", "propulsion.profile=trace"]) == 2
    assert "propulsion.trace_file: needed with" in capsys.readouterr().err
    assert main(["show", "nominal", "--set", f"propulsion.trace_file={tmp_path}/x.csv"]) == 2
    assert 'unless propulsion.profile = "trace"' in capsys.readouterr().err


def test_keys_lists_the_trace(capsys):
    assert main(["keys", "propulsion"]) == 0
    out = capsys.readouterr().out
    assert "propulsion.trace_file" in out and "|trace" in out
    assert '[applies when propulsion.profile = "trace"]' in out


def test_the_trace_goes_into_the_recorded_scenario(tmp_path, capsys):
    path = write_trace(tmp_path / "nominal.csv", nominal_profile())
    out = tmp_path / "s.json"
    assert main(["fly", "nominal", "--mode", "batch", "--no-record", "--summary", str(out),
                 *sum((["--set", s] for s in _trace_sets(path)), [])]) == 0
    assert json.loads(out.read_text())["outcome"] == "ok"
    assert main(["show", "nominal", *sum((["--set", s] for s in _trace_sets(path)), [])]) == 0
    assert f'trace_file = "{path}"' in capsys.readouterr().out
