"""US Standard Atmosphere 1976 for the truth plant (thesis Sec. 2.4; docs/REFERENCE.md).

The thesis used curve fits to the standard tables; the plant uses the standard itself, the
layered model of USSA-76 below 86 km geometric altitude (equation numbers of NOAA-S/T 76-1562):

    H = r0 z / (r0 + z)                                 Eq. 18, geopotential altitude
    T = Tb + Lb (H - Hb)                                Eq. 23
    p = pb (Tb / T)^(g0 M0 / (R* Lb))                   Eq. 33a (Lb != 0)
    p = pb exp(-g0 M0 (H - Hb) / (R* Tb))               Eq. 33b (Lb == 0)
    rho = p M0 / (R* T)                                 Eq. 42
    a = sqrt(gamma R* T / M0)                           Eq. 50

computed in SI and converted to ft, slug/ft^3, psf, Rankine, ft/s.

Choices:
- T is the molecular-scale temperature. USSA-76's kinetic temperature differs from it only
  above 80 km (by at most 0.04 %); density and speed of sound are unaffected, since both use
  T/M, which is exactly T_M/M0.
- Below sea level the first layer is extrapolated, as USSA-76 itself does down to -5 km;
  altitudes below -5 km are clamped to -5 km.
- Above 86 km (H = 84.852 km) the last, isothermal layer is extended; the vehicle never gets
  there in the atmospheric boost phase, but the kernel must not fail if it does.
"""

import math

from numba import njit

from links.jit import KERNEL

# USSA-76 constants (SI).
R_STAR = 8314.32  # J/(kmol K), the 1976 value, not CODATA: the tables were built with it
M0 = 28.9644  # kg/kmol, sea-level mean molecular weight
G0 = 9.80665  # m/s^2
R0_M = 6356766.0  # m, effective earth radius for geopotential altitude
GAMMA = 1.4
R_AIR = R_STAR / M0  # 287.0531 J/(kg K)
GMR = G0 * M0 / R_STAR  # K/m, the hydrostatic constant

# Exact unit conversions from the definitions of the foot and the pound.
FT_M = 0.3048
LBF_N = 0.45359237 * G0
SLUG_KG = LBF_N / FT_M
SLUG_FT3_KGM3 = SLUG_KG / FT_M**3  # 515.3788184 kg/m^3 per slug/ft^3
PSF_PA = LBF_N / FT_M**2  # 47.88025898 Pa per psf
R_PER_K = 1.8

# Layer bases: geopotential altitude (m), base temperature (K), lapse rate (K/m).
LAYER_H_M = (0.0, 11000.0, 20000.0, 32000.0, 47000.0, 51000.0, 71000.0, 84852.0)
LAYER_L_KM = (-6.5e-3, 0.0, 1.0e-3, 2.8e-3, 0.0, -2.8e-3, -2.0e-3, 0.0)
N_LAYERS = len(LAYER_H_M)
H_MIN_M = -5000.0  # lower limit of USSA-76


def _layer_table():
    """Base temperatures and pressures of each layer, by carrying p and T up from sea level."""
    t_base = [288.15]
    p_base = [101325.0]
    for i in range(1, N_LAYERS):
        dh = LAYER_H_M[i] - LAYER_H_M[i - 1]
        tb, pb, lb = t_base[-1], p_base[-1], LAYER_L_KM[i - 1]
        t = tb + lb * dh
        if lb == 0.0:
            p = pb * math.exp(-GMR * dh / tb)
        else:
            p = pb * (tb / t) ** (GMR / lb)
        t_base.append(t)
        p_base.append(p)
    return tuple(t_base), tuple(p_base)


# Module-level tuples are frozen into the compiled kernel as constants.
LAYER_T_K, LAYER_P_PA = _layer_table()


@njit(**KERNEL)
def atmosphere(alt_ft):
    """USSA-76 state at geometric altitude alt_ft (ft).

    Returns (rho slug/ft^3, p psf, T Rankine, speed of sound ft/s).
    """
    z = alt_ft * FT_M
    h = R0_M * z / (R0_M + z)
    if h < H_MIN_M:
        h = H_MIN_M
    # Eight layers: a linear scan from the top is as fast as a bisection.
    i = N_LAYERS - 1
    while i > 0 and h < LAYER_H_M[i]:
        i -= 1
    hb = LAYER_H_M[i]
    tb = LAYER_T_K[i]
    pb = LAYER_P_PA[i]
    lb = LAYER_L_KM[i]
    if lb == 0.0:
        t = tb
        p = pb * math.exp(-GMR * (h - hb) / tb)
    else:
        t = tb + lb * (h - hb)
        p = pb * (tb / t) ** (GMR / lb)
    rho = p / (R_AIR * t)
    a = math.sqrt(GAMMA * R_AIR * t)
    return rho / SLUG_FT3_KGM3, p / PSF_PA, t * R_PER_K, a / FT_M
