"""The flight software's own functionalizations of the vehicle (thesis Sec. 4.2.2; docs/REFERENCE.md).

The flight software never reads the plant's truth. What it knows of the vehicle is stored here
as a handful of numbers, shaped as in the thesis and fitted once to a nominal, no-wind
reference run of the truth model (Sec. 4.2.2); ``rt_sim/tools/fsw_fit.py`` re-derives them and a
test keeps the two in step. What these fits get wrong off-nominal (the Mach-vs-velocity
relation in a wind, the exponential density away from its fit, thrust off the nominal table)
is part of what the estimators must live with, as in the thesis.

All scalar kernels are numba so the predictor (a numba kernel) can call them; parameters
travel as one float64 vector ``MODEL`` with the index constants below.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from flight_sw import state as S
from links.jit import KERNEL

G_FPS2 = 32.174
ISP_S = 280.0                 # constant vacuum specific impulse (Sec. 2.1)
REF_AREA_FT2 = 16.9           # S
NOZZLE_AREA_FT2 = 4.8         # A (Eq. B.5)
LENGTH_FT = 47.0

# ---- stored nominal vacuum thrust table (Fig. 2-2): time s, thrust lbf, mass slug --------
_F_NOM = 101020.26
_T_NOM = (0.0, 1.0, 42.2, 43.2)
_FS_NOM = (0.0, _F_NOM, _F_NOM, 0.0)


def _nominal_table() -> np.ndarray:
    m0 = 27900.0 / G_FPS2
    tab = np.zeros((4, 3))
    tab[:, 0] = _T_NOM
    tab[:, 1] = _FS_NOM
    tab[0, 2] = m0
    for i in range(1, 4):                       # Eq. A.5
        tab[i, 2] = tab[i - 1, 2] - (tab[i, 1] + tab[i - 1, 1]) * (tab[i, 0] - tab[i - 1, 0]) / (
            2.0 * ISP_S * G_FPS2)
    return tab


NOMINAL_THRUST_TABLE = _nominal_table()
M0_SLUG = float(NOMINAL_THRUST_TABLE[0, 2])
MF_SLUG = float(NOMINAL_THRUST_TABLE[-1, 2])

# ---- functionalizations, fitted to the nominal reference run (rt_sim/tools/fsw_fit.py) ----------
# CA vs sensed (earth-relative) velocity, piecewise linear (Fig. 4-1's construction; six
# segments because RV-1's CA has one break more than the thesis's vehicle): rt_sim/tools/fsw_fit.py
CA_VS_VEL = np.array([
    [0.0, 0.2707],
    [663.7, 0.2695],
    [1142.6, 0.4195],
    [1194.3, 0.4200],
    [1596.2, 0.3015],
    [2671.2, 0.2298],
    [4864.5, 0.1686],
])
RHO0_SLUG_FT3 = 0.0023769     # Eq. 4.4, sea-level density
# hs, functionalized vs altitude (Eq. 4.4): exact density at each breakpoint
RHO_SCALE_HEIGHT_VS_ALT = np.array([
    [0.0, 34118.0], [5000.0, 33591.0], [10000.0, 33002.0], [15000.0, 32405.0],
    [20000.0, 31799.0], [25000.0, 31186.0], [30000.0, 30564.0], [35000.0, 29932.0],
    [36089.0, 29793.0], [40000.0, 28611.0], [45000.0, 27483.0], [50000.0, 26644.0],
    [55000.0, 25996.0], [60000.0, 25481.0], [65000.0, 25062.0], [70000.0, 24669.0],
    [75000.0, 24343.0], [80000.0, 24078.0], [85000.0, 23860.0], [90000.0, 23681.0],
    [95000.0, 23533.0], [100000.0, 23411.0], [120000.0, 23005.0]])
P0_PSF = 2116.22              # Eq. 4.5
P_SCALE_HEIGHT_FT = 24748.0   # h's, exact at 30 kft (Table 4-1)
# speed of sound vs altitude (for a Mach estimate): linear to the tropopause, then constant
SOUND_VS_ALT = np.array([[0.0, 1116.45], [36089.0, 968.35], [65617.0, 968.08],
                         [80000.0, 977.6], [100000.0, 990.9]])
CN_ALPHA_VS_MACH = np.array([[0.0, 2.5], [0.8, 2.5], [1.2, 3.0], [3.0, 2.6]])
XCP_VS_MACH = np.array([[0.0, 34.0], [0.8, 34.0], [1.5, 31.0]])
XCG_LIFTOFF_FT = 21.0
XCG_BURNOUT_FT = 25.0
X_IMU_FT = 40.0


@njit(**KERNEL)
def interp(tab, x):
    """Piecewise-linear lookup of column 1 against column 0 of a table (n rows, >= 2 columns),
    held constant beyond its ends."""
    n = tab.shape[0]
    if x <= tab[0, 0]:
        return tab[0, 1]
    if x >= tab[n - 1, 0]:
        return tab[n - 1, 1]
    i = 1
    while tab[i, 0] < x:
        i += 1
    f = (x - tab[i - 1, 0]) / (tab[i, 0] - tab[i - 1, 0])
    return tab[i - 1, 1] + f * (tab[i, 1] - tab[i - 1, 1])


@njit(**KERNEL)
def density_est(alt_ft, scale):
    """rho_est = rho0 exp(-h / hs(h)) (Eq. 4.4), times the study's error factor."""
    h = max(alt_ft, 0.0)
    return scale * RHO0_SLUG_FT3 * math.exp(-h / interp(RHO_SCALE_HEIGHT_VS_ALT, h))


@njit(**KERNEL)
def pressure_est(alt_ft, scale):
    """p_est = P0 exp(-h / h's) (Eq. 4.5), times the study's error factor."""
    return scale * P0_PSF * math.exp(-max(alt_ft, 0.0) / P_SCALE_HEIGHT_FT)


@njit(**KERNEL)
def ca_est(vel_fps, scale):
    return scale * interp(CA_VS_VEL, vel_fps)


@njit(**KERNEL)
def mach_est(vel_fps, alt_ft):
    return vel_fps / interp(SOUND_VS_ALT, alt_ft)


# ---- the motor the flight software flies (state.MOTOR_*) -----------------------------------
def set_motor(fs: np.ndarray, table: np.ndarray, isp_s: float, level: float) -> None:
    """A motor's (t, F, m) table, vacuum Isp and thrust level against the nominal motor into
    the state's slots (flight_sw/mission.py builds them; the nominal motor by default)."""
    n = table.shape[0]
    if not 2 <= n <= S.MOTOR_ROWS:
        raise ValueError(f"a motor table has 2 to {S.MOTOR_ROWS} rows, not {n}")
    fs[S.MOTOR_ISP], fs[S.MOTOR_LEVEL], fs[S.MOTOR_N] = isp_s, level, n
    fs[S.MOTOR_TAB:S.MOTOR_TAB + 3 * n] = np.ascontiguousarray(table, dtype=np.float64).ravel()


def ensure_motor(fs: np.ndarray) -> None:
    """The stored nominal motor into the state's slots, unless a motor is set already."""
    if fs[S.MOTOR_N] == 0.0:
        set_motor(fs, NOMINAL_THRUST_TABLE, ISP_S, 1.0)


@njit(**KERNEL)
def motor_table(fs):
    """The motor's (t s, F lbf, m slug) table: a view on the state's slots."""
    n = int(fs[S.MOTOR_N])
    return fs[S.MOTOR_TAB:S.MOTOR_TAB + 3 * n].reshape((n, 3))


@njit(**KERNEL)
def fraction_burned_on(tab, mass_slug):
    """x = (M0 - M) / (M0 - Mf) of a motor table: 0 at liftoff, 1 at burnout (Eq. A.8)."""
    m0 = tab[0, 2]
    return (m0 - mass_slug) / (m0 - tab[tab.shape[0] - 1, 2])


@njit(**KERNEL)
def thrust_ratio_on(tab, isp_s, thrust_lbf, mass_slug):
    """KB = F / F_tab(M) (Eq. 3.17) against a motor table; 1 where it has no thrust (before
    the rise, after tailoff)."""
    f_nom = thrust_at_mass(tab, isp_s, mass_slug)
    return thrust_lbf / f_nom if f_nom > 1.0 else 1.0


@njit(**KERNEL)
def time_at_mass(tab, isp_s, mass):
    """The time the table's motor burns down to ``mass`` (thrust linear in time)."""
    i, f0, slope = mass_segment(tab, mass)
    if i == 0 or i == tab.shape[0]:
        return tab[max(i - 1, 0), 0]
    if abs(slope) > 1e-9:
        return tab[i - 1, 0] + (thrust_at_mass(tab, isp_s, mass) - f0) / slope
    return tab[i - 1, 0] + isp_s * G_FPS2 * (tab[i - 1, 2] - mass) / f0


@njit(**KERNEL)
def average_thrust_ratio_on(tab, isp_s, t_s, mass_slug):
    """The burn's time-average KB since the end of the table's rise: the time the table's
    motor takes to burn down to this mass over the time this one took (the propellant burned
    is the same, so at a level table that is the mean of KB). 1 until a second past the
    rise."""
    t_rise = tab[1, 0]
    flown = t_s - t_rise
    if flown < 1.0:
        return 1.0
    return (time_at_mass(tab, isp_s, mass_slug) - t_rise) / flown


@njit(**KERNEL)
def xcg_est(mass_slug):
    burned = fraction_burned_on(NOMINAL_THRUST_TABLE, mass_slug)
    return XCG_LIFTOFF_FT + (XCG_BURNOUT_FT - XCG_LIFTOFF_FT) * min(max(burned, 0.0), 1.0)


@njit(**KERNEL)
def l_imu_est(mass_slug):
    """Distance CG -> IMU, functionalized vs mass (Sec. 4.2.1)."""
    return X_IMU_FT - xcg_est(mass_slug)


@njit(**KERNEL)
def inertia_est(mass_slug):
    return mass_slug * LENGTH_FT ** 2 / 12.0


@njit(**KERNEL)
def cn_alpha_est(mach):
    return interp(CN_ALPHA_VS_MACH, mach)


@njit(**KERNEL)
def xcp_est(mach):
    return interp(XCP_VS_MACH, mach)


@njit(**KERNEL)
def mass_segment(tab, mass):
    """(i, F_{i-1}, dF/dt) of the segment of a (t, F, m) table, rows i-1 to i, that holds
    ``mass``; i is 0 at or above the first row's mass and the row count below the last's
    (then the thrust and slope are 0)."""
    n = tab.shape[0]
    if mass >= tab[0, 2]:
        return 0, 0.0, 0.0
    for i in range(1, n):
        if mass >= tab[i, 2]:
            f0 = tab[i - 1, 1]
            return i, f0, (tab[i, 1] - f0) / (tab[i, 0] - tab[i - 1, 0])
    return n, 0.0, 0.0


@njit(**KERNEL)
def thrust_at_mass(tab, isp_s, mass):
    """F at mass ``mass`` on a (t, F, m) table of a motor of vacuum Isp ``isp_s``, thrust
    linear in time (Eq. 3.18)."""
    i, f0, slope = mass_segment(tab, mass)
    if i == 0:
        return tab[0, 1]
    if i == tab.shape[0]:
        return 0.0
    # m_{i-1} - m = (f0 tau + slope tau^2 / 2) / (Isp g), F = f0 + slope tau:
    # F^2 = f0^2 + 2 slope Isp g (m_{i-1} - m)
    f2 = f0 * f0 + 2.0 * slope * isp_s * G_FPS2 * (tab[i - 1, 2] - mass)
    return math.sqrt(max(f2, 0.0))
