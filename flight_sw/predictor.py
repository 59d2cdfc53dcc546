"""The predictive steering's in-flight vehicle simulation: zero-alpha flight to burnout.

Sec. 3.4: from the current (V, gamma, H, m) integrate

    dV/dt     = (F - p A)/m - S q CA / m - g sin(gamma)      (Eq. 3.13)
    dgamma/dt = -(g / V) cos(gamma)                          (Eq. 3.14)
    dH/dt     = V sin(gamma)                                 (Eq. 3.15)
    dm/dt     = -F / (Isp g)                                 (Eq. 3.16)

with the flight software's functionalizations of p, rho and CA, and the thrust from the stored
nominal table scaled by KB = F_est / F_nom(M_est) (Eq. 3.17-3.18), its times re-derived by
Eq. A.7 (``scaled_table``). Integrators (Sec. 7.1): RK4 (Eq. 7.2), rectangular / modified
Euler (Eq. 7.3) and simplified rectangular / Euler (Eq. 7.4), fixed step, the last step cut to
land on burnout. All numba; one call integrates one trajectory.

With a day-of-launch sounding (``wtab``, flight_sw/wind_dol.py; NO_WIND: the equations above
exactly) q and CA take the air-relative speed, the drag is projected on the path, and the Q
at burnout is the air-relative one. The path is the one the steering holds (fsw.wind_path):

* ``air_path`` (``air``, the default): zero *air-relative* alpha and sideslip through the
  measured wind (``_air_deriv``). The body, the thrust and the drag lie along the
  air-relative velocity, so (F' - D) acts along its direction:
  - in the vertical plane of the heading the wind turns it by eps = atan(w_par sin(gamma) /
    (V - w_par cos(gamma))) from the earth-relative velocity, w_par the wind along the
    heading, and the path turns by (F' - D) sin(eps) / (m V) on top of gravity
    (``wind_turn``): a tail wind lofts it, a head wind bends it down (thesis99 at 90 deg: max
    q-alpha 6,330 -> 3,221 deg psf in a tail wind, docs/gnc.md);
  - across it, the wind across the heading pushes the velocity upwind: the heading chi turns
    at -(F' - D) w_perp / (|V_air| m V cos(gamma)), and the cross wind then meets the path
    partly as a head wind, which bends it down (the thesis99 cross wind: heading -15 deg at
    burnout, max q-alpha 4,299 -> 2,165 deg psf with the drag and the lead in the heading);
  so the steady wind puts no alpha on the vehicle. In calm air it is Eq. 3.13-3.16;
* otherwise zero *earth-relative* alpha, Eq. 3.14 as written: holding it in a wind takes the
  air-relative alpha that cancels the wind's turn, about eps (F' - D) / (F' + q S CN_alpha).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from flight_sw.wind_dol import air_relative, ambient_psf, heading_wind, wind_at
from flight_sw.vehicle_model import (G_FPS2, NOZZLE_AREA_FT2, REF_AREA_FT2, ca_est, density_est,
                                     fraction_burned_on, interp, thrust_at_mass)
from links.jit import KERNEL

RK4 = 0
# A forecast reaches burnout within the burn: a thrust estimate near zero would give a table
# whose times run to 1e13 s (Eq. A.7 divides by the thrust), and the integration would not end
MAX_FORECAST_S = 120.0
MODIFIED_EULER = 1
EULER = 2
INTEGRATORS = {"rk4": RK4, "modified_euler": MODIFIED_EULER, "euler": EULER}


@njit(**KERNEL)
def scaled_table(nom_tab, m_est, kb, kg, isp_s):
    """Thrust table from the current point on: rows (tau s from now, F lbf, m slug).

    The first row is the current estimated mass with KB F_nom(M_est) (Eq. 3.17-3.18); the
    remaining rows are the stored mass points below M_est with their thrusts times the ratio
    KB + KG (x_i - x_est), and times from Eq. A.7, t_i = t_{i-1} + 2 g Isp (m_{i-1} - m_i) /
    (F_{i-1} + F_i). x is the fraction burned, (M0 - m) / (M0 - Mf) (Eq. A.8), and KG the
    estimated thrust gradient per unit of it (drag_estimator.py, fsw.thrust_trend); KG = 0
    holds the current ratio to burnout, as the thesis does. ``nom_tab`` is the motor the flight
    software flies (the stored nominal one, or the mission data load's: flight_sw/mission.py)
    and ``isp_s`` its vacuum Isp.
    """
    n = nom_tab.shape[0]
    first = n
    for i in range(n):
        if nom_tab[i, 2] < m_est:
            first = i
            break
    rows = 1 + (n - first)
    out = np.empty((rows, 3))
    out[0, 0] = 0.0
    out[0, 1] = kb * thrust_at_mass(nom_tab, isp_s, m_est)
    out[0, 2] = m_est
    x_est = fraction_burned_on(nom_tab, m_est)
    for j in range(1, rows):
        i = first + j - 1
        ratio = kb + kg * (fraction_burned_on(nom_tab, nom_tab[i, 2]) - x_est)
        out[j, 1] = max(ratio, 0.0) * nom_tab[i, 1]
        out[j, 2] = nom_tab[i, 2]
        fsum = out[j - 1, 1] + out[j, 1]
        if fsum <= 0.0:
            fsum = 1e-9
        out[j, 0] = out[j - 1, 0] + 2.0 * G_FPS2 * isp_s * (out[j - 1, 2] - out[j, 2]) / fsum
    return out


@njit(**KERNEL)
def _air_accel(v, gam, h, f_lbf, ca_scale, p_psf, w_par, w_perp):
    """(F' - D) / m's direction on the path of zero air-relative alpha and sideslip: the body,
    the thrust and the drag lie along the air-relative velocity. Returns (F' - D) (lbf) and
    that velocity's unit components along the earth velocity, along the normal gamma
    increases toward and along the heading's normal (chi increasing). ``p_psf``: the ambient
    pressure on the nozzle's exit."""
    v_air, along, normal = air_relative(v, gam, w_par, w_perp)
    drag_lbf = REF_AREA_FT2 * 0.5 * density_est(h, 1.0) * v_air * v_air * ca_est(v_air, ca_scale)
    net_lbf = f_lbf - p_psf * NOZZLE_AREA_FT2 - drag_lbf
    va = max(v_air, 1.0)
    return net_lbf, along / va, normal / va, -w_perp / va


@njit(**KERNEL)
def wind_turn(v, gam, h, m, f_lbf, ca_scale, p_scale, wtab, chi=0.0):
    """The path's turn rate flying zero air-relative alpha and sideslip through the sounding's
    wind, on top of gravity's, rad/s: (F' - D) sin(eps) / (m V), eps the angle by which the
    wind turns the air-relative velocity from the earth-relative one in the vertical plane of
    the heading ``chi`` (toward increasing gamma for a tail wind); 0 in calm air."""
    w_par, w_perp = heading_wind(wtab, h, chi)
    if w_par == 0.0 and w_perp == 0.0:
        return 0.0
    net_lbf, _a, n_gam, _n_chi = _air_accel(v, gam, h, f_lbf, ca_scale,
                                            ambient_psf(wtab, h, p_scale), w_par, w_perp)
    return net_lbf * n_gam / (m * v)


@njit(**KERNEL)
def _deriv(tau, v, gam, h, m, tab, ca_scale, p_scale, wtab, isp_s):
    f = interp(tab, tau)            # thrust: column 1 against time, column 0
    rho = density_est(h, 1.0)
    wx, wy = wind_at(wtab, h)
    if wx == 0.0 and wy == 0.0:     # calm (no sounding): Eq. 3.13 as the thesis's
        q = 0.5 * rho * v * v
        dv = (f - ambient_psf(wtab, h, p_scale) * NOZZLE_AREA_FT2) / m \
            - REF_AREA_FT2 * q * ca_est(v, ca_scale) / m - G_FPS2 * math.sin(gam)
    else:
        # zero earth-relative alpha with the drag of the air-relative speed, projected on
        # the path (fsw.wind_path = "earth"; the air path is _air_deriv)
        v_air, along, _normal = air_relative(v, gam, wx, wy)
        drag_acc = REF_AREA_FT2 * 0.5 * rho * v_air * v_air * ca_est(v_air, ca_scale) / m
        dv = (f - ambient_psf(wtab, h, p_scale) * NOZZLE_AREA_FT2) / m \
            - drag_acc * along / max(v_air, 1.0) - G_FPS2 * math.sin(gam)
    dg = -(G_FPS2 / v) * math.cos(gam)
    dh = v * math.sin(gam)
    dm = -f / (isp_s * G_FPS2)
    return dv, dg, dh, dm


# the heading's rate divides by cos(gamma): held within this of the vertical
COS_GAMMA_MIN = 0.05


@njit(**KERNEL)
def _air_deriv(tau, v, gam, h, m, chi, tab, ca_scale, p_scale, wtab, isp_s):
    """The point mass on the path of zero air-relative alpha and sideslip (fsw.wind_path =
    "air"): (dV, dgamma, dH, dm, dchi). The air-relative velocity's direction carries
    (F' - D): along the path it is the drag and thrust, normal to it in the vertical plane a
    tail wind's lofting, across it the cross wind's push upwind, which turns the heading chi,
    and with it the wind the path meets."""
    f = interp(tab, tau)
    w_par, w_perp = heading_wind(wtab, h, chi)
    net_lbf, u_v, u_gam, u_chi = _air_accel(v, gam, h, f, ca_scale,
                                            ambient_psf(wtab, h, p_scale), w_par, w_perp)
    acc = net_lbf / m
    cos_g = math.cos(gam)
    if abs(cos_g) < COS_GAMMA_MIN:
        cos_g = COS_GAMMA_MIN if cos_g >= 0.0 else -COS_GAMMA_MIN
    dv = acc * u_v - G_FPS2 * math.sin(gam)
    dg = acc * u_gam / v - (G_FPS2 / v) * math.cos(gam)
    dchi = acc * u_chi / (v * cos_g)
    return dv, dg, v * math.sin(gam), -f / (isp_s * G_FPS2), dchi


@njit(inline="always", **KERNEL)
def _stage(tau, v, gam, h, m, chi, tab, ca_scale, p_scale, wtab, isp_s, air_path):
    """One stage's derivatives (dV, dgamma, dH, dm, dchi): the air path's, or the thesis's
    equations with the heading held. Inlined (numba IR) into the loop, so that the thesis's
    path pays nothing for the air path's: called, it cost the calm update 131 us against 76."""
    if air_path:
        return _air_deriv(tau, v, gam, h, m, chi, tab, ca_scale, p_scale, wtab, isp_s)
    dv, dg, dh, dm = _deriv(tau, v, gam, h, m, tab, ca_scale, p_scale, wtab, isp_s)
    return dv, dg, dh, dm, 0.0


@njit(**KERNEL)
def integrate(v, gam, h, m, tab, tau_end, step, method, ca_scale, p_scale, wtab, isp_s,
              air_path=False, chi=0.0):
    """Integrate the path's equations from tau = 0 to ``tau_end``; returns (V, gamma, H, m,
    chi). ``air_path``: with a sounding, zero air-relative alpha and sideslip from heading
    ``chi`` (_air_deriv); without it the thesis's equations, untouched, and chi held."""
    tau = 0.0
    while tau < tau_end - 1e-12:
        dt = min(step, tau_end - tau)
        k1v, k1g, k1h, k1m, k1c = _stage(tau, v, gam, h, m, chi, tab, ca_scale, p_scale, wtab,
                                         isp_s, air_path)
        if method == RK4:
            t2, hdt = tau + 0.5 * dt, 0.5 * dt
            k2v, k2g, k2h, k2m, k2c = _stage(t2, v + hdt * k1v, gam + hdt * k1g, h + hdt * k1h,
                                             m + hdt * k1m, chi + hdt * k1c, tab, ca_scale,
                                             p_scale, wtab, isp_s, air_path)
            k3v, k3g, k3h, k3m, k3c = _stage(t2, v + hdt * k2v, gam + hdt * k2g, h + hdt * k2h,
                                             m + hdt * k2m, chi + hdt * k2c, tab, ca_scale,
                                             p_scale, wtab, isp_s, air_path)
            k4v, k4g, k4h, k4m, k4c = _stage(tau + dt, v + dt * k3v, gam + dt * k3g,
                                             h + dt * k3h, m + dt * k3m, chi + dt * k3c, tab,
                                             ca_scale, p_scale, wtab, isp_s, air_path)
            v += dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
            gam += dt / 6.0 * (k1g + 2.0 * k2g + 2.0 * k3g + k4g)
            h += dt / 6.0 * (k1h + 2.0 * k2h + 2.0 * k3h + k4h)
            m += dt / 6.0 * (k1m + 2.0 * k2m + 2.0 * k3m + k4m)
            chi += dt / 6.0 * (k1c + 2.0 * k2c + 2.0 * k3c + k4c)
        elif method == MODIFIED_EULER:
            k2v, k2g, k2h, k2m, k2c = _stage(tau + dt, v + dt * k1v, gam + dt * k1g,
                                             h + dt * k1h, m + dt * k1m, chi + dt * k1c, tab,
                                             ca_scale, p_scale, wtab, isp_s, air_path)
            v += 0.5 * dt * (k1v + k2v)
            gam += 0.5 * dt * (k1g + k2g)
            h += 0.5 * dt * (k1h + k2h)
            m += 0.5 * dt * (k1m + k2m)
            chi += 0.5 * dt * (k1c + k2c)
        else:
            v += dt * k1v
            gam += dt * k1g
            h += dt * k1h
            m += dt * k1m
            chi += dt * k1c
        tau += dt
    return v, gam, h, m, chi


@njit(**KERNEL)
def predict_burnout(v, gam, h, m, tab, step, method, ca_scale, p_scale, wtab, isp_s,
                    air_path=False, chi=0.0):
    """Zero-alpha flight to burnout (the table's last time): (V, gamma, H, Q) at burnout, Q
    air-relative (earth-relative with no sounding, wtab = NO_WIND); ``chi`` the heading the
    air path starts from."""
    tau_bo = min(tab[tab.shape[0] - 1, 0], MAX_FORECAST_S)
    vb, gb, hb, _mb, chib = integrate(v, gam, h, m, tab, tau_bo, step, method, ca_scale,
                                      p_scale, wtab, isp_s, air_path, chi)
    w_par, w_perp = heading_wind(wtab, hb, chib)
    v_air = air_relative(vb, gb, w_par, w_perp)[0]      # |vb| exactly in calm air
    qb = 0.5 * density_est(hb, 1.0) * v_air * v_air
    return vb, gb, hb, qb


@njit(**KERNEL)
def predictive_update(v, gam, h, m_est, f_est, nom_tab, q_des, step, method, ca_scale,
                      p_scale, delay_s, kg, wtab, isp_s, air_path=False, chi=0.0):
    """One predictive update at point A (Sec. 3.3.1, steps 1-8); ``air_path``: with a
    sounding, the path is zero air-relative alpha and sideslip (fsw.wind_path, ``_air_deriv``)
    from the heading ``chi``.

    Returns (gamma_sim1, gamma_sim2, Q1, Q2, H1, H2, gamma_simA, gamma_simB, H_B, KB, K_H).
    """
    kb = f_est / max(thrust_at_mass(nom_tab, isp_s, m_est), 1.0)
    tab = scaled_table(nom_tab, m_est, kb, kg, isp_s)
    g1 = gam
    _v1, _gb1, h1, q1 = predict_burnout(v, g1, h, m_est, tab, step, method, ca_scale, p_scale,
                                        wtab, isp_s, air_path, chi)
    # a steeper path reaches burnout higher, in thinner air: perturb toward Q_desired
    dg = math.radians(1.0) if q1 > q_des else -math.radians(1.0)
    g2 = g1 + dg
    _v2, _gb2, h2, q2 = predict_burnout(v, g2, h, m_est, tab, step, method, ca_scale, p_scale,
                                        wtab, isp_s, air_path, chi)
    if q2 != q1:
        k = (q_des - q2) / (q2 - q1)                       # Eq. 3.2
    else:
        k = 0.0
    g_a = g2 + k * (g2 - g1)                               # Eq. 3.1
    k_h = (g2 - g1) / (h2 - h1) if h2 != h1 else 0.0      # Eq. 3.3
    if delay_s > 0.0:
        _vb, g_b, h_b, _mb, _chi = integrate(v, g_a, h, m_est, tab, delay_s, step, method,
                                             ca_scale, p_scale, wtab, isp_s, air_path, chi)
    else:
        g_b, h_b = g_a, h
    return g1, g2, q1, q2, h1, h2, g_a, g_b, h_b, kb, k_h
