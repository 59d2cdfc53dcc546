"""The flight software core: one 10 ms control cycle per ``step(imu, nav)``.

Pure: no clocks, no I/O, no knowledge of the plant. The same code runs in-process (the fused
batch loop of campaigns, rt_sim/run/fused.py, calls the kernels below directly) and behind the zenoh
link (flight_sw/__main__.py). Per call, in data-flow order:

  sensors -> navigation angles -> vehicle estimate -> rate and alpha estimators -> wind
  [every 10th call: thrust-mass estimator -> steering (kick program | predictive | logarithmic
  | exponential) -> alpha command] -> flare-in -> attitude or alpha control -> nozzle command

Each part is a numba kernel on the state vectors of flight_sw/state.py: ``estimate_cycle`` (up
to the wind estimate), every 10th cycle ``steering_cycle`` (thrust-mass estimator to alpha
command), and ``control_cycle`` (flare-in, control, telemetry). ``FlightSoftware`` sets the
vectors up from the configuration and calls the kernels.
Time is the sensor frame's stamp; the launch maneuver runs for t < 12 s, steering after it.
"""
from __future__ import annotations

import math

import numba
import numpy as np
from numba import njit

from flight_sw import state as S
from flight_sw import vehicle_model as vm
from flight_sw.alpha_command import (FADE_S, RAMP_S, T_GO_ZERO_S, alpha_command_step,
                                     init_alpha_command_state)
from flight_sw.alpha_estimator import alpha_update
from flight_sw.config import FswConfig
from flight_sw.control import (KC_LOG_SCHEDULE, SHAPINGS, alpha_control, attitude_control,
                              sent_command)
from flight_sw.drag_estimator import drag_kg, drag_trust
from flight_sw.fixed_steering import exponential_gamma_c, logarithmic_gamma_c
from flight_sw.launch import (KT_GAMMA, KT_GAMMA_KICKF, KT_KB, KT_T_HOLD, KT_THETA_0, PROGRAMS,
                              T_KICK_S, T_RETARGET_S, kb_row, kick_attitude_cmd, kick_row,
                              kick_value, retarget_level)
from flight_sw.mission import Mission
from flight_sw.navigation import heading_of, nav_cycle, wrap_pi
from flight_sw.options import OptionError
from flight_sw.predictive import (PredictiveUpdate, init_predictive_state, predictive_step,
                                  update_log_full)
from flight_sw.predictor import scaled_table
from flight_sw.prelaunch import (build_reference, offset_kick_table, stored_kick_table,
                                 wind_kick_offset)
from flight_sw.rate_estimator import rate_update
from flight_sw.thrust_mass import (flown_trend, init_thrust_mass_state, misfit,
                                   thrust_mass_update)
from flight_sw.vehicle_estimate import m_alpha, m_delta, vehicle_cycle
from flight_sw.wind_dol import (NO_WIND, air_relative, ambient_psf, heading_wind, sounding_table,
                                wind_at)
from flight_sw.sounding_check import check_update, init_check_state
from flight_sw.wind_estimator import air_speed, wind_update
from links.jit import KERNEL
from links.messages import (FRAME_PERIOD_NS, FRAME_S, N_SENSOR_VECTOR, STEER_PERIOD_S,
                            STEERING_DIVIDER, SV_AID_MASS, SV_AID_THRUST, SV_DTH, SV_DV,
                            SV_NOZ_P, SV_NOZ_Y, ImuFrame, NavFrame, NozzleCommand, flatten_sensor)

T_CONTROL_S = FRAME_S                       # the control cycle is the link's frame
FLARE_CYCLES = 10           # a steering command change is parcelled over 10 control cycles

PHASE_NAMES = S.PHASE_NAMES

_PRELAUNCH: dict[tuple[float, str], tuple] = {}


def prelaunch_for(q_desired_psf: float, launch_maneuver: str) -> tuple:
    """(reference, (kick table's reference times, kick table)) for a Q_desired and launch
    program, once per process (the kick table once per machine: stored_kick_table)."""
    key = (q_desired_psf, launch_maneuver)
    out = _PRELAUNCH.get(key)
    if out is None:
        prog = PROGRAMS[launch_maneuver]
        out = _PRELAUNCH[key] = (build_reference(q_desired_psf, prog),
                                 stored_kick_table(q_desired_psf, prog))
    return out


def reference_for(q_desired_psf: float, launch_maneuver: str = "targeted"):
    """The prelaunch reference alone (prelaunch_for)."""
    return prelaunch_for(q_desired_psf, launch_maneuver)[0]


# ---- the 100 Hz kernels --------------------------------------------------------------------
@njit(**KERNEL)
def estimate_cycle(fs, sens, cv, t_s, wtab):
    """Sensor vector (links.messages.SENSOR_FIELDS order) -> navigation angles, vehicle
    estimate, rate, alpha and wind estimates, into the cycle values ``cv`` and state ``fs``;
    ``wtab`` the day's sounding (its pressure, where it carries one)."""
    T = T_CONTROL_S
    cv[S.C_T] = t_s
    nav_cycle(sens, cv)
    if fs[S.KICK_SET] == 0.0:                    # the kick starts from the measured attitude
        fs[S.KICK_THETA_LAUNCH] = cv[S.C_THETA]
        fs[S.KICK_SET] = 1.0
    # Liftoff: navigation speed above 1 ft/s, some 10 sigma of realistic velocity noise. Not
    # altitude: 1 ft of position noise (1 sigma) would trip it on the pad, and the thrust-mass
    # estimator would take the pad's reaction for thrust (~0.8 slug, ~4.5 psf of Q_err).
    if fs[S.LIFTED_OFF] == 0.0 and cv[S.C_SPEED] > 1.0:
        fs[S.LIFTED_OFF] = 1.0
    aided = fs[S.AID_CFG] != 0.0 and math.isfinite(sens[SV_AID_MASS])
    cv[S.C_AIDED] = 1.0 if aided else 0.0
    cv[S.C_AID_THRUST] = sens[SV_AID_THRUST]
    cv[S.C_AID_MASS] = sens[SV_AID_MASS]
    mass = sens[SV_AID_MASS] if aided else fs[S.MASS_EST]
    thrust = sens[SV_AID_THRUST] if aided else fs[S.THRUST_EST]
    cv[S.C_MASS] = mass
    cv[S.C_THRUST] = thrust
    # the speed the drag terms use: earth-relative as in the thesis, or air-relative
    speed = cv[S.C_SPEED]
    speed_air = air_speed(fs, speed, cv[S.C_GAMMA]) if fs[S.WIND_MODE] != 0.0 else speed
    cv[S.C_SPEED_AIR] = speed_air
    alt = cv[S.C_ALT]
    vehicle_cycle(mass, thrust, speed_air, alt, fs[S.CA_SCALE],
                  ambient_psf(wtab, alt, fs[S.P_SCALE]), cv)
    dth_p, dth_y = sens[SV_DTH + 1], sens[SV_DTH + 2]
    noz_p, noz_y = sens[SV_NOZ_P], sens[SV_NOZ_Y]
    rate_update(fs, T, dth_p, dth_y, noz_p, noz_y, m_alpha(cv), m_delta(cv), cv[S.V_INERTIA])
    alpha_update(fs, cv, T, dth_p, dth_y, sens[SV_DV + 1], sens[SV_DV + 2], noz_p, noz_y)
    fs[S.DVX_SUM] += sens[SV_DV]
    if fs[S.WIND_MODE] != 0.0 or fs[S.SC_Z_LIMIT] > 0.0:
        wind_update(fs, cv, T)
    check_update(fs, cv, wtab, T)           # how much of the sounding is the wind flown?
    for i in range(2):
        cv[S.C_RATE + i] = fs[S.RATE + i]
        cv[S.C_ALPHA + i] = fs[S.ALPHA + i]


@njit(**KERNEL)
def steering_due(fs):
    """Is this cycle (estimate done, control not yet) a steering cycle?"""
    c = int(fs[S.CYCLE])
    return c > 0 and c % STEERING_DIVIDER == 0


@njit(**KERNEL)
def flared_alpha_cmd(fs):
    """The flared-in alpha command: the latest steering change, FLARE_K tenths of the way."""
    f = fs[S.FLARE_K] / FLARE_CYCLES
    p = fs[S.ALPHA_C_PREV] + f * (fs[S.ALPHA_C_TARGET] - fs[S.ALPHA_C_PREV])
    y = fs[S.ALPHA_C_PREV + 1] + f * (fs[S.ALPHA_C_TARGET + 1] - fs[S.ALPHA_C_PREV + 1])
    return p, y


@njit(**KERNEL)
def set_kick_level(fs, kick_tab, kb):
    """The kick's thrust-level index for ``kb`` and the targets theta_0, gamma_kickf it gives
    on the measured launch's row (at the pitchover, and when re-targeted)."""
    fs[S.KICK_KB_ROW] = kb_row(kick_tab, kb)
    fs[S.THETA_0] = kick_value(kick_tab, fs[S.KICK_KB_ROW], fs[S.KICK_ROW], KT_THETA_0)
    fs[S.GAMMA_KICKF] = kick_value(kick_tab, fs[S.KICK_KB_ROW], fs[S.KICK_ROW], KT_GAMMA_KICKF)


@njit(**KERNEL)
def control_cycle(fs, cv, kick_t_s, kick_tab, kc_log, tlm):
    """Flare-in and control -> nozzle command (cv[C_CMD]), and the cycle's telemetry row."""
    fs[S.CYCLE] += 1.0
    t = cv[S.C_T]
    mass = cv[S.C_MASS]
    rate_p, rate_y = cv[S.C_RATE], cv[S.C_RATE + 1]
    if t < T_KICK_S:
        fs[S.PHASE] = S.PHASE_KICK if fs[S.LIFTED_OFF] != 0.0 else S.PHASE_PAD
        if math.isnan(fs[S.KICK_ROW]):              # the kick targeted for the measured launch
            fs[S.KICK_ROW] = kick_row(kick_tab, fs[S.KICK_THETA_LAUNCH])
        if math.isnan(fs[S.KICK_KB_ROW]) and t >= kick_tab[0, 0, KT_T_HOLD]:
            # ... and for the thrust level estimated as the pitchover starts (Eq. 3.17)
            set_kick_level(fs, kick_tab, kick_level(fs, cv[S.C_THRUST], cv[S.C_MASS]))
        theta_c = kick_attitude_cmd(t, cv[S.C_GAMMA], fs[S.KICK_THETA_LAUNCH], fs[S.THETA_0],
                                    fs[S.GAMMA_KICKF], kick_t_s, kick_tab, fs[S.KICK_KB_ROW],
                                    fs[S.KICK_ROW])
        err_p = wrap_pi(theta_c - cv[S.C_THETA])
        err_y = wrap_pi(0.0 - cv[S.C_PSI])
        # E_bias: the attitude error as the kick ends (Sec. 3.6); bumpless, plus the alpha
        # estimate, so the first alpha-loop error, alpha_c (0) - alpha + E_bias, is the last
        # attitude error and the command does not step by K_c alpha
        fs[S.E_BIAS0] = err_p + fs[S.BIAS_ALPHA] * cv[S.C_ALPHA]
        fs[S.E_BIAS0 + 1] = err_y + fs[S.BIAS_ALPHA] * cv[S.C_ALPHA + 1]
        cmd_p, cmd_y = attitude_control(fs, kc_log, err_p, err_y, rate_p, rate_y, mass)
        ac_p = ac_y = 0.0
    else:
        # flare-in: parcel the latest steering change over the following control cycles
        fs[S.FLARE_K] = min(fs[S.FLARE_K] + 1.0, float(FLARE_CYCLES))
        ac_p, ac_y = flared_alpha_cmd(fs)
        bias_f = max(0.0, 1.0 - (t - T_KICK_S) / RAMP_S)        # E_bias ramps out (Sec. 3.6)
        f = fs[S.FLARE_K] / FLARE_CYCLES       # the sounding's lead, between steering cycles
        ff_p = fs[S.AC_FF0] + f * (fs[S.AC_FF1] - fs[S.AC_FF0])
        ff_y = fs[S.AC_FF0 + 1] + f * (fs[S.AC_FF1 + 1] - fs[S.AC_FF0 + 1])
        err_p = ac_p + ff_p - cv[S.C_ALPHA] + bias_f * fs[S.E_BIAS0]
        err_y = ac_y + ff_y - cv[S.C_ALPHA + 1] + bias_f * fs[S.E_BIAS0 + 1]
        cmd_p, cmd_y = alpha_control(fs, kc_log, T_CONTROL_S, err_p, err_y, rate_p, rate_y,
                                     mass)
    cmd_p, cmd_y = sent_command(fs, cmd_p, cmd_y, T_CONTROL_S)
    cv[S.C_ALPHA_CMD] = ac_p
    cv[S.C_ALPHA_CMD + 1] = ac_y
    cv[S.C_CMD] = cmd_p
    cv[S.C_CMD + 1] = cmd_y
    _telemetry(fs, cv, tlm)


@njit(**KERNEL)
def _telemetry(fs, cv, tlm):
    """One row in state.TLM_NAMES order, gathered from the slots state.py names."""
    for i in range(S.N_TLM):
        j = S.TLM_SLOT[i]
        tlm[i] = cv[j] if S.TLM_FROM_CV[i] else fs[j]


# the burn's mean thrust ratio flown only where a motor has one (a warm-up's synthetic frames
# gave 0: no thrust in the forecast)
MEAN_KB_RANGE = (0.5, 1.5)


@njit(**KERNEL)
def steering_cycle(fs, cv, kick_tab, wtab, upd_log):
    """The 10 Hz steering cycle, between a cycle's estimates and its control: thrust-mass
    estimate, steering (kick re-targeting | predictive | logarithmic | exponential) and the
    alpha command. Reads the cycle values, writes the state's steering slots; ``wtab`` is the
    day-of-launch sounding (wind_dol.NO_WIND: none), ``upd_log`` the predictive update log."""
    t, speed, alt = cv[S.C_T], cv[S.C_SPEED], cv[S.C_ALT]
    gamma, gamma_elev = cv[S.C_GAMMA], cv[S.C_GAMMA_ELEV]
    rate_q, rate_r = cv[S.C_RATE], cv[S.C_RATE + 1]
    w = math.sqrt(rate_q * rate_q + rate_r * rate_r)
    # the velocity's heading, in which a sounding's wind is taken (without one, unused)
    heading = heading_of(cv[S.C_CHI], gamma_elev) if fs[S.SOUNDING] != 0.0 else 0.0
    speed_drag = air_speed(fs, speed, gamma) if fs[S.WIND_MODE] != 0.0 else speed
    if fs[S.SOUNDING] != 0.0:
        # a day-of-launch sounding (fsw.wind_dol): the drag of its air-relative speed, the
        # wind taken in the velocity's heading (a cross wind's drift turns it upwind)
        w_par, w_perp = heading_wind(wtab, alt, heading)
        speed_drag = air_relative(speed, gamma_elev, w_par, w_perp)[0]
    thrust_mass_update(fs, wtab, fs[S.DVX_SUM], speed_drag, alt, w, t, fs[S.LIFTED_OFF] != 0.0)
    fs[S.DVX_SUM] = 0.0
    no_fit = misfit(fs)
    aided = cv[S.C_AIDED] != 0.0
    mass = cv[S.C_AID_MASS] if aided else fs[S.MASS_EST]
    thrust = cv[S.C_AID_THRUST] if aided else fs[S.THRUST_EST]
    # time to go and tailoff from the estimates (the motor's table scaled by KB)
    motor, isp = vm.motor_table(fs), fs[S.MOTOR_ISP]
    kb = vm.thrust_ratio_on(motor, isp, thrust, mass)
    # the thrust ratio's trend per unit fraction burned, flown by the predictor
    predictive = fs[S.STEER_LAW] == S.STEER_PREDICTIVE
    estimated = fs[S.TREND_MODE] == S.TREND_ESTIMATED and predictive
    slope = flown_trend(drag_kg(fs), no_fit) if estimated and not aided else 0.0
    if estimated and t < T_KICK_S and not no_fit:
        retarget_kick(fs, kick_tab, t, kb, slope, mass, motor)
    thrust_pred = thrust
    trust = drag_trust(fs)
    if fs[S.TREND_MODE] != S.TREND_HOLD and trust < 1.0 and not aided:
        # thrust is not level + gradient: the ratio of the moment says little of the rest
        # of the burn, the burn's mean so far says more (the sawtooth: +-4 % about it)
        mean_kb = vm.average_thrust_ratio_on(motor, isp, t, mass)
        if MEAN_KB_RANGE[0] < mean_kb < MEAN_KB_RANGE[1]:
            kb = trust * kb + (1.0 - trust) * mean_kb
            thrust_pred = kb * vm.thrust_at_mass(motor, isp, mass)
    in_tailoff = mass < motor[motor.shape[0] - 2, 2]
    if not in_tailoff and kb > 0.2:
        fs[S.T_BURNOUT_EST] = t + scaled_table(motor, mass, kb, slope, isp)[-1, 0]
    t_go = fs[S.T_BURNOUT_EST] - t
    if t >= T_KICK_S - 1e-9:
        if predictive:
            gamma_c = predictive_step(fs, upd_log, t, gamma_elev, alt, speed, fs[S.SPEED_PREV],
                                      mass, thrust_pred, fs[S.KD_EST], slope, wtab,
                                      heading)
        elif fs[S.STEER_LAW] == S.STEER_LOGARITHMIC:
            gamma_c = logarithmic_gamma_c(t, fs[S.LAW_K], fs[S.LAW_K + 1])
        else:
            gamma_c = exponential_gamma_c(t, fs[S.LAW_K], fs[S.LAW_K + 1], fs[S.LAW_K + 2])
        fs[S.GAMMA_C] = gamma_c
        if fs[S.SOUNDING] != 0.0:
            fs[S.AC_QA_NOW] = relief_limit(fs, wtab, cv[S.V_QBAR], alt, gamma)
            if fs[S.AC_FF_LEAD] > 0.0:
                climb = speed * math.sin(gamma) * STEER_PERIOD_S
                fs[S.AC_FF0], fs[S.AC_FF0 + 1] = wind_feedforward(fs, wtab, alt, speed, gamma,
                                                                  heading)
                fs[S.AC_FF1], fs[S.AC_FF1 + 1] = wind_feedforward(fs, wtab, alt + climb, speed,
                                                                  gamma, heading)
        elif fs[S.AC_DESIGN_SHEAR] > 0.0:
            # no sounding: the room left after the transient of the design shear, a shear
            # the flight software cannot see coming
            fs[S.AC_QA_NOW] = relief_room(fs, fs[S.AC_DESIGN_SHEAR], RELIEF_LAG_S,
                                          cv[S.V_QBAR], gamma)
        a_c = alpha_command_step(fs, cv, t, gamma_c, gamma_elev, speed, t_go, in_tailoff,
                                 STEER_PERIOD_S)
        fs[S.ALPHA_C_PREV], fs[S.ALPHA_C_PREV + 1] = flared_alpha_cmd(fs)
        fs[S.ALPHA_C_TARGET], fs[S.ALPHA_C_TARGET + 1] = a_c, 0.0
        fs[S.FLARE_K] = 0.0
        fs[S.PHASE] = (S.PHASE_TERMINAL if (in_tailoff or t_go < fs[S.AC_T_GO_ZERO])
                       else S.PHASE_STEER)
    fs[S.SPEED_PREV] = speed


# Load relief from the sounding (fsw.qalpha_budget_deg_psf). The alpha loop follows its
# command with a lag: where the wind shears, the air-relative alpha runs ahead of the command
# by about the shear's rate of change of alpha times that lag, and the sideslip the yaw loop
# has not yet nulled comes on top. So the command is left what the budget leaves after the
# largest such transient the sounding shows over the next RELIEF_LOOKAHEAD_FT of climb:
#     q alpha_c <= budget - q RELIEF_LAG_S |dw/dh| sin(gamma)
# With the sounding's lead on (wind_feedforward below) the loop follows the shears the
# sounding shows with less lag, and the allowance is shorter: RELIEF_LAG_LED_S, by the
# sounding's level spacing. A sounding at 1,000 ft levels leaves the finer shears to the loop
# (seed 11's 1,705 runs: 1.0 s left 65 failures, q-alpha p99.865 9,420; 0.7 s 56, 9,783;
# 0.5 s 48, 10,316); one at the wind model's 250 ft rows (a Jimsphere's) leaves it only the
# change by launch time (0.5 s: 57, 9,014; 0.3 s: 48, 9,733). docs/gnc.md has the tables.
RELIEF_LAG_S = 1.0
RELIEF_LAG_LED_S = ((250.0, 0.3), (1000.0, 0.5))     # (level spacing ft, s), held beyond
RELIEF_LOOKAHEAD_FT = 3000.0
RELIEF_STEP_FT = 500.0


def relief_lag_s(wtab: np.ndarray, lead_s: float) -> float:
    """The relief's lag allowance for a sounding's (alt ft, ...) rows: RELIEF_LAG_S without
    the lead; with it, by the sounding's median level spacing, linear between
    RELIEF_LAG_LED_S's points."""
    if lead_s <= 0.0:
        return RELIEF_LAG_S
    spacing = float(np.median(np.diff(wtab[:, 0]))) if wtab.shape[0] > 1 else math.inf
    (s0, lag0), (s1, lag1) = RELIEF_LAG_LED_S
    return float(np.interp(spacing, (s0, s1), (lag0, lag1)))


@njit(**KERNEL)
def relief_limit(fs, wtab, qbar, alt_ft, gamma):
    """The q-alpha command limit of this cycle with a sounding, deg psf (load relief)."""
    shear = 0.0
    wx0, wy0 = wind_at(wtab, alt_ft)
    h = alt_ft
    while h < alt_ft + RELIEF_LOOKAHEAD_FT - 1e-9:
        wx1, wy1 = wind_at(wtab, h + RELIEF_STEP_FT)
        dw = math.sqrt((wx1 - wx0) * (wx1 - wx0) + (wy1 - wy0) * (wy1 - wy0))
        shear = max(shear, dw / RELIEF_STEP_FT)
        wx0, wy0 = wx1, wy1
        h += RELIEF_STEP_FT
    return relief_room(fs, shear, fs[S.AC_RELIEF_LAG], qbar, gamma)


@njit(**KERNEL)
def relief_room(fs, shear_per_s, lag_s, qbar, gamma):
    """What the budget leaves the command after a shear's transient, deg psf."""
    transient_deg = math.degrees(lag_s * shear_per_s * max(math.sin(gamma), 0.0))
    room = fs[S.AC_QA_BUDGET] - qbar * transient_deg
    return min(fs[S.AC_QA_LIMIT], max(room, 0.25 * fs[S.AC_QA_LIMIT]))


# The alpha loop's lead from the sounding (fsw.wind_feedforward_s). The wind moves the
# air-relative alpha away from the earth-relative one by d = (-w_par sin(gamma) / V, -w_perp /
# V) (pitch, yaw; wind_estimator.py), w_par and w_perp the wind along and across the
# velocity's heading (a cross wind's drift turns it: predictor._air_deriv). Where it shears,
# d changes as the vehicle climbs, and a loop that only sees the alpha it already has follows
# late. So the command is led by what the sounding says d will do over the next
# fsw.wind_feedforward_s of climb, taken off:
#     alpha_c' = alpha_c - (d(h + hdot L) - d(h))
@njit(**KERNEL)
def wind_feedforward(fs, wtab, alt_ft, speed_fps, gamma, heading=0.0):
    """(pitch, yaw) lead, rad, at ``alt_ft``; ``heading`` the velocity's (rad)."""
    lead_ft = speed_fps * max(math.sin(gamma), 0.0) * fs[S.AC_FF_LEAD]
    w_par0, w_perp0 = heading_wind(wtab, alt_ft, heading)
    w_par1, w_perp1 = heading_wind(wtab, alt_ft + lead_ft, heading)
    v = max(speed_fps, 1.0)
    return (w_par1 - w_par0) * math.sin(gamma) / v, (w_perp1 - w_perp0) / v


@njit(**KERNEL)
def kick_level(fs, thrust_lbf, mass_slug):
    """The thrust level the kick table is indexed by (its KT_KB: against the nominal motor)
    for a thrust estimate: the ratio to the motor flown, times that motor's level."""
    return fs[S.MOTOR_LEVEL] * vm.thrust_ratio_on(vm.motor_table(fs), fs[S.MOTOR_ISP],
                                                   thrust_lbf, mass_slug)


@njit(**KERNEL)
def retarget_kick(fs, kick_tab, t, kb, slope, mass, motor):
    """The kick's targets for the estimated thrust (launch.retarget_level), from
    T_RETARGET_S on; the control cycle flies them. ``kb`` is against the motor flown."""
    if t < T_RETARGET_S[0] or math.isnan(fs[S.KICK_KB_ROW]):
        return
    if math.isnan(fs[S.KICK_KB_PITCH]):
        fs[S.KICK_KB_PITCH] = kick_value(kick_tab, fs[S.KICK_KB_ROW], fs[S.KICK_ROW], KT_KB)
    level = fs[S.MOTOR_LEVEL]
    set_kick_level(fs, kick_tab, retarget_level(t, fs[S.KICK_KB_PITCH], level * kb,
                                                level * slope,
                                                vm.fraction_burned_on(motor, mass)))


class FlightSoftware:
    """One instance per flight. ``step`` (objects) or ``step_vector`` (a sensor vector) is the
    only entry point during flight."""

    def __init__(self, cfg: FswConfig | None = None, mission: Mission | None = None):
        self.cfg = cfg = cfg or FswConfig()
        self.mission = mission
        loaded_sounding = mission is not None and mission.has_sounding()
        if loaded_sounding and cfg.wind_dol != "none":
            raise OptionError(f"fsw.wind_dol: {cfg.wind_dol!r} and the mission data load's "
                              "sounding are two soundings; set fsw.wind_dol = \"none\" to fly "
                              "the data load's")
        loaded_shear = mission.design_shear_per_kft if mission is not None else 0.0
        if loaded_shear and cfg.design_shear_per_kft:
            raise OptionError(f"fsw.design_shear_per_kft: {cfg.design_shear_per_kft:g} and the "
                              f"mission data load's relief.design_shear_per_kft "
                              f"({loaded_shear:g}) are two design shears; set one")
        self.ref, (self.kick_t_s, kick_tab) = prelaunch_for(cfg.q_desired_psf,
                                                            cfg.launch_maneuver)
        if cfg.steering != "predictive":
            # the fixed laws are fitted to the nominal motor's kick (prelaunch.Reference): a
            # kick targeted for another thrust level would hand them a path they pull back
            level = int(np.argmin(np.abs(kick_tab[:, 0, KT_KB] - 1.0)))
            kick_tab = kick_tab[level:level + 1]
        self.kick_tab = np.ascontiguousarray(kick_tab)
        ref = self.ref
        self.predictive = cfg.steering == "predictive"
        # the day-of-launch sounding the predictor flies, and the thrust-mass estimator's drag
        # takes its air-relative speed from: the data load's, or fsw.wind_dol's (NO_WIND: none)
        if not self.predictive:
            self.wind_tab = NO_WIND
        elif loaded_sounding:
            self.wind_tab = mission.sounding_table()
        else:
            self.wind_tab = sounding_table(cfg.wind_dol, cfg.wind_dol_direction,
                                           cfg.wind_dol_scale)
        sounding = self.predictive and (cfg.wind_dol != "none" or loaded_sounding)
        self.wind_mode = cfg.estimator_mode == "wind"
        self.kc_log = KC_LOG_SCHEDULE
        fs = self.fs = S.new_state()
        fs[S.GAMMA_C] = math.nan
        fs[S.FLARE_K] = FLARE_CYCLES
        fs[S.T_BURNOUT_EST] = ref.t_burnout_s
        fs[S.GAMMA_SIM1:S.GAMMA_SIM_B + 1] = math.nan
        fs[S.KB] = math.nan
        fs[S.CA_SCALE] = cfg.ca_scale
        fs[S.P_SCALE] = cfg.pressure_scale
        fs[S.WIND_MODE] = 1.0 if self.wind_mode else 0.0
        fs[S.AID_CFG] = 1.0 if cfg.true_thrust_mass else 0.0
        fs[S.BIAS_ALPHA] = 1.0 if cfg.transitions == "bumpless" else 0.0
        fs[S.NOZ_SHAPING] = SHAPINGS.index(cfg.nozzle_shaping)
        fs[S.THETA_0] = fs[S.GAMMA_KICKF] = math.nan   # set at the pitchover (KICK_KB_ROW)
        fs[S.KICK_ROW] = fs[S.KICK_KB_ROW] = fs[S.KICK_KB_PITCH] = math.nan
        # the steering cycle's configuration
        fs[S.STEER_LAW] = S.STEER_LAWS.index(cfg.steering)
        fs[S.TREND_MODE] = S.TREND_MODES.index(cfg.thrust_trend)
        fs[S.SOUNDING] = 1.0 if sounding else 0.0
        init_check_state(fs, cfg.sounding_check_z if sounding else 0.0)
        if mission is not None:                 # the data load's motor (else the nominal one)
            vm.set_motor(fs, *mission.motor())
        init_thrust_mass_state(fs, STEER_PERIOD_S, cfg.drag_model == "adaptive",
                               cfg.mass_flow == "midpoint",
                               residual_hypothesis=cfg.residual_hypothesis,
                               **(mission.drag_prior() if mission is not None else {}))
        # load relief: the sounding's, or without one the program's relief for a shear not
        # yet seen, its design shear, from the data load (or the option)
        design_shear = 0.0 if sounding else 0.001 * (loaded_shear or cfg.design_shear_per_kft)
        relieved = sounding or design_shear > 0.0
        # with relief the steering's gain is raised, its alpha command runs to
        # fsw.terminal_s_relieved before burnout, its late updates come more often and the
        # alpha estimate's crossover rises with q; without, the thesis's design throughout
        init_alpha_command_state(fs, cfg.kst_scale * (cfg.kst_scale_relieved if relieved
                                                      else 1.0),
                                 cfg.qalpha_limit_deg_psf, T_KICK_S,
                                 FADE_S if cfg.transitions == "bumpless" else 0.0,
                                 cfg.terminal_s_relieved if relieved else T_GO_ZERO_S)
        fs[S.AC_QA_BUDGET] = cfg.qalpha_budget_deg_psf
        fs[S.AC_FF_LEAD] = cfg.wind_feedforward_s
        fs[S.AC_RELIEF_LAG] = relief_lag_s(self.wind_tab, cfg.wind_feedforward_s)
        fs[S.AC_DESIGN_SHEAR] = design_shear
        fs[S.AE_XOVER_SCALE] = cfg.crossover_scale_relieved if relieved else 1.0
        if self.predictive:
            init_predictive_state(fs, cfg, relieved=relieved, sounding=sounding)
            if fs[S.PS_AIR_PATH] != 0.0:
                # the path of zero air-relative alpha through the sounding (fsw.wind_path):
                # the kick ends where that path, not the calm one, reaches Q_desired
                self.kick_tab = offset_kick_table(
                    self.kick_t_s, self.kick_tab,
                    wind_kick_offset(ref, self.wind_tab, cfg.q_desired_psf))
        else:
            fs[S.GAMMA_P] = math.nan
            fs[S.LAW_K:S.LAW_K + 3] = ((ref.gamma_kickf, ref.log_slope, 0.0)
                                       if cfg.steering == "logarithmic" else
                                       (ref.gamma_kickf, ref.exp_gamma_cmdf, ref.exp_ks))
        self.upd_log = S.new_update_log()
        self._updates: list[PredictiveUpdate] = []
        self.cv = S.new_cycle_values()
        self.tlm_row = np.full(S.N_TLM, math.nan)
        self.tlm_names = tuple(n for n in S.TLM_NAMES
                               if (self.wind_mode or n not in S.TLM_WIND_ONLY)
                               and (sounding or n not in S.TLM_SOUNDING_ONLY)
                               and (self.predictive or n not in S.TLM_PREDICTIVE_ONLY))
        self._tlm_index = [S.TLM_NAMES.index(n) for n in self.tlm_names]
        self._sens = np.empty(N_SENSOR_VECTOR)

    def warm_up(self) -> None:
        """Before the clock starts, run every code path a flight takes once, on a throwaway
        instance: numba kernels compile (or load), Python's first calls are paid. A first
        predictive update costs seconds cold, 50 us warm; a cold first step, milliseconds."""
        spare = FlightSoftware(self.cfg, self.mission)
        r = self.ref
        g = vm.G_FPS2
        for k in range(12):                                  # on the pad: kick code paths
            imu = ImuFrame(k * FRAME_PERIOD_NS, (g * 0.01, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0, 0.0)
            nav = NavFrame(k * FRAME_PERIOD_NS, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0,
                           (0.0, math.sqrt(0.5), 0.0, math.sqrt(0.5)))
            spare.step(imu, nav, k)
        c, s_ = math.cos(0.5 * r.gamma_kickf), math.sin(0.5 * r.gamma_kickf)
        vel = (r.v_kick_fps * math.cos(r.gamma_kickf), 0.0, r.v_kick_fps * math.sin(r.gamma_kickf))
        spare.fs[S.LIFTED_OFF] = 1.0
        for k in range(1200, 1212):                          # steering, a predictive update
            imu = ImuFrame(k * FRAME_PERIOD_NS, (1.2, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0, 0.0)
            nav = NavFrame(k * FRAME_PERIOD_NS, (0.0, 0.0, r.alt_kick_ft), vel, r.alt_kick_ft,
                           (0.0, c, 0.0, s_))
            spare.step(imu, nav, k)
        spare.predictive_updates()

    @staticmethod
    def placeholder_kernel_state() -> tuple:
        """Arrays of the types ``kernel_state`` has, without the prelaunch computations: what
        compiling the kernels ahead of a flight needs (``compile_cycle_kernels``)."""
        return (S.new_state(), S.new_cycle_values(), np.zeros(2), np.zeros((1, 2, KT_GAMMA + 2)),
                KC_LOG_SCHEDULE, NO_WIND, S.new_update_log())

    def kernel_state(self) -> tuple:
        """What the kernels take, in one tuple: (fs, cv, kick_t_s, kick_tab, kc_log, wind_tab,
        upd_log), the state vectors updated in place (a fused loop calls the kernels with it;
        it calls ``drain_updates`` when the log is full)."""
        return (self.fs, self.cv, self.kick_t_s, self.kick_tab, self.kc_log, self.wind_tab,
                self.upd_log)

    # ---- the control cycle ---------------------------------------------------------------
    def step(self, imu: ImuFrame, nav: NavFrame, seq: int = -1) -> NozzleCommand:
        self._sens[:] = flatten_sensor(imu, nav)
        pitch, yaw = self.step_vector(self._sens, imu.t_ns * 1e-9)
        return NozzleCommand(seq=seq, t_ns=imu.t_ns, pitch_rad=pitch, yaw_rad=yaw)

    def step_vector(self, sens: np.ndarray, t_s: float) -> tuple[float, float]:
        """One control cycle on a sensor vector (links.messages.SENSOR_FIELDS order) stamped
        ``t_s``: the (pitch, yaw) nozzle command, rad."""
        fs = self.fs
        estimate_cycle(fs, sens, self.cv, t_s, self.wind_tab)
        if steering_due(fs):
            steering_cycle(fs, self.cv, self.kick_tab, self.wind_tab, self.upd_log)
            if update_log_full(fs):
                self.drain_updates()
        control_cycle(fs, self.cv, self.kick_t_s, self.kick_tab, self.kc_log, self.tlm_row)
        return float(self.cv[S.C_CMD]), float(self.cv[S.C_CMD + 1])

    @property
    def tlm(self) -> dict[str, float]:
        """The last cycle's telemetry by name (the names this configuration has)."""
        row = self.tlm_row.tolist()
        return {n: row[i] for n, i in zip(self.tlm_names, self._tlm_index)}

    # ---- the predictive updates, for telemetry ---------------------------------------------
    def drain_updates(self) -> None:
        """The update log's rows since the last drain into the list ``predictive_updates``
        returns; the log's rows are free again."""
        fs = self.fs
        n = int(fs[S.UPD_COUNT] - fs[S.UPD_DRAINED])
        self._updates.extend(PredictiveUpdate(*row) for row in self.upd_log[:n].tolist())
        fs[S.UPD_DRAINED] = fs[S.UPD_COUNT]

    def predictive_updates(self) -> list[PredictiveUpdate]:
        """Every predictive update so far, at its point-A time (none under a fixed law): the
        flight software's own list, which it extends."""
        if self.fs[S.UPD_COUNT] != self.fs[S.UPD_DRAINED]:
            self.drain_updates()
        return self._updates


def compile_cycle_kernels(parts: tuple[str, ...] = ("estimate", "control", "steering")) -> None:
    """Compile (or load) the cycle's kernels for a flight's argument types, without flying:
    ``rtsim compile`` shares them out between two processes (rt_sim/run/flight.py)."""
    fs, cv, kick_t_s, kick_tab, kc_log, wtab, upd_log = FlightSoftware.placeholder_kernel_state()
    args = {"estimate": (estimate_cycle, (fs, np.empty(N_SENSOR_VECTOR), cv, 0.0, wtab)),
            "control": (control_cycle, (fs, cv, kick_t_s, kick_tab, kc_log, np.empty(S.N_TLM))),
            "steering": (steering_cycle, (fs, cv, kick_tab, wtab, upd_log))}
    for part in parts:
        kernel, sample = args[part]
        kernel.compile(tuple(numba.typeof(a) for a in sample))
