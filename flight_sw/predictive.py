"""Predictive/adaptive steering (Sec. 3.3, Fig. 3-1 and 3-3).

Every Nsteer steering cycles (point A) the predictor flies two zero-alpha trajectories to
burnout from the current state, interpolates the flight path angle that gives Q_desired
(gamma_simA) and propagates it over COUNTdelay cycles (gamma_simB, H_B). Between updates
gamma_p, H_p follow the zero-alpha equations (Eq. 3.8-3.9). At B, option 1 sets gamma_p =
gamma_simB (Eq. 3.6-3.7); option 2 spreads the correction over Nsteer cycles (Eq. 3.4-3.5,
3.10-3.11). The initial pass (Fig. 3-3) starts gamma_p, H_p from the current state, so the
first correction, like every later one, is applied as the option says.
Optional altitude compensation: gamma_c = gamma_p - K_H (H - H_p) (Eq. 3.12).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from flight_sw import vehicle_model as vm
from flight_sw.config import FswConfig
from flight_sw.predictor import INTEGRATORS, predictive_update, scaled_table
from flight_sw.wind_dol import sounding_table

STEER_PERIOD_S = 0.1


@dataclass
class PredictiveUpdate:
    """One update's numbers, kept for telemetry."""

    t_a_s: float
    gamma_sim1: float
    gamma_sim2: float
    q1_psf: float
    q2_psf: float
    h1_ft: float
    h2_ft: float
    gamma_sim_a: float
    gamma_sim_b: float
    h_b_ft: float
    kb: float
    k_h: float
    t_burnout_s: float


@dataclass
class PredictiveSteering:
    cfg: FswConfig
    gamma_p: float = 0.0
    h_p: float = 0.0
    k_h: float = 0.0
    cycle: int = 0                       # steering cycles since the first one
    pending: PredictiveUpdate | None = None
    pending_b_cycle: int = -1
    pending_dgamma: float = 0.0          # option 2: per-cycle corrections
    pending_dh: float = 0.0
    parcel_left: int = 0
    d_gamma_cor: float = 0.0
    d_h_cor: float = 0.0
    initialized: bool = False
    last_update: PredictiveUpdate | None = None
    updates: list = field(default_factory=list)
    # the day-of-launch sounding the predictor flies (fsw.wind_dol; wind_dol.NO_WIND: none)
    wind_table: np.ndarray = field(init=False)

    def __post_init__(self):
        cfg = self.cfg
        self.wind_table = sounding_table(cfg.wind_dol, cfg.wind_dol_direction,
                                         cfg.wind_dol_scale)

    def step(self, t_s: float, gamma: float, alt_ft: float, speed_fps: float,
             speed_prev_fps: float, mass_est: float, thrust_est: float,
             drag_scale: float = 1.0, thrust_slope: float = 0.0) -> float:
        """One steering cycle: returns gamma_c. ``drag_scale`` is the estimated factor on the
        stored drag (1 with fsw.drag_model = "fixed"), applied to the predictor's CA;
        ``thrust_slope`` the thrust ratio's trend per unit fraction burned (0: held)."""
        cfg = self.cfg
        Ts = STEER_PERIOD_S
        if self.initialized:
            # Eq. 3.8-3.9: zero-alpha propagation over the last cycle
            vbar = 0.5 * (speed_fps + speed_prev_fps)
            g_old = self.gamma_p
            self.gamma_p = g_old - (vm.G_FPS2 / vbar) * math.cos(g_old) * Ts
            self.h_p += vbar * math.sin(g_old) * Ts
        if self.cycle % cfg.nsteer == 0:
            upd = self._predict(t_s, gamma, alt_ft, speed_fps, mass_est, thrust_est,
                                drag_scale, thrust_slope)
            self.pending = upd
            self.pending_b_cycle = self.cycle + cfg.count_delay
            if not self.initialized:
                self.gamma_p, self.h_p = gamma, alt_ft
                self.initialized = True
            # Eq. 3.4-3.5 use gamma_p, H_p and H at point A
            self.pending_dgamma = (upd.gamma_sim_a - self.gamma_p) / cfg.nsteer
            self.pending_dh = (alt_ft - self.h_p) / cfg.nsteer
        if self.pending is not None and self.cycle == self.pending_b_cycle:
            upd = self.pending
            self.k_h = upd.k_h
            if cfg.update_option == 1:
                self.gamma_p, self.h_p = upd.gamma_sim_b, upd.h_b_ft      # Eq. 3.6-3.7
                self.parcel_left = 0
            else:
                self.d_gamma_cor, self.d_h_cor = self.pending_dgamma, self.pending_dh
                self.parcel_left = cfg.nsteer
            self.last_update = upd
            self.pending = None
        if self.parcel_left > 0:                                            # Eq. 3.10-3.11
            self.gamma_p += self.d_gamma_cor
            self.h_p += self.d_h_cor
            self.parcel_left -= 1
        self.cycle += 1
        gamma_c = self.gamma_p
        if cfg.altitude_compensation and self.last_update is not None:
            gamma_c -= self.k_h * (alt_ft - self.h_p)                     # Eq. 3.12
        return gamma_c

    def _predict(self, t_s, gamma, alt_ft, speed_fps, mass_est, thrust_est,
                 drag_scale=1.0, thrust_slope=0.0) -> PredictiveUpdate:
        cfg = self.cfg
        out = predictive_update(speed_fps, gamma, alt_ft, mass_est, thrust_est,
                                vm.NOMINAL_THRUST_TABLE, cfg.q_desired_psf, cfg.step_s,
                                INTEGRATORS[cfg.integrator], cfg.ca_scale * drag_scale,
                                cfg.pressure_scale,
                                cfg.count_delay * STEER_PERIOD_S, thrust_slope,
                                self.wind_table)
        g1, g2, q1, q2, h1, h2, g_a, g_b, h_b, kb, k_h = out
        tau_bo = float(scaled_table(vm.NOMINAL_THRUST_TABLE, mass_est, kb, thrust_slope)[-1, 0])
        upd = PredictiveUpdate(t_s, g1, g2, q1, q2, h1, h2, g_a, g_b, h_b, kb, k_h, t_s + tau_bo)
        self.updates.append(upd)
        return upd
