"""Predictive/adaptive steering (Sec. 3.3, Fig. 3-1 and 3-3).

Every Nsteer steering cycles (point A) the predictor flies two zero-alpha trajectories to
burnout from the current state, interpolates the flight path angle that gives Q_desired
(gamma_simA) and propagates it over COUNTdelay cycles (gamma_simB, H_B). Between updates
gamma_p, H_p follow the zero-alpha equations (Eq. 3.8-3.9; with a sounding and
fsw.wind_path = "air", plus the turn of the path of zero air-relative alpha,
predictor.wind_turn). At B, option 1 sets gamma_p = gamma_simB (Eq. 3.6-3.7); option 2
spreads the correction over Nsteer cycles (Eq. 3.4-3.5, 3.10-3.11). The initial pass
(Fig. 3-3) starts gamma_p, H_p from the current state, so the first correction, like every
later one, is applied as the option says.
Optional altitude compensation: gamma_c = gamma_p - K_H (H - H_p) (Eq. 3.12).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numba import njit

from flight_sw import state as S
from flight_sw import vehicle_model as vm
from flight_sw.config import FswConfig
from flight_sw.predictor import INTEGRATORS, predictive_update, scaled_table, wind_turn
from links.jit import KERNEL
from links.messages import STEER_PERIOD_S

LATE_Q_FRACTION = 0.80      # q this far below its maximum: past max q (fsw.nsteer_relieved)


@dataclass
class PredictiveUpdate:
    """One update's numbers (a row of the update log, state.U_* order), kept for telemetry."""

    t_a_s: float
    gamma_sim1: float
    gamma_sim2: float
    q1_psf: float
    q2_psf: float
    h1_ft: float
    h2_ft: float
    gamma_sim_a: float
    gamma_sim_b: float
    h_b_ft: float
    kb: float
    k_h: float
    t_burnout_s: float


if len(fields(PredictiveUpdate)) != S.N_UPD:
    raise ImportError(f"PredictiveUpdate has {len(fields(PredictiveUpdate))} fields, the update "
                      f"log's rows {S.N_UPD} (state.U_*)")


@njit(**KERNEL)
def update_log_full(fs):
    """Has the update log no free row (state.UPD_CAP since the last drain)?"""
    return fs[S.UPD_COUNT] - fs[S.UPD_DRAINED] >= S.UPD_CAP


def init_predictive_state(fs: np.ndarray, cfg: FswConfig, relieved: bool = False,
                          sounding: bool = False) -> None:
    """The law's configuration (fsw.*) and initial state into ``fs`` (state.PS_*);
    ``relieved``: load relief is on (a sounding, or without one a design shear), and once q
    has passed its maximum (fallen LATE_Q_FRACTION below the largest seen) updates come every
    ``fsw.nsteer_relieved`` cycles instead of ``fsw.nsteer``: the last updates that can
    still steer see the most of the burn, and the falling q leaves the q-alpha budget the
    room for their corrections; with a ``sounding`` and ``fsw.wind_path = "air"`` the path is
    zero air-relative alpha through the sounding's wind."""
    fs[S.PS_NSTEER] = cfg.nsteer
    fs[S.PS_NSTEER_LATE] = cfg.nsteer_relieved if relieved else cfg.nsteer
    fs[S.PS_Q_MAX] = 0.0
    fs[S.PS_AIR_PATH] = 1.0 if sounding and cfg.wind_path == "air" else 0.0
    fs[S.PS_COUNT_DELAY] = cfg.count_delay
    fs[S.PS_OPTION] = cfg.update_option
    fs[S.PS_ALT_COMP] = 1.0 if cfg.altitude_compensation else 0.0
    fs[S.PS_Q_DES] = cfg.q_desired_psf
    fs[S.PS_STEP_S] = cfg.step_s
    fs[S.PS_INTEGRATOR] = INTEGRATORS[cfg.integrator]
    fs[S.GAMMA_P] = 0.0
    fs[S.PS_H_P:S.PS_LAST + S.N_UPD] = 0.0
    fs[S.PS_PENDING_B] = -1.0


@njit(**KERNEL)
def predictive_step(fs, upd_log, t_s, gamma, alt_ft, speed_fps, speed_prev_fps, mass_est,
                    thrust_est, drag_scale, thrust_slope, wtab, heading=0.0):
    """One steering cycle: returns gamma_c. ``heading`` is the earth velocity's
    (navigation.heading_of), which the air path's wind is taken in. ``drag_scale`` is the
    estimated factor on the stored drag (1 with fsw.drag_model = "fixed"), applied to the
    predictor's CA; ``thrust_slope`` the thrust ratio's trend per unit fraction burned (0:
    held); ``wtab`` the day-of-launch sounding the predictor flies (wind_dol.NO_WIND: none).
    An update is appended to ``upd_log`` (row UPD_COUNT - UPD_DRAINED)."""
    Ts = STEER_PERIOD_S
    q_est = 0.5 * vm.density_est(alt_ft, 1.0) * speed_fps * speed_fps
    fs[S.PS_Q_MAX] = max(fs[S.PS_Q_MAX], q_est)
    late = q_est < LATE_Q_FRACTION * fs[S.PS_Q_MAX]
    nsteer = fs[S.PS_NSTEER_LATE] if late else fs[S.PS_NSTEER]
    if fs[S.PS_INITIALIZED] != 0.0:
        # Eq. 3.8-3.9: zero-alpha propagation over the last cycle
        vbar = 0.5 * (speed_fps + speed_prev_fps)
        g_old = fs[S.GAMMA_P]
        fs[S.GAMMA_P] = g_old - (vm.G_FPS2 / vbar) * math.cos(g_old) * Ts
        if fs[S.PS_AIR_PATH] != 0.0:
            # the path of zero air-relative alpha and sideslip through the sounding, in the
            # plane of the velocity's heading (fsw.wind_path)
            fs[S.GAMMA_P] += wind_turn(vbar, g_old, alt_ft, mass_est, thrust_est,
                                       fs[S.CA_SCALE] * drag_scale, fs[S.P_SCALE], wtab,
                                       heading) * Ts
        fs[S.PS_H_P] += vbar * math.sin(g_old) * Ts
    cycle = fs[S.PS_CYCLE]
    if cycle % nsteer == 0.0:
        _predict(fs, upd_log, t_s, gamma, alt_ft, speed_fps, mass_est, thrust_est,
                 drag_scale, thrust_slope, wtab, heading)
        fs[S.PS_HAVE_PENDING] = 1.0
        fs[S.PS_PENDING_B] = cycle + fs[S.PS_COUNT_DELAY]
        if fs[S.PS_INITIALIZED] == 0.0:
            fs[S.GAMMA_P], fs[S.PS_H_P] = gamma, alt_ft
            fs[S.PS_INITIALIZED] = 1.0
        # Eq. 3.4-3.5 use gamma_p, H_p and H at point A
        fs[S.PS_PENDING_DG] = (fs[S.PS_PENDING + S.U_G_A] - fs[S.GAMMA_P]) / nsteer
        fs[S.PS_PENDING_DH] = (alt_ft - fs[S.PS_H_P]) / nsteer
    if fs[S.PS_HAVE_PENDING] != 0.0 and cycle == fs[S.PS_PENDING_B]:
        fs[S.PS_K_H] = fs[S.PS_PENDING + S.U_K_H]
        if fs[S.PS_OPTION] == 1.0:
            fs[S.GAMMA_P] = fs[S.PS_PENDING + S.U_G_B]                      # Eq. 3.6-3.7
            fs[S.PS_H_P] = fs[S.PS_PENDING + S.U_H_B]
            fs[S.PS_PARCEL_LEFT] = 0.0
        else:
            fs[S.PS_DG_COR], fs[S.PS_DH_COR] = fs[S.PS_PENDING_DG], fs[S.PS_PENDING_DH]
            fs[S.PS_PARCEL_LEFT] = nsteer
        for i in range(S.N_UPD):
            fs[S.PS_LAST + i] = fs[S.PS_PENDING + i]
        fs[S.PS_HAVE_LAST] = 1.0
        fs[S.PS_HAVE_PENDING] = 0.0
        _mirror_last(fs)
    if fs[S.PS_PARCEL_LEFT] > 0.0:                                          # Eq. 3.10-3.11
        fs[S.GAMMA_P] += fs[S.PS_DG_COR]
        fs[S.PS_H_P] += fs[S.PS_DH_COR]
        fs[S.PS_PARCEL_LEFT] -= 1.0
    fs[S.PS_CYCLE] = cycle + 1.0
    gamma_c = fs[S.GAMMA_P]
    if fs[S.PS_ALT_COMP] != 0.0 and fs[S.PS_HAVE_LAST] != 0.0:
        gamma_c -= fs[S.PS_K_H] * (alt_ft - fs[S.PS_H_P])                  # Eq. 3.12
    return gamma_c


@njit(**KERNEL)
def _predict(fs, upd_log, t_s, gamma, alt_ft, speed_fps, mass_est, thrust_est, drag_scale,
             thrust_slope, wtab, heading):
    """Point A: the update into PS_PENDING and the log."""
    motor, isp = vm.motor_table(fs), fs[S.MOTOR_ISP]
    out = predictive_update(speed_fps, gamma, alt_ft, mass_est, thrust_est, motor,
                            fs[S.PS_Q_DES], fs[S.PS_STEP_S], int(fs[S.PS_INTEGRATOR]),
                            fs[S.CA_SCALE] * drag_scale, fs[S.P_SCALE],
                            fs[S.PS_COUNT_DELAY] * STEER_PERIOD_S, thrust_slope, wtab, isp,
                            fs[S.PS_AIR_PATH] != 0.0, heading)
    g1, g2, q1, q2, h1, h2, g_a, g_b, h_b, kb, k_h = out
    tau_bo = scaled_table(motor, mass_est, kb, thrust_slope, isp)[-1, 0]
    p = S.PS_PENDING
    fs[p + S.U_T_A], fs[p + S.U_G1], fs[p + S.U_G2] = t_s, g1, g2
    fs[p + S.U_Q1], fs[p + S.U_Q2], fs[p + S.U_H1], fs[p + S.U_H2] = q1, q2, h1, h2
    fs[p + S.U_G_A], fs[p + S.U_G_B], fs[p + S.U_H_B] = g_a, g_b, h_b
    fs[p + S.U_KB], fs[p + S.U_K_H], fs[p + S.U_T_BO] = kb, k_h, t_s + tau_bo
    row = int(fs[S.UPD_COUNT] - fs[S.UPD_DRAINED])
    for i in range(S.N_UPD):
        upd_log[row, i] = fs[p + i]
    fs[S.UPD_COUNT] += 1.0


@njit(**KERNEL)
def _mirror_last(fs):
    """The update applied last into the telemetry's slots."""
    last = S.PS_LAST
    fs[S.GAMMA_SIM1], fs[S.GAMMA_SIM2] = fs[last + S.U_G1], fs[last + S.U_G2]
    fs[S.Q1], fs[S.Q2] = fs[last + S.U_Q1], fs[last + S.U_Q2]
    fs[S.GAMMA_SIM_A], fs[S.GAMMA_SIM_B] = fs[last + S.U_G_A], fs[last + S.U_G_B]
    fs[S.KB] = fs[last + S.U_KB]
