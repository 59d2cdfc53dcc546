"""Vacuum thrust profiles, tabulated as in the thesis's Appendix A (docs/REFERENCE.md).

A profile is a float64 array of shape (n, 3), rows (t_s, F_vac_lbf, mass_slug), thrust linear
in time between rows and masses consistent with it by Eq. A.5,

    m_i = m_{i-1} - (F_i + F_{i-1}) (t_i - t_{i-1}) / (2 Isp g).

Off-nominal profiles keep the nominal mass points and re-derive the times by Eq. A.7,

    t_i = t_{i-1} + 2 g Isp (m_{i-1} - m_i) / (F_{i-1} + F_i),

so every profile has the nominal total impulse and burnout mass. Tables are built in plain
Python at scenario time; only `thrust_mass_at` and `burnout_time` run in the plant loop.
"""

import numpy as np
from numba import njit

from links.jit import KERNEL

ISP_S = 280.0  # constant vacuum specific impulse (thesis Sec. 2.1)
G_FPS2 = 32.174
LIFTOFF_WEIGHT_LB = 27900.0
M0_SLUG = LIFTOFF_WEIGHT_LB / G_FPS2

# Nominal profile (Fig. 2-2): 1 s linear rise, constant thrust, 1 s linear tailoff.
F_NOM_LBF = 101020.26
_NOM_T_S = (0.0, 1.0, 42.2, 43.2)
_NOM_F_LBF = (0.0, F_NOM_LBF, F_NOM_LBF, 0.0)

# Sawtooth (Fig. 2-5): +-4 % about 100,000 lbf between these turning points, before rescaling.
_SAW_T_S = (0.0, 1.0, 11.3, 21.6, 31.9, 42.2, 43.2)
_SAW_F_LBF = (0.0, 104000.0, 96000.0, 104000.0, 96000.0, 104000.0, 0.0)


def _masses_from_thrust(t, f):
    """Mass column from times and thrusts by Eq. A.5, starting at the liftoff mass."""
    m = np.empty(len(t))
    m[0] = M0_SLUG
    for i in range(1, len(t)):
        m[i] = m[i - 1] - (f[i] + f[i - 1]) * (t[i] - t[i - 1]) / (2.0 * ISP_S * G_FPS2)
    return m


def _times_from_mass(f, m):
    """Time column from thrusts and masses by Eq. A.7, starting at t = 0."""
    t = np.empty(len(f))
    t[0] = 0.0
    for i in range(1, len(f)):
        fsum = f[i - 1] + f[i]
        if fsum <= 0.0:
            raise ValueError("Eq. A.7 needs positive thrust on every segment")
        t[i] = t[i - 1] + 2.0 * G_FPS2 * ISP_S * (m[i - 1] - m[i]) / fsum
    return t


def _table(t, f, m):
    return np.ascontiguousarray(np.column_stack((t, f, m)), dtype=np.float64)


def impulse_lbf_s(table):
    """Total impulse of a table, exact for thrust linear in time (Eq. A.3 summed)."""
    t, f = table[:, 0], table[:, 1]
    return float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(t)))


def nominal_profile():
    """Nominal constant-thrust profile (Fig. 2-2), masses by Eq. A.5."""
    t = np.array(_NOM_T_S)
    f = np.array(_NOM_F_LBF)
    return _table(t, f, _masses_from_thrust(t, f))


_NOMINAL = nominal_profile()
MF_SLUG = float(_NOMINAL[-1, 2])  # nominal burnout mass, shared by every profile
NOMINAL_IMPULSE_LBF_S = impulse_lbf_s(_NOMINAL)


def scaled_profile(kburn2):
    """Grain-temperature profile (Fig. 2-3): thrust times KBURN2 (Eq. A.6), times by Eq. A.7."""
    f = _NOMINAL[:, 1] * kburn2
    m = _NOMINAL[:, 2].copy()
    return _table(_times_from_mass(f, m), f, m)


def gradient_profile(delk):
    """Temperature-gradient profile (Fig. 2-4): Eq. A.8 at the nominal mass points, times by Eq. A.7.

    The factor grows linearly with expended mass from 1 at liftoff to 1 + DELK at burnout;
    thrust stays linear in time between the (four) modified points, as Appendix A assumes.
    """
    f_nom = _NOMINAL[:, 1]
    m = _NOMINAL[:, 2].copy()
    f = f_nom * (1.0 + delk * (M0_SLUG - m) / (M0_SLUG - MF_SLUG))
    return _table(_times_from_mass(f, m), f, m)


def sawtooth_profile():
    """Sawtooth profile (Fig. 2-5): +-4 % about 100,000 lbf, rescaled to the nominal impulse.

    The figure is lost; the phase (high, 104,000 lbf, at the end of the rise) is our choice.
    Scaling every thrust by one factor keeps the shape and gives the nominal total impulse,
    hence, by Eq. A.5, the nominal burnout mass.
    """
    t = np.array(_SAW_T_S)
    f = np.array(_SAW_F_LBF)
    f = f * (NOMINAL_IMPULSE_LBF_S / impulse_lbf_s(_table(t, f, np.zeros_like(t))))
    return _table(t, f, _masses_from_thrust(t, f))


def make_profile(name, kburn2=1.0, gradient_pct=0.0):
    """Profile table by scenario name; gradient_pct is DELK in percent (10 -> DELK = 0.10)."""
    if name == "nominal":
        return nominal_profile()
    if name == "scaled":
        return scaled_profile(kburn2)
    if name == "gradient":
        return gradient_profile(gradient_pct / 100.0)
    if name == "sawtooth":
        return sawtooth_profile()
    raise ValueError(f"unknown thrust profile {name!r}; expected nominal, scaled, gradient or sawtooth")


SHAPE_STEP_S = 0.5     # table rows of a perturbed shape (thrust linear between them)


def _markov_knots(n, sigma, phi, rng):
    """n values of a stationary first-order Gauss-Markov sequence: standard deviation sigma,
    correlation phi between neighbours (e_k = phi e_(k-1) + sqrt(1 - phi^2) sigma w_k)."""
    e = np.empty(n)
    e[0] = sigma * rng.standard_normal()
    for k in range(1, n):
        e[k] = phi * e[k - 1] + np.sqrt(1.0 - phi * phi) * sigma * rng.standard_normal()
    return e


def shape_perturbation(times_s, sigma, tau_s, seed):
    """A seeded smooth random factor on thrust at ``times_s``, 1 + e(t).

    e's knots are tau_s / 2 apart from the first time, values of a first-order Gauss-Markov
    process in time (stationary standard deviation ``sigma``, correlation exp(-dt / tau_s):
    exp(-1/2) between neighbouring knots); between knots e is the Catmull-Rom spline through
    them, so e and its slope are continuous: a trace departs from its shape in smooth
    stretches, not in the steps a Markov value every table row would give (0.3 % per 0.5 s
    at 1 % and 10 s, read by the flight software as thrust-level noise)."""
    t = np.asarray(times_s, dtype=float)
    step = 0.5 * tau_s
    u = (t - t[0]) / step                                   # knot coordinate
    n = int(np.floor(u[-1])) + 2                            # knots 0 .. n-1 cover u
    rng = np.random.default_rng(seed)
    e = _markov_knots(n + 2, sigma, np.exp(-step / tau_s), rng)   # one knot beyond each end
    i = np.minimum(np.floor(u).astype(np.int64), n - 2)
    s = u - i
    p0, p1, p2, p3 = e[i], e[i + 1], e[i + 2], e[i + 3]     # e[i + 1] is knot i
    return 1.0 + 0.5 * (2.0 * p1 + (p2 - p0) * s + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * s * s
                        + (3.0 * p1 - p0 - 3.0 * p2 + p3) * s * s * s)


def perturb_shape(table, sigma, tau_s, seed):
    """``table`` with its thrust between the end of the rise (row 1) and the start of the
    tailoff (row n-2) times a shape_perturbation, in rows SHAPE_STEP_S apart, rescaled to the
    table's total impulse: the rise, the tailoff, the impulse and (Eq. A.5) the burnout mass
    are the table's; only the shape of the burn between moves."""
    t, f = table[:, 0], table[:, 1]
    n = len(t)
    t_lo, t_hi = t[1], t[n - 2]
    inner = np.arange(t_lo + SHAPE_STEP_S, t_hi - 0.5 * SHAPE_STEP_S, SHAPE_STEP_S)
    t_new = np.unique(np.concatenate((t, inner)))
    f_new = np.interp(t_new, t, f)                  # exact: thrust is linear between rows
    body = (t_new >= t_lo) & (t_new <= t_hi)
    f_new[body] *= shape_perturbation(t_new[body], sigma, tau_s, seed)
    f_new *= impulse_lbf_s(table) / impulse_lbf_s(_table(t_new, f_new, np.zeros_like(t_new)))
    m = _masses_from_thrust(t_new, f_new)
    m[-1] = table[-1, 2]                            # the same impulse: equal but for rounding
    return _table(t_new, f_new, m)


def burn_rate(table, k):
    """``table`` burning ``k`` times as fast: thrust times k, times over k, the mass points
    kept (Eq. A.6-A.7 on any profile: the grain temperature's and the lot's burn rate)."""
    if k == 1.0:
        return table
    out = table.copy()
    out[:, 0] /= k
    out[:, 1] *= k
    return out


def motor_modes(table, progressivity_pct=0.0, hump_pct=0.0, sliver_pct=0.0):
    """``table`` with the low-order modes by which one motor's trace departs from its
    design:

    * progressivity: thrust times 1 + P (x - 1/2) over the web, x the fraction burned (a
      burning surface that grows or shrinks more than designed: nozzle erosion, a core
      slightly off); P = progressivity_pct / 100 is the rise from the start of the web to
      its end;
    * hump: thrust times 1 + H sin(pi x), a mid-web hump (or dip: H < 0);
    * sliver: sliver_pct % of the propellant is left unburned at burnout (slivers of the
      web that never burn, or are thrown out): thrust and mass flow times 1 - S, the burnout
      mass S of the propellant load heavier (the one mode that changes the impulse).

    The web (rise end to tailoff start) is resampled every SHAPE_STEP_S so the modes are
    smooth; the table without modes is returned as is. The web modes keep the total impulse
    (so, by Eq. A.5, the burnout mass)."""
    if progressivity_pct == 0.0 and hump_pct == 0.0 and sliver_pct == 0.0:
        return table
    t, f, m = table[:, 0], table[:, 1], table[:, 2]
    n = len(t)
    t_lo, t_hi = t[1], t[n - 2]
    inner = np.arange(t_lo + SHAPE_STEP_S, t_hi - 0.5 * SHAPE_STEP_S, SHAPE_STEP_S)
    t_new = np.unique(np.concatenate((t, inner)))
    f_new = np.interp(t_new, t, f)
    x = (m[0] - np.interp(t_new, t, m)) / (m[0] - m[-1])   # near enough for a shape
    web = (t_new >= t_lo) & (t_new <= t_hi)
    f_new[web] *= (1.0 + 0.01 * progressivity_pct * (x[web] - 0.5)
                   + 0.01 * hump_pct * np.sin(np.pi * x[web]))
    f_new *= impulse_lbf_s(table) / impulse_lbf_s(_table(t_new, f_new, np.zeros_like(t_new)))
    if sliver_pct != 0.0:
        f_new *= 1.0 - 0.01 * sliver_pct
        return _table(t_new, f_new, _masses_from_thrust(t_new, f_new))
    out = _table(t_new, f_new, _masses_from_thrust(t_new, f_new))
    out[-1, 2] = table[-1, 2]                   # the same impulse: equal but for rounding
    return out


def disperse_motor(table, *, isp_scale=1.0, propellant_scale=1.0, dry_mass_scale=1.0):
    """A motor off its nominal Isp, propellant load and dry mass, from a profile table.

    The grain burns at the mass flow its geometry sets: ``propellant_scale`` more propellant
    burns in the same time (mass flow and thrust times it), and ``isp_scale`` more Isp gives
    more thrust from the same mass flow. So times stay, thrust is times both factors and the
    masses are dry_mass_scale x MF + propellant_scale x (m - MF); thrust_mass_at takes the
    dispersed Isp from the table's rows."""
    if isp_scale == 1.0 and propellant_scale == 1.0 and dry_mass_scale == 1.0:
        return table
    out = table.copy()
    out[:, 1] *= isp_scale * propellant_scale
    out[:, 2] = dry_mass_scale * MF_SLUG + propellant_scale * (table[:, 2] - MF_SLUG)
    return out


@njit(**KERNEL)
def thrust_mass_at(table, t_s):
    """Vacuum thrust (lbf) and mass (slug) at time t_s from a profile table.

    Thrust is linear in time within a segment; mass is the exact integral of Eq. A.1,
    m = m_{i-1} - (F_{i-1} + F(t)) (t - t_{i-1}) / (2 Isp g), so dm/dt = -F / (Isp g)
    holds exactly and the mass reaches the table's value at each row (Eq. A.5). Isp g is the
    segment's own, from its rows: the table is the one source of a dispersed motor's Isp.
    Before the first row: (0, m0); after the last row: (0, burnout mass).
    """
    n = table.shape[0]
    if t_s < table[0, 0]:
        return 0.0, table[0, 2]
    if t_s > table[n - 1, 0]:
        return 0.0, table[n - 1, 2]
    # A handful of rows: a linear scan beats bisection. Landing on a row starts the next
    # segment, so the mass there is the table's value, not a recomputed one.
    i = 1
    while i < n - 1 and t_s >= table[i, 0]:
        i += 1
    t0 = table[i - 1, 0]
    f0 = table[i - 1, 1]
    dt = t_s - t0
    seg_s = table[i, 0] - t0
    f = f0 + (table[i, 1] - f0) * dt / seg_s
    # the segment's own 1 / (Isp g): its mass burned over its impulse (a dispersed motor's
    # Isp is not ISP_S; for the named profiles the two agree to rounding)
    impulse = 0.5 * (f0 + table[i, 1]) * seg_s
    per_lbf_s = (table[i - 1, 2] - table[i, 2]) / impulse if impulse > 0.0 else 0.0
    m = table[i - 1, 2] - 0.5 * (f0 + f) * dt * per_lbf_s
    return f, m


@njit(**KERNEL)
def burnout_time(table):
    """Burnout time (s): the last row of the profile."""
    return table[table.shape[0] - 1, 0]
