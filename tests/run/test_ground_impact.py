"""A flight into the ground ends there, in every mode, and is never ``ok``.

A launch at 170 deg (10 deg above the horizon, uprange) is in the schema's range, and the
targeted kick has no row for it: the vehicle comes down 5.7 s after launch. Before, the plant
flew on underground to burnout (-4,419 ft at burnout) and the flight was ``ok``, exit 0."""
from __future__ import annotations

import numpy as np
import pytest

from links.messages import FRAME_S
from rt_sim.plant import kernel as P
from rt_sim.run.flight import fly_batch, fly_batch_stepwise
from rt_sim.outcome import exit_status
from rt_sim.record.summary_text import format_summary
from rt_sim.scenario import load_scenario
from rt_sim.studies.montecarlo import failure_reason
from rt_sim.studies.montecarlo_records import RunRecord, deterministic_summary

from conftest import fly_cli

INTO_THE_GROUND = ["launch.angle_deg=170"]


@pytest.fixture(scope="module")
def crash():
    return fly_batch(load_scenario("nominal", INTO_THE_GROUND))


def test_the_flight_ends_with_the_first_frame_below_ground(crash):
    alt = crash.truth[:, P.T_ALT]
    n = crash.summary.frames
    assert 100 < n < 4320 and len(alt) == n
    assert alt[-1] < 0.0 and (alt[:-1] >= 0.0).all()
    s = crash.summary
    assert s.t_impact_s == pytest.approx(n * FRAME_S) == crash.truth_t_s[-1]
    assert s.downrange_impact_ft == crash.truth[-1, P.T_DOWNRANGE]
    assert s.outcome == "impact" and exit_status(s.outcome) == 6
    assert "q_err_psf" not in s and "fault" not in s        # no burnout numbers from below
    assert "GROUND IMPACT at" in format_summary(s)


def test_a_flight_that_stays_up_has_no_impact():
    s = fly_batch(load_scenario("nominal", ["run.stop_s=3"])).summary
    assert "t_impact_s" not in s and s.outcome == "ok"


def test_the_fused_loop_stops_where_the_frame_loop_does(crash):
    """Both batch paths end at the same frame, bit for bit (the fused kernel has its own
    check; without it, it flies on underground)."""
    step = fly_batch_stepwise(load_scenario("nominal", INTO_THE_GROUND))
    assert step.summary.frames == crash.summary.frames
    assert np.array_equal(step.truth, crash.truth)
    assert step.summary.t_impact_s == crash.summary.t_impact_s


def test_a_monte_carlo_run_into_the_ground_is_a_failure(crash):
    rec = RunRecord(0, 0, summary=deterministic_summary(crash.summary))
    assert failure_reason(rec) == f"ground impact at {crash.summary.t_impact_s:.2f} s"


def test_lockstep_ends_at_impact_and_exits_6(tmp_path, crash):
    """The linked path: the plant ends the run at impact (END_OF_RUN, ground impact), the
    flight software exits 0, and ``rtsim fly`` exits 6 with the batch flight's frames."""
    proc, s = fly_cli(tmp_path, "lockstep", INTO_THE_GROUND)
    assert proc.returncode == 6, proc.stdout[-1500:] + proc.stderr
    assert s["outcome"] == "impact" and s["fsw_exit_status"] == 0 and "fault" not in s
    assert s["frames"] == crash.summary.frames
    assert s["t_impact_s"] == crash.summary.t_impact_s
    assert "plant lost" not in proc.stderr
