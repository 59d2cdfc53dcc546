"""The flight software's memory between cycles and its per-cycle values, as float64 vectors.

The 100 Hz control cycle (navigation angles, vehicle estimate, rate, alpha and wind
estimators, flare-in, control) is numba kernels that read and write these vectors in place, so
a cycle costs a few microseconds and the same kernels serve the flight-software process and the
fused batch loop of fast campaigns (rt_sim/run/fused.py). The 10 Hz steering cycle (thrust-mass
estimator, drag-scale filter, steering law, alpha command) is a kernel on the same vectors too.
Each block below belongs to one module, named beside it; flags are 0.0 / 1.0.
"""
from __future__ import annotations

import numpy as np

from links.messages import TELEMETRY_NAMES

# ---- FS: state carried from cycle to cycle ----------------------------------------------
RATE = 0                 # rate_estimator: (q, r) estimates, rad/s (2)
ACC = 2                  # rate_estimator: model angular accelerations, rad/s^2 (2)
ALPHA = 4                # alpha_estimator: (pitch, yaw) estimates, rad (2)
PATH = 6                 # alpha_estimator: (gamma, chi) of the previous cycle (2)
HAVE_PATH = 8            # alpha_estimator: PATH is set
ALPHA_LF = 9             # alpha_estimator: last low-frequency inputs (2)
WIND = 11                # wind_estimator: (w_x, w_y), ft/s (2)
INTEG = 13               # control: alpha-loop integrators (2)
KC = 15                  # control: the gain in use
CYCLE = 16               # core: control cycles so far
DVX_SUM = 17             # core: IMU x-increments since the last steering cycle, ft/s
LIFTED_OFF = 18          # core
PHASE = 19               # core: PHASE_* below
MASS_EST = 20            # thrust-mass estimator output (written by the steering cycle)
THRUST_EST = 21
GAMMA_C = 22             # steering output, rad
ALPHA_C_TARGET = 23      # latest steering alpha command (2)
ALPHA_C_PREV = 25        # the one before, for the flare-in (2)
FLARE_K = 27             # control cycles since the last steering command
E_BIAS0 = 28             # attitude error at the end of the kick (2)
T_BURNOUT_EST = 30
SPEED_PREV = 31          # speed at the previous steering cycle, ft/s
KICK_THETA_LAUNCH = 32   # launch: measured launch attitude, rad
KICK_SET = 33
GAMMA_P = 34             # predictive steering, mirrored for telemetry
KB = 35
GAMMA_SIM1 = 36
GAMMA_SIM2 = 37
Q1 = 38
Q2 = 39
GAMMA_SIM_A = 40
GAMMA_SIM_B = 41
# configuration, constant through a flight
CA_SCALE = 42
P_SCALE = 43
WIND_MODE = 44           # fsw.estimator_mode == "wind"
AID_CFG = 45             # fsw.true_thrust_mass
THETA_0 = 46             # launch: prelaunch targets
GAMMA_KICKF = 47
KD_EST = 48              # drag_estimator: the factor on the stored drag (1: fixed model)
KICK_ROW = 49            # launch: the kick table's fractional row for the measured launch
KICK_KB_ROW = 50         # launch: the kick table's fractional thrust-level index, for
                         # the thrust level estimated as the pitchover starts
BIAS_ALPHA = 51          # core: 1 when E_bias takes in the alpha estimate (fsw.transitions)
KICK_KB_PITCH = 52       # launch: the thrust level the kick was targeted for at the
                         # pitchover, before any re-targeting (launch.retarget_level)
NOZ_SHAPING = 53         # control: fsw.nozzle_shaping (control.SHAPING_*)
NOZ_SENT = 54            # control: the nozzle command sent last cycle (2)
NOZ_RAW = 56             # control: the controller's output last cycle (2)
ACC_PREV = 58            # rate_estimator: the angular accelerations of the cycle before (2)
_next = 60


def _block(n: int) -> int:
    """The first slot of the next ``n`` (the steering cycle's blocks below, in order)."""
    global _next
    first, _next = _next, _next + n
    return first


# the steering cycle's configuration, constant through a flight (core.FlightSoftware)
STEER_LAW = _block(1)    # core: STEER_* below (fsw.steering)
LAW_K = _block(3)        # fixed_steering: the law's constants
TREND_MODE = _block(1)   # core: TREND_* below (fsw.thrust_trend)
SOUNDING = _block(1)     # core: fsw.wind_dol is a sounding (its air-relative speed's drag)
# thrust_mass: configuration, then state
TM_TS = _block(1)        # the steering period, s
TM_ADAPTIVE = _block(1)  # fsw.drag_model == "adaptive"
TM_MIDPOINT = _block(1)  # fsw.mass_flow == "midpoint"
TM_W_PREV = _block(1)    # body-rate magnitude at the previous steering cycle, rad/s
TM_J_DRAG = _block(1)    # J_k: past drag as d(ln M), per unit KD
TM_ACC = _block(4)       # the last update's A_thrust, A_aero, A_atmo, A_cent, ft/s^2
# drag_estimator: theta = (KB, KG, KD, KH, E), its covariance P (row-major), R, the shape
# residual's per-cycle correlation and process noise; the model check
DE_N = 5
DE_THETA = _block(DE_N)
DE_P = _block(DE_N * DE_N)
DE_R = _block(1)
DE_PHI = _block(1)
DE_Q = _block(1)
DE_N_UPDATES = _block(1)
DE_N_MISFITS = _block(1)
DE_FELL_BACK = _block(1)  # the model was found not to fit: KD is 1 from then on
DE_FALLBACK_T = _block(1)  # ... at this time, s
DE_N_RECENT = _block(1)   # measurements so far (the window below is a ring)
DE_WINDOW = 20            # the model check's window, steering cycles (drag_estimator.GATE_WINDOW)
DE_RECENT = _block(DE_WINDOW)  # misfit (1) or not (0), the latest DE_WINDOW
# ... and its second hypothesis (drag_estimator.py, "A motor the load does not describe"): a
# filter that models a thrust residual the first does not, on the same measurements; the log
# likelihood ratio of the two, and when the second was taken up (nan: not)
DE_ALT_ON = _block(1)     # 1 while the second filter runs beside the first
DE_ALT_THETA = _block(DE_N)
DE_ALT_P = _block(DE_N * DE_N)
DE_ALT_PHI = _block(1)
DE_ALT_Q = _block(1)
DE_LLR = _block(1)        # ln L(second) - ln L(first), summed over the measurements
DE_SWITCH_T = _block(1)   # s
DE_ALT_W = _block(1)      # how far the estimate flown has faded over to the second's, 0 to 1
# predictive: configuration (Sec. 3.3, fsw.*), then state; GAMMA_P above is gamma_p
PS_NSTEER = _block(1)
PS_NSTEER_LATE = _block(1)  # ... once q has passed its maximum (fsw.nsteer_relieved)
PS_Q_MAX = _block(1)        # the largest q seen so far (the flight software's estimate), psf
PS_AIR_PATH = _block(1)     # 1: with a sounding, the path of zero air-relative alpha
PS_COUNT_DELAY = _block(1)
PS_OPTION = _block(1)
PS_ALT_COMP = _block(1)
PS_Q_DES = _block(1)
PS_STEP_S = _block(1)
PS_INTEGRATOR = _block(1)
PS_H_P = _block(1)
PS_K_H = _block(1)
PS_CYCLE = _block(1)        # steering cycles since the first one
PS_INITIALIZED = _block(1)
PS_HAVE_PENDING = _block(1)
PS_PENDING_B = _block(1)    # the cycle of point B
PS_PENDING_DG = _block(1)   # option 2: per-cycle corrections (Eq. 3.4-3.5)
PS_PENDING_DH = _block(1)
PS_PARCEL_LEFT = _block(1)
PS_DG_COR = _block(1)
PS_DH_COR = _block(1)
PS_HAVE_LAST = _block(1)
N_UPD = 13                  # an update's numbers: U_* below
PS_PENDING = _block(N_UPD)  # the update between points A and B
PS_LAST = _block(N_UPD)     # the update applied last (telemetry, Eq. 3.12)
UPD_COUNT = _block(1)       # updates so far, and those taken out of the log (core)
UPD_DRAINED = _block(1)
# alpha_command: configuration, then state
AC_KST_SCALE = _block(1)
AC_QA_LIMIT = _block(1)     # deg psf
AC_T_START = _block(1)
AC_FADE = _block(1)
AC_T_GO_ZERO = _block(1)    # s: alpha_c is zero from this time to go (fsw.terminal_s_relieved)
AC_E_INT = _block(1)
AC_LAST_ERR = _block(1)
AC_LAST_KP = _block(1)
AC_LIMITED = _block(1)
AC_QA_NOW = _block(1)       # deg psf: the limit in force this cycle (load relief: core)
AC_QA_BUDGET = _block(1)    # deg psf: fsw.qalpha_budget_deg_psf (with a sounding)
AC_FF_LEAD = _block(1)      # s: fsw.wind_feedforward_s (with a sounding; 0: none)
AC_RELIEF_LAG = _block(1)   # s: the relief's lag allowance with a sounding (core.relief_lag_s)
AC_TRIM = _block(1)         # the nozzle travel the command may need to trim (0: no such limit)
AC_DESIGN_SHEAR = _block(1)  # 1/s: fsw.design_shear_per_kft / 1000 (without a sounding; 0: none)
AC_FF0 = _block(2)          # rad: the sounding's feed-forward (pitch, yaw) at this steering
AC_FF1 = _block(2)          # cycle and at the next (core.wind_feedforward)
AE_XOVER_SCALE = _block(1)  # alpha_estimator: the crossover's largest factor over its 4 rad/s
#                             as q rises, with relief (fsw.crossover_scale_relieved; 1: none)
# sounding_check: configuration, then state
SC_Z_LIMIT = _block(1)      # ft/s sqrt(s): fsw.sounding_check_z (0: off)
SC_REF = _block(2)          # ft/s: the sounding's wind through the wind estimate's filter
SC_RR = _block(1)           # sum |ref|^2 T
SC_ER = _block(1)           # sum est . ref T
SC_FACTOR = _block(1)       # the factor the sounding's winds are flown times (1: as loaded)
SC_AT = _block(1)           # s: when it was set (nan: not)
# the motor the flight software flies (flight_sw/mission.py: the nominal motor, or the mission
# data load's): its vacuum Isp, its thrust level against the nominal motor (the kick table's
# KB scale), and its (t s, F lbf, m slug) table, MOTOR_ROWS rows at most (vehicle_model.motor)
MOTOR_ROWS = 160
MOTOR_ISP = _block(1)
MOTOR_LEVEL = _block(1)
MOTOR_N = _block(1)
MOTOR_TAB = _block(3 * MOTOR_ROWS)
N_FS = _next

STEER_PREDICTIVE, STEER_LOGARITHMIC, STEER_EXPONENTIAL = 0, 1, 2
STEER_LAWS = ("predictive", "logarithmic", "exponential")      # fsw.steering -> STEER_*
TREND_HOLD, TREND_ADAPTIVE, TREND_ESTIMATED = 0, 1, 2
TREND_MODES = ("hold", "adaptive", "estimated")               # fsw.thrust_trend -> TREND_*

# ---- UPD: one predictive update (predictive.PredictiveUpdate's fields, in order) -----------
U_T_A, U_G1, U_G2, U_Q1, U_Q2, U_H1, U_H2, U_G_A, U_G_B, U_H_B, U_KB, U_K_H, U_T_BO = range(N_UPD)
UPD_CAP = 64                # rows of the update log between two drains (core)

PHASE_PAD, PHASE_KICK, PHASE_STEER, PHASE_TERMINAL = 0, 1, 2, 3
PHASE_NAMES = ("pad", "kick", "steering", "terminal")

# ---- CV: one cycle's values, from the estimate kernel to steering and control -----------
C_T = 0                  # frame stamp, s
C_THETA = 1              # navigation angles (navigation.py)
C_PSI = 2
C_GAMMA = 3
C_GAMMA_ELEV = 4
C_CHI = 5
C_SPEED = 6              # earth-relative, ft/s
C_ALT = 7
C_AIDED = 8              # truth thrust and mass fed (Sec. 7.6)
C_AID_THRUST = 9
C_AID_MASS = 10
C_MASS = 11              # mass and thrust the cycle used
C_THRUST = 12
C_SPEED_AIR = 13
V_MASS = 14              # vehicle estimate (vehicle_estimate.py)
V_FVAC = 15
V_F = 16                 # F' = F - p A
V_QBAR = 17
V_MACH = 18
V_CNA = 19
V_CA = 20
V_LCP = 21
V_LCG = 22
V_LIMU = 23
V_INERTIA = 24
C_RATE = 25              # rate estimates (2)
C_ALPHA = 27             # alpha estimates (2)
C_ALPHA_CMD = 29         # flared-in alpha command (2)
C_CMD = 31               # nozzle command (pitch, yaw), rad (2)
N_CV = 33

# ---- TLM: the telemetry row of a cycle, by name ------------------------------------------
# The names are the link's (links.messages.TELEMETRY_NAMES: one vocabulary for the wire, this
# row, the batch loop and every recording), after the cycle's own time stamp. Each name says
# where its value lives: (FS or CV, slot); a wire name without a slot fails at import.
FS_VEC, CV_VEC = 0, 1
_TLM_SOURCE: dict[str, tuple[int, int]] = {
    "t_s": (CV_VEC, C_T),
    "phase": (FS_VEC, PHASE),
    "gamma_rad": (CV_VEC, C_GAMMA),
    "theta_rad": (CV_VEC, C_THETA),
    "gamma_cmd_rad": (FS_VEC, GAMMA_C),
    "gamma_p_rad": (FS_VEC, GAMMA_P),
    "alpha_est_rad": (CV_VEC, C_ALPHA),
    "alpha_y_est_rad": (CV_VEC, C_ALPHA + 1),
    "alpha_cmd_rad": (CV_VEC, C_ALPHA_CMD),
    "rate_q_est_rps": (CV_VEC, C_RATE),
    "rate_r_est_rps": (CV_VEC, C_RATE + 1),
    "nozzle_cmd_pitch_rad": (CV_VEC, C_CMD),
    "nozzle_cmd_yaw_rad": (CV_VEC, C_CMD + 1),
    "thrust_est_lbf": (FS_VEC, THRUST_EST),
    "mass_est_slug": (FS_VEC, MASS_EST),
    "qbar_est_psf": (CV_VEC, V_QBAR),
    "kc": (FS_VEC, KC),
    "t_burnout_est_s": (FS_VEC, T_BURNOUT_EST),
    "kb": (FS_VEC, KB),
    "gamma_sim1_rad": (FS_VEC, GAMMA_SIM1),
    "gamma_sim2_rad": (FS_VEC, GAMMA_SIM2),
    "q1_psf": (FS_VEC, Q1),
    "q2_psf": (FS_VEC, Q2),
    "gamma_sim_a_rad": (FS_VEC, GAMMA_SIM_A),
    "gamma_sim_b_rad": (FS_VEC, GAMMA_SIM_B),
    "drag_scale_est": (FS_VEC, KD_EST),
    "wind_x_est_fps": (FS_VEC, WIND),
    "wind_y_est_fps": (FS_VEC, WIND + 1),
    "sounding_factor": (FS_VEC, SC_FACTOR),
}
TLM_NAMES: tuple[str, ...] = ("t_s", *TELEMETRY_NAMES)
N_TLM = len(TLM_NAMES)
TLM_FROM_CV = np.array([_TLM_SOURCE[n][0] == CV_VEC for n in TLM_NAMES])
TLM_SLOT = np.array([_TLM_SOURCE[n][1] for n in TLM_NAMES], dtype=np.int64)
if set(_TLM_SOURCE) != set(TLM_NAMES):
    raise ImportError(f"telemetry slots without a name: {sorted(set(_TLM_SOURCE) - set(TLM_NAMES))}")
# names that mean something only with the wind estimator, or with predictive steering
TLM_WIND_ONLY = frozenset({"wind_x_est_fps", "wind_y_est_fps"})
TLM_SOUNDING_ONLY = frozenset({"sounding_factor"})
TLM_PREDICTIVE_ONLY = frozenset({"gamma_p_rad", "gamma_sim1_rad", "gamma_sim2_rad", "q1_psf",
                                 "q2_psf", "gamma_sim_a_rad", "gamma_sim_b_rad", "kb"})


def new_state() -> np.ndarray:
    return np.zeros(N_FS)


def new_cycle_values() -> np.ndarray:
    return np.zeros(N_CV)


def new_update_log() -> np.ndarray:
    """UPD_CAP predictive updates (U_* columns) between two drains (core.FlightSoftware)."""
    return np.zeros((UPD_CAP, N_UPD))
