"""The truth plant kernel: 6-DOF rigid body, nozzle actuator, aero, thrust, pad, IMU integrals.

Pure numba functions of (state, commands, time, parameters, tables). No clocks, no I/O.

Model (docs/REFERENCE.md, "The truth plant's equations of motion", with the thesis's Eqs. 2.1,
B.5, B.7-B.12, D.6, D.8): flat, non-rotating earth, constant g. Forces in body axes (FRD, see
links/messages.py): delivered thrust F' = F - p A (Eq. B.5) along the deflected nozzle at the
hinge (station 0); axial force q S CA(M); normal force q S CN_alpha(M) alpha_t at the centre of
pressure, opposing the air-relative cross-flow; gravity. Roll is held by an ideal roll
autopilot (p = 0). Pitch and yaw inertia I = k m L^2 / 12 (k = 1 but for a dispersed
vehicle), CG linear in propellant burned. The thrust points along the nozzle's position plus
a fixed misalignment (0 but for a dispersed actuator).
The vehicle sits on the pad, held, until the delivered thrust along its axis exceeds the weight
component along it; it then slides along a launch rail (no rotation, motion along the launch
attitude) for ``P_RAIL_FT`` before free flight, so a tilted launch leaves at its launch angle.

Integration: RK4 at the parameter vector's step, 2.5 ms unless a scenario sets
``plant.step_ms``: four steps per 10 ms frame. The command answering frame k acts from t_k + 5 ms
(the thesis's computational delay), so the first half of a frame's steps use the previous
command and the second half the new one; the switch falls on a step boundary (every allowed
step divides 5 ms), which keeps the integration exact with respect to when a command arrived.
docs/REFERENCE.md, "Integration step", has the convergence study behind the default.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from links.jit import KERNEL
from links.messages import COMMAND_DELAY_NS, FRAME_PERIOD_NS
from rt_sim.plant.actuator import actuator_accel, clamp_actuator
from rt_sim.plant.atmosphere import atmosphere
from rt_sim.plant.thrust import thrust_mass_at
from rt_sim.plant.wind import wind_vector_fps

# ---- state vector layout -------------------------------------------------------------
S_POS = 0          # earth-frame position, ft (3)
S_VEL = 3          # earth-relative velocity, ft/s (3)
S_QUAT = 6         # body-to-earth quaternion (w, x, y, z)
S_OMEGA = 10       # body rates p, q, r, rad/s
S_DP = 13          # nozzle pitch deflection, rad, and its rate
S_DY = 15          # nozzle yaw deflection, rad, and its rate
S_DV = 17          # IMU delta-V accumulated over the current frame, body axes, ft/s (3)
S_DTH = 20         # IMU delta-theta accumulated over the current frame, rad (3)
S_RELEASED = 23    # 0 held on the pad, 1 on the launch rail, 2 free flight
N_STATE = 24

# ---- parameter vector layout ---------------------------------------------------------
P_S = 0
P_A_EXIT = 1
P_LENGTH = 2
P_XCG0 = 3
P_XCG1 = 4
P_XIMU = 5
P_M0 = 6
P_MF = 7
P_G = 8
P_WN = 9
P_ZETA = 10
P_POS_LIM = 11
P_RATE_LIM = 12
P_WIND_X = 13      # the wind table's factors on x and y (rt_sim/plant/wind.py); z unused (3)
P_VACUUM = 16      # 1: no atmosphere at all (tests)
P_SLAVE = 17       # 1: body axis slaved to the air-relative velocity, zero alpha (tests)
P_RAIL_FT = 18     # launch rail length: motion constrained along the launch attitude
P_BIAS_P = 19      # nozzle misalignment, pitch and yaw, rad: the thrust's direction is the
P_BIAS_Y = 20      # actuator's position plus it (actuator.bias_*_deg)
P_INERTIA_K = 21   # factor on the pitch and yaw inertia m L^2 / 12 (mass.inertia_scale)
P_STEP_S = 22      # RK4 step, s: divides the 5 ms command delay (plant.step_ms)
N_PARAM = 23

# ---- sensor output layout (one frame) -------------------------------------------------
O_DV = 0           # delta-V, body, ft/s (3)
O_DTH = 3          # delta-theta, body, rad (3)
O_NOZ_P = 6        # nozzle pickoffs, rad
O_NOZ_Y = 7
O_POS = 8          # nav position, ft (3)
O_VEL = 11         # nav earth-relative velocity, ft/s (3)
O_ALT = 14
O_QUAT = 15        # (4)
N_SENSOR = 19

# ---- truth output layout (one frame, for logs and summaries) ---------------------------
T_ALT = 0
T_DOWNRANGE = 1
T_CROSSRANGE = 2
T_VEL = 3          # earth-relative speed, ft/s
T_GAMMA = 4        # pitch-plane flight path angle, earth-relative, rad
T_THETA = 5        # pitch-plane attitude of the body axis, rad
T_VAIR = 6
T_MACH = 7
T_QBAR = 8         # dynamic pressure, psf
T_ALPHA = 9        # air-relative angle of attack atan2(w, u), rad
T_BETA = 10        # air-relative sideslip asin(v / V), rad
T_ALPHA_TOT = 11   # total angle of attack, rad
T_QALPHA = 12      # q * alpha_total, deg psf
T_FVAC = 13        # vacuum thrust, lbf
T_FDEL = 14        # delivered thrust F - p A, lbf
T_MASS = 15        # slug
T_WIND = 16        # horizontal wind speed, ft/s
T_XCG = 17
T_RATE_Q = 18      # body pitch rate, rad/s
T_RATE_R = 19      # body yaw rate, rad/s
T_NOZ_P = 20
T_NOZ_Y = 21
T_RHO = 22
T_PRESS = 23
T_PSI = 24         # heading of the body axis out of the pitch plane, rad
# the velocity's elevation above the horizontal, rad: the flight path angle the steering holds
# (flight_sw/navigation.py gamma_elev); below T_GAMMA when the velocity leaves the pitch plane
# (a cross wind's drift); counted past 90 deg beyond vertical, as T_GAMMA is
T_GAMMA_ELEV = 25
N_TRUTH = 26

TRUTH_NAMES = (
    "alt_ft", "downrange_ft", "crossrange_ft", "vel_fps", "gamma_rad", "theta_rad",
    "vair_fps", "mach", "qbar_psf", "alpha_rad", "beta_rad", "alpha_total_rad",
    "qalpha_deg_psf", "thrust_vac_lbf", "thrust_delivered_lbf", "mass_slug", "wind_fps",
    "xcg_ft", "rate_q_rps", "rate_r_rps", "nozzle_pitch_rad", "nozzle_yaw_rad",
    "rho_slug_ft3", "pressure_psf", "psi_rad",
)


@njit(**KERNEL, inline='always')
def _interp(tab, x):
    """Piecewise-linear lookup in an (n, 2) table, held constant beyond its ends."""
    n = tab.shape[0]
    if x <= tab[0, 0]:
        return tab[0, 1]
    if x >= tab[n - 1, 0]:
        return tab[n - 1, 1]
    i = 1
    while tab[i, 0] < x:
        i += 1
    x0 = tab[i - 1, 0]
    f = (x - x0) / (tab[i, 0] - x0)
    return tab[i - 1, 1] + f * (tab[i, 1] - tab[i - 1, 1])


@njit(**KERNEL, inline='always')
def _rot(x):
    """Direction cosine matrix body -> earth of the state's quaternion, as 9 scalars (row major).

    Scalars rather than an array: this runs 40 times a frame and a heap allocation per call
    would cost more than the arithmetic.
    """
    w, a, b, c = x[S_QUAT], x[S_QUAT + 1], x[S_QUAT + 2], x[S_QUAT + 3]
    return (1.0 - 2.0 * (b * b + c * c), 2.0 * (a * b - w * c), 2.0 * (a * c + w * b),
            2.0 * (a * b + w * c), 1.0 - 2.0 * (a * a + c * c), 2.0 * (b * c - w * a),
            2.0 * (a * c - w * b), 2.0 * (b * c + w * a), 1.0 - 2.0 * (a * a + b * b))


@njit(**KERNEL)
def initial_quaternion(theta_rad):
    """Body->earth quaternion of a vehicle pitched theta above downrange, wings level.

    Body FRD at theta = 0 is earth (x, y, z) rotated 180 deg about x; pitching up is then a
    positive rotation about body y.
    """
    c = math.cos(0.5 * theta_rad)
    s = math.sin(0.5 * theta_rad)
    # (0, 1, 0, 0) * (c, 0, s, 0)
    return np.array([0.0, c, 0.0, s])


@njit(**KERNEL, inline='always')
def _loads(t, x, P, thrust_tab, wind_tab, ca_tab, cn_tab, xcp_tab):
    """Body-axis force (lbf) and pitch/yaw moments (lbf ft), with the quantities behind them."""
    f_vac, m = thrust_mass_at(thrust_tab, t)
    alt = x[S_POS + 2]
    if P[P_VACUUM] > 0.0:
        rho = 0.0
        press = 0.0
        sound = 1116.45
    else:
        rho, press, _temp, sound = atmosphere(alt)
    wcx, wcy = wind_vector_fps(wind_tab, alt)
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = _rot(x)
    wx = wcx * P[P_WIND_X]
    wy = wcy * P[P_WIND_X + 1]
    wind = math.sqrt(wx * wx + wy * wy)
    vax = x[S_VEL] - wx
    vay = x[S_VEL + 1] - wy
    vaz = x[S_VEL + 2]
    # air-relative velocity in body axes: R^T v
    u = r00 * vax + r10 * vay + r20 * vaz
    v = r01 * vax + r11 * vay + r21 * vaz
    w = r02 * vax + r12 * vay + r22 * vaz
    vair = math.sqrt(u * u + v * v + w * w)
    mach = vair / sound
    qbar = 0.5 * rho * vair * vair
    vperp = math.sqrt(v * v + w * w)
    alpha_t = math.atan2(vperp, u)
    ca = _interp(ca_tab, mach)
    cn = _interp(cn_tab, mach)
    xcp = _interp(xcp_tab, mach)

    f_del = f_vac - press * P[P_A_EXIT]
    if f_del < 0.0:
        f_del = 0.0   # no thrust, no back-pressure "thrust": base drag is not modelled
    dp = x[S_DP] + P[P_BIAS_P]
    dy = x[S_DY] + P[P_BIAS_Y]
    tx = f_del * math.cos(dp) * math.cos(dy)
    ty = -f_del * math.sin(dy)
    tz = f_del * math.sin(dp) * math.cos(dy)

    s = P[P_S]
    fa = -qbar * s * ca
    fny = 0.0
    fnz = 0.0
    if vperp > 1e-9:
        fn = qbar * s * cn * alpha_t
        fny = -fn * v / vperp
        fnz = -fn * w / vperp
    fx = tx + fa
    fy = ty + fny
    fz = tz + fnz

    burned = (P[P_M0] - m) / (P[P_M0] - P[P_MF])
    xcg = P[P_XCG0] + (P[P_XCG1] - P[P_XCG0]) * burned
    inertia = P[P_INERTIA_K] * m * P[P_LENGTH] * P[P_LENGTH] / 12.0
    # r x F for r = (rx, 0, 0): (0, -rx Fz, rx Fy); hinge at station 0, CP at xcp.
    rh = -xcg
    rc = xcp - xcg
    my = -rh * tz - rc * fnz
    mz = rh * ty + rc * fny
    return (fx, fy, fz, my, mz, m, inertia, xcg, f_vac, f_del, rho, press, mach, qbar,
            alpha_t, u, v, w, vair, wind)


# Not inline='always' here nor in the models it calls (actuator, atmosphere, thrust, wind):
# numba's own inlining copies the whole evaluation into each of RK4's four stages, and the
# first compile took 32 s instead of 10. LLVM inlines what pays; the frame is 2 % slower.
@njit(**KERNEL)
def _derivatives(t, x, cmd_p, cmd_y, P, thrust_tab, wind_tab, ca_tab, cn_tab, xcp_tab, dx):
    (fx, fy, fz, my, mz, m, inertia, xcg, _fv, _fd, _rho, _p, _mach, _qb, _at, _u, _v, _w,
     _va, _wind) = _loads(t, x, P, thrust_tab, wind_tab, ca_tab, cn_tab, xcp_tab)
    g = P[P_G]
    q0, q1, q2, q3 = x[S_QUAT], x[S_QUAT + 1], x[S_QUAT + 2], x[S_QUAT + 3]
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = _rot(x)

    dx[S_DP] = x[S_DP + 1]
    dx[S_DP + 1] = actuator_accel(x[S_DP], x[S_DP + 1], cmd_p, P[P_WN], P[P_ZETA],
                                  P[P_POS_LIM], P[P_RATE_LIM])
    dx[S_DY] = x[S_DY + 1]
    dx[S_DY + 1] = actuator_accel(x[S_DY], x[S_DY + 1], cmd_y, P[P_WN], P[P_ZETA],
                                  P[P_POS_LIM], P[P_RATE_LIM])
    dx[S_RELEASED] = 0.0          # a flag, switched between steps by _check_release

    if x[S_RELEASED] < 0.5:
        # Held on the pad: at rest, the IMU senses the pad's reaction, +g up.
        for i in range(S_DP):
            dx[i] = 0.0
        dx[S_DV] = r20 * g
        dx[S_DV + 1] = r21 * g
        dx[S_DV + 2] = r22 * g
        dx[S_DTH] = 0.0
        dx[S_DTH + 1] = 0.0
        dx[S_DTH + 2] = 0.0
        return

    if x[S_RELEASED] < 1.5:
        # On the rail: acceleration along the body axis only, no rotation.
        ax = r00 * fx + r01 * fy + r02 * fz
        ay = r10 * fx + r11 * fy + r12 * fz
        az = r20 * fx + r21 * fy + r22 * fz - m * g
        along = (ax * r00 + ay * r10 + az * r20) / m
        for i in range(3):
            dx[S_POS + i] = x[S_VEL + i]
        dx[S_VEL] = along * r00
        dx[S_VEL + 1] = along * r10
        dx[S_VEL + 2] = along * r20
        for i in range(S_QUAT, S_DP):
            dx[i] = 0.0
        # specific force = acceleration minus gravity, in body axes
        sx = dx[S_VEL]
        sy = dx[S_VEL + 1]
        sz = dx[S_VEL + 2] + g
        dx[S_DV] = r00 * sx + r10 * sy + r20 * sz
        dx[S_DV + 1] = r01 * sx + r11 * sy + r21 * sz
        dx[S_DV + 2] = r02 * sx + r12 * sy + r22 * sz
        dx[S_DTH] = 0.0
        dx[S_DTH + 1] = 0.0
        dx[S_DTH + 2] = 0.0
        return

    p = 0.0                       # ideal roll autopilot
    q = x[S_OMEGA + 1]
    rr = x[S_OMEGA + 2]
    for i in range(3):
        dx[S_POS + i] = x[S_VEL + i]
    inv_m = 1.0 / m
    dx[S_VEL] = (r00 * fx + r01 * fy + r02 * fz) * inv_m
    dx[S_VEL + 1] = (r10 * fx + r11 * fy + r12 * fz) * inv_m
    dx[S_VEL + 2] = (r20 * fx + r21 * fy + r22 * fz) * inv_m - g
    dx[S_QUAT] = -0.5 * (q1 * p + q2 * q + q3 * rr)
    dx[S_QUAT + 1] = 0.5 * (q0 * p + q2 * rr - q3 * q)
    dx[S_QUAT + 2] = 0.5 * (q0 * q + q3 * p - q1 * rr)
    dx[S_QUAT + 3] = 0.5 * (q0 * rr + q1 * q - q2 * p)
    # Axisymmetric with p = 0: the gyroscopic term vanishes; I' omega (mass-loss) neglected.
    qd = my / inertia
    rd = mz / inertia
    dx[S_OMEGA] = 0.0
    dx[S_OMEGA + 1] = qd
    dx[S_OMEGA + 2] = rd
    # Specific force at the IMU: f_cg + omega' x l + omega x (omega x l), l = (x_imu - x_cg) x.
    lx = P[P_XIMU] - xcg
    # omega x l = (0, rr*lx, -q*lx); omega x (omega x l) = (-(q*q + rr*rr)*lx, 0, 0) for p = 0
    dx[S_DV] = fx * inv_m - (q * q + rr * rr) * lx
    dx[S_DV + 1] = fy * inv_m + rd * lx
    dx[S_DV + 2] = fz * inv_m - qd * lx
    dx[S_DTH] = p
    dx[S_DTH + 1] = q
    dx[S_DTH + 2] = rr


@njit(**KERNEL)
def _rk4_step(t, x, h, cmd_p, cmd_y, P, thrust_tab, wind_tab, ca_tab, cn_tab, xcp_tab,
              k1, k2, k3, k4, tmp):
    n = x.shape[0]
    _derivatives(t, x, cmd_p, cmd_y, P, thrust_tab, wind_tab, ca_tab, cn_tab, xcp_tab, k1)
    for i in range(n):
        tmp[i] = x[i] + 0.5 * h * k1[i]
    _derivatives(t + 0.5 * h, tmp, cmd_p, cmd_y, P, thrust_tab, wind_tab, ca_tab, cn_tab,
                 xcp_tab, k2)
    for i in range(n):
        tmp[i] = x[i] + 0.5 * h * k2[i]
    _derivatives(t + 0.5 * h, tmp, cmd_p, cmd_y, P, thrust_tab, wind_tab, ca_tab, cn_tab,
                 xcp_tab, k3)
    for i in range(n):
        tmp[i] = x[i] + h * k3[i]
    _derivatives(t + h, tmp, cmd_p, cmd_y, P, thrust_tab, wind_tab, ca_tab, cn_tab, xcp_tab,
                 k4)
    for i in range(n):
        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    qn = math.sqrt(x[S_QUAT] ** 2 + x[S_QUAT + 1] ** 2 + x[S_QUAT + 2] ** 2 + x[S_QUAT + 3] ** 2)
    for i in range(4):
        x[S_QUAT + i] /= qn
    if P[P_SLAVE] > 0.0 and x[S_RELEASED] >= 0.5:
        _slave_to_velocity(t + h, x, wind_tab, P)
    x[S_DP], x[S_DP + 1] = clamp_actuator(x[S_DP], x[S_DP + 1], P[P_POS_LIM], P[P_RATE_LIM])
    x[S_DY], x[S_DY + 1] = clamp_actuator(x[S_DY], x[S_DY + 1], P[P_POS_LIM], P[P_RATE_LIM])


@njit(**KERNEL)
def _slave_to_velocity(t, x, wind_tab, P):
    """Zero-alpha reference flight (Appendix B): point the body axis along the air-relative
    velocity in the pitch plane, no body rate."""
    wcx, _wcy = wind_vector_fps(wind_tab, x[S_POS + 2])
    vax = x[S_VEL] - wcx * P[P_WIND_X]
    vaz = x[S_VEL + 2]
    q = initial_quaternion(math.atan2(vaz, vax))
    for i in range(4):
        x[S_QUAT + i] = q[i]
    x[S_OMEGA + 1] = 0.0
    x[S_OMEGA + 2] = 0.0


@njit(**KERNEL)
def _check_release(t, x, P, thrust_tab):
    """Pad -> rail when thrust along the axis beats the weight along it; rail -> free at its end."""
    if x[S_RELEASED] >= 1.5:
        return
    if x[S_RELEASED] >= 0.5:
        d = math.sqrt(x[S_POS] ** 2 + x[S_POS + 1] ** 2 + x[S_POS + 2] ** 2)
        if d >= P[P_RAIL_FT]:
            x[S_RELEASED] = 2.0
        return
    f_vac, m = thrust_mass_at(thrust_tab, t)
    press = 0.0
    if P[P_VACUUM] <= 0.0:
        _rho, press, _temp, _a = atmosphere(x[S_POS + 2])
    r00, _a1, _a2, _b0, _b1, _b2, r20, _c1, _c2 = _rot(x)
    if f_vac > 0.0 and f_vac - press * P[P_A_EXIT] > m * P[P_G] * r20:
        x[S_RELEASED] = 1.0 if P[P_RAIL_FT] > 0.0 else 2.0


@njit(**KERNEL)
def truth_outputs(t, x, P, thrust_tab, wind_tab, ca_tab, cn_tab, xcp_tab, out):
    """Fill ``out`` (N_TRUTH) with the truth quantities at time t."""
    (_fx, _fy, _fz, _my, _mz, m, _inertia, xcg, f_vac, f_del, rho, press, mach, qbar,
     alpha_t, u, v, w, vair, wind) = _loads(t, x, P, thrust_tab, wind_tab, ca_tab, cn_tab,
                                            xcp_tab)
    r00, _r01, _r02, r10, _r11, _r12, r20, _r21, _r22 = _rot(x)
    vx, vy, vz = x[S_VEL], x[S_VEL + 1], x[S_VEL + 2]
    out[T_ALT] = x[S_POS + 2]
    out[T_DOWNRANGE] = x[S_POS]
    out[T_CROSSRANGE] = x[S_POS + 1]
    out[T_VEL] = math.sqrt(vx * vx + vy * vy + vz * vz)
    out[T_GAMMA] = math.atan2(vz, vx) if (abs(vx) + abs(vz)) > 0.0 else math.atan2(r20, r00)
    horiz = math.sqrt(vx * vx + vy * vy)
    out[T_GAMMA_ELEV] = (math.atan2(vz, horiz if vx >= 0.0 else -horiz)
                         if (horiz + abs(vz)) > 0.0 else out[T_GAMMA])
    out[T_THETA] = math.atan2(r20, r00)
    out[T_PSI] = math.asin(max(-1.0, min(1.0, r10)))
    out[T_VAIR] = vair
    out[T_MACH] = mach
    out[T_QBAR] = qbar
    out[T_ALPHA] = math.atan2(w, u) if vair > 1e-9 else 0.0
    out[T_BETA] = math.asin(v / vair) if vair > 1e-9 else 0.0
    out[T_ALPHA_TOT] = alpha_t if vair > 1e-9 else 0.0
    out[T_QALPHA] = qbar * math.degrees(out[T_ALPHA_TOT])
    out[T_FVAC] = f_vac
    out[T_FDEL] = f_del
    out[T_MASS] = m
    out[T_WIND] = wind
    out[T_XCG] = xcg
    out[T_RATE_Q] = x[S_OMEGA + 1]
    out[T_RATE_R] = x[S_OMEGA + 2]
    out[T_NOZ_P] = x[S_DP]
    out[T_NOZ_Y] = x[S_DY]
    out[T_RHO] = rho
    out[T_PRESS] = press


@njit(**KERNEL)
def frame_steps(h):
    """RK4 steps of h seconds in one frame, and of them those before the command delay."""
    return int(round(FRAME_PERIOD_NS * 1e-9 / h)), int(round(COMMAND_DELAY_NS * 1e-9 / h))


@njit(**KERNEL)
def plant_frame(state, frame_index, cmd_prev, cmd_new, P, thrust_tab, wind_tab, ca_tab,
                cn_tab, xcp_tab):
    """Advance the plant one 10 ms frame, from t_k = frame_index * 10 ms to t_{k+1}.

    ``cmd_prev`` (pitch, yaw) acts on [t_k, t_k + 5 ms), ``cmd_new`` on [t_k + 5 ms, t_{k+1}).
    Returns (new_state, sensor_out[N_SENSOR], truth_out[N_TRUTH]), all stamped t_{k+1}; the
    input state is not modified.
    """
    x = state.copy()
    truth = np.empty(N_TRUTH)
    advance_frame(x, frame_index, cmd_prev, cmd_new, P, thrust_tab, wind_tab, ca_tab, cn_tab,
                  xcp_tab, np.empty((5, x.shape[0])), truth)
    return x, sensor_outputs(x), truth


@njit(**KERNEL)
def advance_frame(x, frame_index, cmd_prev, cmd_new, P, thrust_tab, wind_tab, ca_tab, cn_tab,
                  xcp_tab, work, truth):
    """``plant_frame`` in place, for a loop that keeps its buffers (rt_sim/run/fused.py): the
    state ``x`` advanced, ``truth`` (N_TRUTH) filled; ``work`` is (5, N_STATE) scratch. The
    same arithmetic in the same order, so the two are bit-identical; it allocates nothing
    (four allocations a frame were ~4 % of one)."""
    for i in range(3):
        x[S_DV + i] = 0.0
        x[S_DTH + i] = 0.0
    k1, k2, k3, k4, tmp = work[0], work[1], work[2], work[3], work[4]
    h = P[P_STEP_S]
    steps, delay_steps = frame_steps(h)
    base = frame_index * steps
    for i in range(steps):
        t = (base + i) * h
        _check_release(t, x, P, thrust_tab)
        if i < delay_steps:
            cp, cy = cmd_prev[0], cmd_prev[1]
        else:
            cp, cy = cmd_new[0], cmd_new[1]
        _rk4_step(t, x, h, cp, cy, P, thrust_tab, wind_tab, ca_tab, cn_tab, xcp_tab,
                  k1, k2, k3, k4, tmp)
    t_end = (base + steps) * h
    truth_outputs(t_end, x, P, thrust_tab, wind_tab, ca_tab, cn_tab, xcp_tab, truth)


@njit(**KERNEL)
def below_ground(truth):
    """Has the vehicle hit the ground by the end of this frame (a truth row)? The pad is at
    altitude 0 and the vehicle sits on it at exactly 0 until it lifts off, so any altitude
    below 0 is ground impact. False for a row of NaN (a replay has no truth)."""
    return truth[T_ALT] < 0.0


@njit(**KERNEL)
def sensor_outputs(x):
    """Ideal sensor frame from a state whose IMU accumulators cover the last frame."""
    out = np.empty(N_SENSOR)
    sensor_outputs_into(x, out)
    return out


@njit(**KERNEL)
def sensor_outputs_into(x, out):
    """``sensor_outputs`` into ``out`` (N_SENSOR)."""
    for i in range(3):
        out[O_DV + i] = x[S_DV + i]
        out[O_DTH + i] = x[S_DTH + i]
        out[O_POS + i] = x[S_POS + i]
        out[O_VEL + i] = x[S_VEL + i]
    out[O_NOZ_P] = x[S_DP]
    out[O_NOZ_Y] = x[S_DY]
    out[O_ALT] = x[S_POS + 2]
    for i in range(4):
        out[O_QUAT + i] = x[S_QUAT + i]


@njit(**KERNEL)
def fly_fixed_nozzle(state0, n_frames, cmd, P, thrust_tab, wind_tab, ca_tab, cn_tab, xcp_tab):
    """Open-loop flight with a constant nozzle command; returns the truth history.

    Used by the benchmark and tests; the closed loop lives in rt_sim/run/loop.py.
    """
    hist = np.empty((n_frames, N_TRUTH))
    x = state0.copy()
    work = np.empty((5, x.shape[0]))
    for k in range(n_frames):
        advance_frame(x, k, cmd, cmd, P, thrust_tab, wind_tab, ca_tab, cn_tab, xcp_tab, work,
                      hist[k])
    return x, hist
