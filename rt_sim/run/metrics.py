"""The thesis's numbers of a flight, from its recorded histories, into its ``FlightSummary``.

Q_err = q at burnout - Q_desired; max q-alpha and its time; burnout state; thrust and mass
estimation errors for t > 16 s (Table 4-2), up to the start of tailoff, where a percentage of
a vanishing thrust stops meaning anything (the metric: rt_sim/record/derived.py
``estimate_errors``); frames with the nozzle at a limit.
"""
from __future__ import annotations

import math

import numpy as np

from links.messages import FRAME_S
from rt_sim.plant import kernel as plant
from rt_sim.plant.vehicle import (ACT_POS_LIMIT_RAD, ACT_RATE_LIMIT_RPS,
                                  QALPHA_DESIGN_LIMIT_DEG_PSF)
from rt_sim.record.derived import estimate_errors
from rt_sim.run.summary import FlightSummary


EST_WINDOW_START_S = 16.0


def interp_at(times: np.ndarray, values: np.ndarray, t: float) -> float:
    return float(np.interp(t, times, values))


def signed_max(err: np.ndarray) -> float:
    if err.size == 0:
        return math.nan
    return float(err[int(np.argmax(np.abs(err)))])


NOZZLE_LIMIT_FROM_S = 12.0        # the end of the launch maneuver (t_kick, thesis Sec. 2.5.1)


def nozzle_at_limit(truth: np.ndarray) -> np.ndarray:
    """Per frame (row of ``truth``), True where the nozzle ended it at its position stop, or
    moved at its rate limit for the whole frame (within 0.5 %), on either axis."""
    out = np.zeros(truth.shape[0], dtype=bool)
    step = 0.995 * ACT_RATE_LIMIT_RPS * FRAME_S
    for col in (plant.T_NOZ_P, plant.T_NOZ_Y):
        d = truth[:, col]
        out |= np.abs(d) >= ACT_POS_LIMIT_RAD * (1.0 - 1e-9)
        out[1:] |= np.abs(np.diff(d)) >= step
    return out


def overload_time(times_s: np.ndarray, truth: np.ndarray, t_burnout_s: float) -> float | None:
    """The time (end of frame) of the first frame up to burnout whose q-alpha passed the
    structure's design limit; None when none did. A flight that ended before burnout is judged
    on the frames it flew."""
    flown = times_s <= t_burnout_s + 1e-9
    over = np.flatnonzero(truth[flown, plant.T_QALPHA] > QALPHA_DESIGN_LIMIT_DEG_PSF)
    return float(times_s[flown][over[0]]) if over.size else None


def add_burnout_numbers(summ: FlightSummary, times_s: np.ndarray, truth: np.ndarray,
                        fsw_t_s: np.ndarray, thrust_est: np.ndarray, mass_est: np.ndarray,
                        t_burnout_s: float, t_tailoff_s: float, q_desired_psf: float) -> None:
    """The thesis's numbers of a flight that reached burnout, into ``summ``.

    ``truth`` rows are stamped ``times_s``; estimator columns are stamped ``fsw_t_s``."""
    flown = times_s <= t_burnout_s + 1e-9
    qa = truth[flown, plant.T_QALPHA]
    i_max = int(np.argmax(qa))
    q_bo = interp_at(times_s, truth[:, plant.T_QBAR], t_burnout_s)
    summ.q_burnout_psf = q_bo
    summ.q_err_psf = q_bo - q_desired_psf
    summ.max_qalpha_deg_psf = float(qa[i_max])
    summ.t_max_qalpha_s = float(times_s[flown][i_max])
    summ.t_burnout_s = float(t_burnout_s)
    summ.alt_burnout_ft = interp_at(times_s, truth[:, plant.T_ALT], t_burnout_s)
    summ.v_burnout_fps = interp_at(times_s, truth[:, plant.T_VEL], t_burnout_s)
    summ.gamma_burnout_deg = math.degrees(interp_at(times_s, truth[:, plant.T_GAMMA],
                                                    t_burnout_s))
    summ.downrange_burnout_ft = interp_at(times_s, truth[:, plant.T_DOWNRANGE], t_burnout_s)
    summ.max_qbar_psf = float(np.max(truth[flown, plant.T_QBAR]))
    steered = flown & (times_s > NOZZLE_LIMIT_FROM_S + 1e-9)
    summ.nozzle_at_limit_frames = int(np.count_nonzero(nozzle_at_limit(truth)[steered]))
    _t, ef, em = estimate_errors(fsw_t_s, thrust_est, mass_est, times_s, truth, t_tailoff_s,
                                 EST_WINDOW_START_S)
    summ.thrust_est_max_err_pct = signed_max(ef)
    summ.mass_est_max_err_pct = signed_max(em)


def add_sounding_factor(summ: FlightSummary, fsw_t_s: np.ndarray,
                        factor: np.ndarray | None) -> None:
    """The flight software's sounding factor (its telemetry ``sounding_factor``, where it
    sent one: a flight with a sounding) into ``summ``: the last value, and the first time it
    left 1 (flight_sw/sounding_check.py)."""
    if factor is None:
        return
    known = np.isfinite(factor)
    if not known.any():
        return
    summ.sounding_factor = float(factor[known][-1])
    moved = np.flatnonzero(known & (factor != 1.0))
    if moved.size:
        summ.t_sounding_factor_s = float(fsw_t_s[moved[0]])
