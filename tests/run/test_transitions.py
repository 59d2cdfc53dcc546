"""The alpha loop's phase changes (issue 14, fsw.transitions): the thesis's steps saturate the
nozzle command and bring the loop near the limit cycle the describing-function analysis
predicts (the rate-limited nozzle running stop to stop at ~10 rad/s); the terminal step on
the 10 % gradient sets it off with the command sent as the controller gives it
(fsw.nozzle_shaping = "none"). The bumpless ones set off none, and the phase-compensated
command (the default) stops it."""
import math

import numpy as np
import pytest

from flight_sw import stability as st
from flight_sw.alpha_command import FADE_S, T_GO_ZERO_S, AlphaCommand
from flight_sw.vehicle_estimate import estimate_vehicle
from rt_sim.plant import kernel as plant

STOP_RAD = math.radians(6.0)
TERMINAL_STEP = ("fsw.transitions=thesis", "fsw.thrust_trend=adaptive")   # on gradient10


def _stop_to_stop(x) -> bool:
    return bool(x.max() > 0.99 * STOP_RAD and x.min() < -0.99 * STOP_RAD)


def _terminal_pitch(rec):
    """The pitch nozzle from 1.5 s before the terminal phase to 1 s before burnout."""
    t, tb = rec.truth_t_s, rec.summary["t_burnout_s"]
    return rec.truth[(t > tb - T_GO_ZERO_S - 1.5) & (t < tb - 1.0), plant.T_NOZ_P]


def test_the_cross_wind_s_step_stays_short_of_the_predicted_limit_cycle(flight):
    """The describing function puts the saturated loop 1.5 deg of phase from harmonic balance
    at ~10 rad/s (flight_sw/stability.py). With the IMU's reading moved to the CG by the
    lever arm's end-of-frame angular acceleration, the estimate's extra phase closed it: the
    thesis's step at 12 s in the cross wind set the yaw nozzle running stop to stop for 690
    frames. With the frame's mean (flight_sw/alpha_estimator.py) it stays short of it: 68
    frames, the nozzle within half its stop from 13 s (docs/gnc.md, "The alpha estimate at
    the accelerometer's speed")."""
    thesis = flight("crosswind", "fsw.transitions=thesis", "fsw.nozzle_shaping=none")
    t = thesis.truth_t_s
    yaw = thesis.truth[(t > 13.0) & (t < 19.0), plant.T_NOZ_Y]
    assert np.abs(yaw).max() < 0.5 * STOP_RAD
    _lm, m = st.closest_to_a_limit_cycle(st.limited_margins())
    assert 0.0 < m.pm_deg < 10.0
    assert 0 < thesis.summary["nozzle_at_limit_frames"] < 150
    assert flight("crosswind").summary["nozzle_at_limit_frames"] == 0     # bumpless: none


def test_the_terminal_step_sets_it_off_and_the_fade_does_not(flight):
    """The 10 % gradient with its thrust ratio held (fsw.thrust_trend=adaptive) flies its last
    seconds at a large alpha command: stepped to 0 at 3 s to go it sets the pitch nozzle
    cycling; faded over FADE_S it does not."""
    thesis = flight("gradient10", *TERMINAL_STEP, "fsw.nozzle_shaping=none")
    assert _stop_to_stop(_terminal_pitch(thesis))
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


def test_the_compensated_command_stops_the_limit_cycle(flight):
    """fsw.nozzle_shaping = "compensated" (flight_sw/control.py shaped_command): the thesis's
    terminal step on the 10 % gradient with its thrust ratio held runs the pitch nozzle stop
    to stop with the command as the controller gives it (242 frames at a limit); compensated,
    it does not (29), at about the same Q_err."""
    shaped = flight("gradient10", *TERMINAL_STEP, "fsw.nozzle_shaping=compensated")
    plain = flight("gradient10", *TERMINAL_STEP, "fsw.nozzle_shaping=none")
    assert plain.summary["nozzle_at_limit_frames"] > 150
    assert shaped.summary["nozzle_at_limit_frames"] < 0.25 * plain.summary["nozzle_at_limit_frames"]
    assert not _stop_to_stop(_terminal_pitch(shaped))
    assert abs(shaped.summary["q_err_psf"] - plain.summary["q_err_psf"]) < 2.0


def _shaped(raws, start=0.0):
    """(sent, shaped) for a sequence of controller outputs on the pitch axis: the command
    shaped_command sends, and the rate-limited value it leads (state.NOZ_SENT)."""
    from flight_sw import state as S
    from flight_sw.control import SHAPING_COMPENSATED, sent_command
    fs = S.new_state()
    fs[S.NOZ_SHAPING] = SHAPING_COMPENSATED
    fs[S.NOZ_SENT] = fs[S.NOZ_RAW] = start
    sent, shaped = [], []
    for r in raws:
        sent.append(sent_command(fs, r, 0.0, 0.01)[0])
        shaped.append(float(fs[S.NOZ_SENT]))
    return sent, shaped


def test_the_shaped_command_within_the_rate_is_the_output_at_the_stop():
    from flight_sw.control import NOZZLE_LIMIT_RAD
    raws = [math.radians(d) for d in (0.1, 0.3, 0.2, -0.1)]
    assert _shaped(raws)[0] == raws                            # exactly: no shaping
    assert _shaped([math.radians(7.0)], math.radians(5.9))[0] == [NOZZLE_LIMIT_RAD]


def test_the_shaped_command_keeps_the_rate_and_turns_back_with_the_output():
    from flight_sw.control import NOZZLE_LIMIT_RAD as L, NOZZLE_RATE_LIMIT_RPS, RAMP_LEAD_S
    step = NOZZLE_RATE_LIMIT_RPS * 0.01
    up = math.radians(4.0)
    sent, shaped = _shaped([up, up, up])
    assert shaped == pytest.approx([step, 2 * step, 3 * step])  # at the rate, toward the output
    # ... sent ahead of the actuator's lag behind a ramp
    assert sent == pytest.approx([x + RAMP_LEAD_S / 0.01 * step for x in shaped])
    # the output turns back while the command is still below it: a plain limiter would run on
    # up toward it; the command turns down at once, at the rate (its move seen through the
    # soft stop, less a tenth of the gap, is more than the rate)
    down = up - math.radians(1.5)
    assert L * (math.tanh(down / L) - math.tanh(up / L)) + 0.1 * (down - 3 * step) < -step
    assert _shaped([up, up, up, down])[1][3] == pytest.approx(2 * step)
    # a small turn back is less than the tenth of the gap the command closes: it runs on
    slight = up - math.radians(0.1)
    assert _shaped([up, up, up, slight])[1][3] == pytest.approx(
        3 * step + L * (math.tanh(slight / L) - math.tanh(up / L)) + 0.1 * (slight - 3 * step))
    # an output far past the stop that wobbles does not walk the command off toward zero
    far = math.radians(20.0)
    wob = _shaped([far, far - math.radians(0.5)] * 20)[1]
    assert max(a - b for a, b in zip(wob, wob[1:])) < math.radians(0.01)
    assert wob[-1] == pytest.approx(L)
