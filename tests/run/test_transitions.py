"""The alpha loop's phase changes (issue 14, fsw.transitions): the thesis's steps saturate the
nozzle command and set off the limit cycle the describing-function analysis predicts (the
rate-limited nozzle running stop to stop at ~10 rad/s); the bumpless ones set off none."""
import math

import numpy as np
import pytest

from flight_sw import stability as st
from flight_sw.alpha_command import FADE_S, T_GO_ZERO_S, AlphaCommand
from flight_sw.vehicle_estimate import estimate_vehicle
from rt_sim.plant import kernel as plant

STOP_RAD = math.radians(6.0)


def _cycle_rps(t, x):
    """The frequency of an oscillation from its zero crossings."""
    s = np.signbit(x)
    cross = np.nonzero(s[1:] != s[:-1])[0]
    assert len(cross) >= 6, "no oscillation"
    return math.pi / float(np.mean(np.diff(t[cross])))


def test_the_thesis_transition_sets_off_the_predicted_limit_cycle(flight):
    thesis = flight("crosswind", "fsw.transitions=thesis")
    t = thesis.truth_t_s
    sel = (t > 13.0) & (t < 19.0)
    yaw = thesis.truth[sel, plant.T_NOZ_Y]
    assert yaw.max() > 0.99 * STOP_RAD and yaw.min() < -0.99 * STOP_RAD    # stop to stop
    _lm, m = st.closest_to_a_limit_cycle(st.limited_margins())
    assert m.pm_deg < 10.0
    assert _cycle_rps(t[sel], yaw) == pytest.approx(m.w_gc, rel=0.15)     # measured ~10.1
    assert thesis.summary["nozzle_at_limit_frames"] > 300
    assert flight("crosswind").summary["nozzle_at_limit_frames"] == 0     # bumpless: none


def test_the_terminal_step_sets_it_off_too_and_the_fade_does_not(flight):
    """The 10 % gradient with its thrust ratio held (fsw.thrust_trend=adaptive) flies its last
    seconds at a large alpha command: stepped to 0 at 3 s to go it sets the pitch nozzle
    cycling; faded over FADE_S it does not."""
    thesis = flight("gradient10", "fsw.transitions=thesis", "fsw.thrust_trend=adaptive")
    t = thesis.truth_t_s
    tb = thesis.summary["t_burnout_s"]
    late = (t > tb - T_GO_ZERO_S - 1.5) & (t < tb - 1.0)
    pitch = thesis.truth[late, plant.T_NOZ_P]
    assert pitch.max() > 0.99 * STOP_RAD and pitch.min() < -0.99 * STOP_RAD
    assert thesis.summary["nozzle_at_limit_frames"] > 100
    assert flight("gradient10", "fsw.thrust_trend=adaptive").summary[
        "nozzle_at_limit_frames"] == 0
    assert flight("gradient10").summary["nozzle_at_limit_frames"] == 0


def test_the_alpha_command_fades_into_the_terminal_phase():
    veh = estimate_vehicle(600.0, 101_000.0, 2500.0, 30_000.0)

    def command(fade_s, t_go_s):
        ac = AlphaCommand(fade_s=fade_s, t_start_s=0.0)
        return ac.step(20.0, math.radians(60.5), math.radians(60.0), veh, 2500.0, t_go_s, False)
    full = command(0.0, T_GO_ZERO_S + 0.5)
    assert full != 0.0
    assert command(FADE_S, T_GO_ZERO_S + 0.5 * FADE_S) == pytest.approx(0.5 * full)
    assert command(FADE_S, T_GO_ZERO_S + FADE_S + 0.1) == pytest.approx(full)
    assert command(0.0, T_GO_ZERO_S - 0.01) == command(FADE_S, T_GO_ZERO_S - 0.01) == 0.0
