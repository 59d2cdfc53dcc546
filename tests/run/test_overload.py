"""A flight whose load passes the structure's design limit is not ``ok``: outcome
``overload``, exit 7, in every mode.

A launch at 20 deg (20 deg above the horizon, downrange) is in the schema's range and stays
above the ground, and the steering cannot bring it to Q_desired: its q-alpha passes 12,000
deg psf at 9.5 s and peaks near 69,000. Before, that flight was ``ok``, exit 0, with a Q_err
of -1,150 psf."""
from __future__ import annotations

import numpy as np

from rt_sim.outcome import exit_status
from rt_sim.plant import kernel as P
from rt_sim.plant.vehicle import QALPHA_DESIGN_LIMIT_DEG_PSF
from rt_sim.record.summary_text import format_summary

from conftest import fly_cli

OVERLOADED = ("launch.angle_deg=20",)


def test_the_first_frame_past_the_limit_is_the_overload(flight):
    rec = flight("nominal", *OVERLOADED)
    s = rec.summary
    qa = rec.truth[:, P.T_QALPHA]
    first = int(np.argmax(qa > QALPHA_DESIGN_LIMIT_DEG_PSF))
    limit = QALPHA_DESIGN_LIMIT_DEG_PSF
    assert qa[first] > limit and (qa[:first] <= limit).all()
    assert s.t_overload_s == rec.truth_t_s[first] < s.t_burnout_s
    assert s.max_qalpha_deg_psf > limit
    assert s.outcome == "overload" and exit_status(s.outcome) == 7
    assert "t_impact_s" not in s and "fault" not in s       # it flew on to burnout
    text = format_summary(s)
    assert f"OVERLOAD at {s.t_overload_s:.2f} s" in text and "(exit 7)" in text


def test_a_flight_within_the_limit_is_ok(flight):
    s = flight("nominal").summary
    assert s.max_qalpha_deg_psf < QALPHA_DESIGN_LIMIT_DEG_PSF
    assert "t_overload_s" not in s and s.outcome == "ok"


def test_a_flight_stopped_before_burnout_is_judged_on_what_it_flew(flight):
    s = flight("nominal", *OVERLOADED, "run.stop_s=9").summary
    assert "t_overload_s" not in s and s.outcome == "ok"
    s = flight("nominal", *OVERLOADED, "run.stop_s=10").summary
    assert s.outcome == "overload" and 9.0 < s.t_overload_s <= 10.0


def test_lockstep_exits_7_with_the_batch_flights_overload(tmp_path, flight):
    proc, s = fly_cli(tmp_path, "lockstep", [*OVERLOADED, "run.stop_s=10"])
    assert proc.returncode == 7, proc.stdout[-1500:] + proc.stderr
    assert s["outcome"] == "overload" and s["fsw_exit_status"] == 0
    assert s["t_overload_s"] == flight("nominal", *OVERLOADED).summary.t_overload_s
    assert "OVERLOAD at" in proc.stdout
