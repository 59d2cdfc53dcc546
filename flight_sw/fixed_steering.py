"""Fixed functionalized steering laws, for comparison (Sec. 5).

Logarithmic (Eq. 5.14): gamma_c = gamma_kick - M ln(t / t_kick).
Exponential (Eq. 5.1):  gamma_c = gamma_cmdf + (gamma_kick - gamma_cmdf) exp(-k_s (t - t_kick)).
Their constants are fitted before launch on the nominal zero-alpha reference (prelaunch.py).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from flight_sw.launch import T_KICK_S


@dataclass(frozen=True)
class LogarithmicSteering:
    gamma_kick: float
    slope: float

    def step(self, t_s: float) -> float:
        return self.gamma_kick - self.slope * math.log(t_s / T_KICK_S)


@dataclass(frozen=True)
class ExponentialSteering:
    gamma_kick: float
    gamma_cmdf: float
    ks: float

    def step(self, t_s: float) -> float:
        return self.gamma_cmdf + (self.gamma_kick - self.gamma_cmdf) * math.exp(
            -self.ks * (t_s - T_KICK_S))
