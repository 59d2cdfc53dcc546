"""Fixed functionalized steering laws, for comparison (Sec. 5).

Logarithmic (Eq. 5.14): gamma_c = gamma_kick - M ln(t / t_kick).
Exponential (Eq. 5.1):  gamma_c = gamma_cmdf + (gamma_kick - gamma_cmdf) exp(-k_s (t - t_kick)).
Their constants are fitted before launch on the nominal zero-alpha reference (prelaunch.py).
"""
from __future__ import annotations

import math

from numba import njit

from flight_sw.launch import T_KICK_S
from links.jit import KERNEL


@njit(**KERNEL)
def logarithmic_gamma_c(t_s, gamma_kick, slope):
    """Eq. 5.14."""
    return gamma_kick - slope * math.log(t_s / T_KICK_S)


@njit(**KERNEL)
def exponential_gamma_c(t_s, gamma_kick, gamma_cmdf, ks):
    """Eq. 5.1."""
    return gamma_cmdf + (gamma_kick - gamma_cmdf) * math.exp(-ks * (t_s - T_KICK_S))
