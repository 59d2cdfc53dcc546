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

* ``air_path`` (``air``, the default): zero *air-relative* alpha through the measured wind.
  The body, the thrust and the drag lie along the air-relative velocity, which the wind turns
  by eps = atan(w_x sin(gamma) / (V - w_x cos(gamma))) from the earth-relative one, so the
  path turns by (F' - D) sin(eps) / (m V) on top of gravity (``wind_turn``): a tail wind lofts
  it, a head wind bends it down, and the steady wind puts no alpha on the vehicle (thesis99
  at 90 deg: max q-alpha 6,330 -> 3,221 deg psf in a tail wind, docs/gnc.md);
* otherwise zero *earth-relative* alpha, Eq. 3.14 as written: holding it in a wind takes the
  air-relative alpha that cancels the wind's turn, about eps (F' - D) / (F' + q S CN_alpha).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from flight_sw.wind_dol import air_relative, wind_at
from flight_sw.vehicle_model import (G_FPS2, NOZZLE_AREA_FT2, REF_AREA_FT2, ca_est, density_est,
                                     fraction_burned_on, interp, pressure_est,
                                     thrust_at_mass)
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
def wind_turn(v, gam, h, m, f_lbf, ca_scale, p_scale, wtab):
    """The path's turn rate flying zero air-relative alpha through the sounding's wind, on top
    of gravity's, rad/s: (F' - D) sin(eps) / (m V), eps the angle by which the wind turns the
    air-relative velocity from the earth-relative one (toward increasing gamma for a tail
    wind); 0 in calm air."""
    wx, wy = wind_at(wtab, h)
    if wx == 0.0 and wy == 0.0:
        return 0.0
    v_air, along, normal = air_relative(v, gam, wx, wy)
    drag_lbf = REF_AREA_FT2 * 0.5 * density_est(h, 1.0) * v_air * v_air * ca_est(v_air, ca_scale)
    thrust_lbf = f_lbf - pressure_est(h, p_scale) * NOZZLE_AREA_FT2
    return (thrust_lbf - drag_lbf) * math.sin(math.atan2(normal, along)) / (m * v)


@njit(**KERNEL)
def _deriv(tau, v, gam, h, m, tab, ca_scale, p_scale, wtab, isp_s):
    f = interp(tab, tau)            # thrust: column 1 against time, column 0
    rho = density_est(h, 1.0)
    wx, wy = wind_at(wtab, h)
    if wx == 0.0 and wy == 0.0:     # calm (no sounding): Eq. 3.13 as the thesis's
        q = 0.5 * rho * v * v
        dv = (f - pressure_est(h, p_scale) * NOZZLE_AREA_FT2) / m \
            - REF_AREA_FT2 * q * ca_est(v, ca_scale) / m - G_FPS2 * math.sin(gam)
    else:
        # the path the steering holds, with the drag of the air-relative speed, projected on
        # the path (and, on the path of zero air-relative alpha, the wind's turn: _air_turn)
        v_air, along, _normal = air_relative(v, gam, wx, wy)
        drag_acc = REF_AREA_FT2 * 0.5 * rho * v_air * v_air * ca_est(v_air, ca_scale) / m
        dv = (f - pressure_est(h, p_scale) * NOZZLE_AREA_FT2) / m \
            - drag_acc * along / max(v_air, 1.0) - G_FPS2 * math.sin(gam)
    dg = -(G_FPS2 / v) * math.cos(gam)
    dh = v * math.sin(gam)
    dm = -f / (isp_s * G_FPS2)
    return dv, dg, dh, dm


@njit(**KERNEL)
def _air_turn(tau, v, gam, h, m, tab, ca_scale, p_scale, wtab):
    """wind_turn at a stage of the integration (the thrust of the table at ``tau``)."""
    return wind_turn(v, gam, h, m, interp(tab, tau), ca_scale, p_scale, wtab)


@njit(**KERNEL)
def integrate(v, gam, h, m, tab, tau_end, step, method, ca_scale, p_scale, wtab, isp_s,
              air_path=False):
    """Integrate the path's equations from tau = 0 to ``tau_end``; returns (V, gamma, H, m).
    ``air_path``: with a sounding, zero air-relative alpha (``wind_turn`` added to each
    stage's gamma rate; without it the thesis's equations, untouched)."""
    tau = 0.0
    while tau < tau_end - 1e-12:
        dt = min(step, tau_end - tau)
        k1v, k1g, k1h, k1m = _deriv(tau, v, gam, h, m, tab, ca_scale, p_scale, wtab, isp_s)
        if air_path:
            k1g += _air_turn(tau, v, gam, h, m, tab, ca_scale, p_scale, wtab)
        if method == RK4:
            t2, v2, g2 = tau + 0.5 * dt, v + 0.5 * dt * k1v, gam + 0.5 * dt * k1g
            h2, m2 = h + 0.5 * dt * k1h, m + 0.5 * dt * k1m
            k2v, k2g, k2h, k2m = _deriv(t2, v2, g2, h2, m2, tab, ca_scale, p_scale, wtab, isp_s)
            if air_path:
                k2g += _air_turn(t2, v2, g2, h2, m2, tab, ca_scale, p_scale, wtab)
            v3, g3 = v + 0.5 * dt * k2v, gam + 0.5 * dt * k2g
            h3, m3 = h + 0.5 * dt * k2h, m + 0.5 * dt * k2m
            k3v, k3g, k3h, k3m = _deriv(t2, v3, g3, h3, m3, tab, ca_scale, p_scale, wtab, isp_s)
            if air_path:
                k3g += _air_turn(t2, v3, g3, h3, m3, tab, ca_scale, p_scale, wtab)
            t4, v4, g4, h4, m4 = tau + dt, v + dt * k3v, gam + dt * k3g, h + dt * k3h, \
                m + dt * k3m
            k4v, k4g, k4h, k4m = _deriv(t4, v4, g4, h4, m4, tab, ca_scale, p_scale, wtab, isp_s)
            if air_path:
                k4g += _air_turn(t4, v4, g4, h4, m4, tab, ca_scale, p_scale, wtab)
            v += dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
            gam += dt / 6.0 * (k1g + 2.0 * k2g + 2.0 * k3g + k4g)
            h += dt / 6.0 * (k1h + 2.0 * k2h + 2.0 * k3h + k4h)
            m += dt / 6.0 * (k1m + 2.0 * k2m + 2.0 * k3m + k4m)
        elif method == MODIFIED_EULER:
            zv, zg, zh, zm = v + dt * k1v, gam + dt * k1g, h + dt * k1h, m + dt * k1m
            k2v, k2g, k2h, k2m = _deriv(tau + dt, zv, zg, zh, zm, tab, ca_scale, p_scale, wtab,
                                     isp_s)
            if air_path:
                k2g += _air_turn(tau + dt, zv, zg, zh, zm, tab, ca_scale, p_scale, wtab)
            v += 0.5 * dt * (k1v + k2v)
            gam += 0.5 * dt * (k1g + k2g)
            h += 0.5 * dt * (k1h + k2h)
            m += 0.5 * dt * (k1m + k2m)
        else:
            v += dt * k1v
            gam += dt * k1g
            h += dt * k1h
            m += dt * k1m
        tau += dt
    return v, gam, h, m


@njit(**KERNEL)
def predict_burnout(v, gam, h, m, tab, step, method, ca_scale, p_scale, wtab, isp_s,
                    air_path=False):
    """Zero-alpha flight to burnout (the table's last time): (V, gamma, H, Q) at burnout, Q
    air-relative (earth-relative with no sounding, wtab = NO_WIND)."""
    tau_bo = min(tab[tab.shape[0] - 1, 0], MAX_FORECAST_S)
    vb, gb, hb, _mb = integrate(v, gam, h, m, tab, tau_bo, step, method, ca_scale, p_scale, wtab,
                                isp_s, air_path)
    wx, wy = wind_at(wtab, hb)
    v_air = air_relative(vb, gb, wx, wy)[0]        # |vb| exactly in calm air
    qb = 0.5 * density_est(hb, 1.0) * v_air * v_air
    return vb, gb, hb, qb


@njit(**KERNEL)
def predictive_update(v, gam, h, m_est, f_est, nom_tab, q_des, step, method, ca_scale,
                      p_scale, delay_s, kg, wtab, isp_s, air_path=False):
    """One predictive update at point A (Sec. 3.3.1, steps 1-8); ``air_path``: with a
    sounding, the path is zero air-relative alpha (fsw.wind_path, ``wind_turn``).

    Returns (gamma_sim1, gamma_sim2, Q1, Q2, H1, H2, gamma_simA, gamma_simB, H_B, KB, K_H).
    """
    kb = f_est / max(thrust_at_mass(nom_tab, isp_s, m_est), 1.0)
    tab = scaled_table(nom_tab, m_est, kb, kg, isp_s)
    g1 = gam
    _v1, _gb1, h1, q1 = predict_burnout(v, g1, h, m_est, tab, step, method, ca_scale, p_scale,
                                        wtab, isp_s, air_path)
    # a steeper path reaches burnout higher, in thinner air: perturb toward Q_desired
    dg = math.radians(1.0) if q1 > q_des else -math.radians(1.0)
    g2 = g1 + dg
    _v2, _gb2, h2, q2 = predict_burnout(v, g2, h, m_est, tab, step, method, ca_scale, p_scale,
                                        wtab, isp_s, air_path)
    if q2 != q1:
        k = (q_des - q2) / (q2 - q1)                       # Eq. 3.2
    else:
        k = 0.0
    g_a = g2 + k * (g2 - g1)                               # Eq. 3.1
    k_h = (g2 - g1) / (h2 - h1) if h2 != h1 else 0.0      # Eq. 3.3
    if delay_s > 0.0:
        _vb, g_b, h_b, _mb = integrate(v, g_a, h, m_est, tab, delay_s, step, method, ca_scale,
                                       p_scale, wtab, isp_s, air_path)
    else:
        g_b, h_b = g_a, h
    return g1, g2, q1, q2, h1, h2, g_a, g_b, h_b, kb, k_h
