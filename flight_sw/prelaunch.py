"""Prelaunch computations: kick targeting and the fixed steering fits (Sec. 2.5.1, 5.2.1, 5.3.1).

Before launch the flight software flies its own model of the nominal flight (nominal thrust,
vertical launch, no wind): the kick as a point mass following the attitude program, then the
zero-alpha trajectory to burnout with the predictor. It iterates

* theta_0 so that the velocity meets the attitude at the end of the kick (alpha(12 s) = 0),
* gamma_kickf so that the zero-alpha continuation reaches Q_desired at burnout (Sec. 5.2.1),

and from that reference trajectory fits the logarithmic slope M (Eq. 5.15) and the exponential
k_s and gamma_cmdf (Eq. 5.12-5.13, at max q and just before tailoff). The kick table
(:func:`kick_table`, flight_sw/launch.py) repeats the kick's targeting for each launch angle of
the launch maneuver's program (~3 ms each). With a sounding and the path of zero air-relative
alpha (fsw.wind_path = "air") every row's end moves by :func:`wind_kick_offset`.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np
from numba import njit

from flight_sw import _numba_cache
from flight_sw import vehicle_model as vm
from flight_sw.launch import (KT_GAMMA, KT_GAMMA_KICKF, KT_LAUNCH, KT_T_HOLD, KT_T_PITCH,
                              KT_KB, KT_THETA_0, PROGRAMS, T_KICK_S, KickProgram,
                              kick_theta_cmd)
from flight_sw.predictor import RK4, integrate, predict_burnout, scaled_table
from flight_sw.wind_dol import NO_WIND
from links.jit import KERNEL

RAIL_LENGTH_FT = 30.0         # the launcher, known to the flight software
KICK_STEP_S = 0.01


@njit(**KERNEL)
def kick_flight(theta_launch, theta_0, gamma_kickf, nom_tab, t_end, t_hold_s, t_pitch_s):
    """Point-mass model of the kick, attitude = program: (V, gamma, H, m) at t_end."""
    out = kick_history(theta_launch, theta_0, gamma_kickf, nom_tab, t_end, t_hold_s, t_pitch_s)
    return out[0], out[1], out[2], out[3]


@njit(**KERNEL)
def kick_history(theta_launch, theta_0, gamma_kickf, nom_tab, t_end, t_hold_s, t_pitch_s):
    """As kick_flight, plus gamma every 0.1 s: (V, gamma, H, m, times, gammas)."""
    h = KICK_STEP_S
    t = 0.0
    v = 0.0
    gam = theta_launch
    alt = 0.0
    dist = 0.0
    m = nom_tab[0, 2]
    g = vm.G_FPS2
    n = int(round(t_end / h))
    times = np.empty(n // 10 + 1)
    gammas = np.empty(n // 10 + 1)
    for k in range(n):
        if k % 10 == 0:
            times[k // 10] = (k // 10) * (10 * h)
            gammas[k // 10] = gam
        t = k * h
        f = 0.0
        # nominal thrust vs time (linear between rows)
        for i in range(1, nom_tab.shape[0]):
            if t <= nom_tab[i, 0]:
                fr = (t - nom_tab[i - 1, 0]) / (nom_tab[i, 0] - nom_tab[i - 1, 0])
                f = nom_tab[i - 1, 1] + fr * (nom_tab[i, 1] - nom_tab[i - 1, 1])
                break
        fp = f - vm.pressure_est(alt, 1.0) * vm.NOZZLE_AREA_FT2
        if fp < 0.0:
            fp = 0.0
        theta = kick_theta_cmd(t, theta_launch, theta_0, gamma_kickf, t_hold_s, t_pitch_s)
        if dist < RAIL_LENGTH_FT:
            acc = fp / m - g * math.sin(theta_launch)
            if acc > 0.0 or v > 0.0:
                v += acc * h
                dist += v * h
                alt += v * math.sin(theta_launch) * h
            gam = theta_launch
        else:
            alpha = theta - gam
            q = 0.5 * vm.density_est(alt, 1.0) * v * v
            s = vm.REF_AREA_FT2
            mach = vm.mach_est(v, alt)
            cn = vm.interp(vm.CN_ALPHA_VS_MACH, mach)
            dv = (fp * math.cos(alpha) - q * s * vm.ca_est(v, 1.0)) / m - g * math.sin(gam)
            dg = (fp * math.sin(alpha) + q * s * cn * alpha) / (m * v) - g * math.cos(gam) / v
            v += dv * h
            gam += dg * h
            alt += v * math.sin(gam) * h
        m -= f / (vm.ISP_S * g) * h
    times[n // 10] = n * h
    gammas[n // 10] = gam
    return v, gam, alt, m, times, gammas


@dataclass(frozen=True)
class Reference:
    """The prelaunch reference trajectory and everything fitted to it."""

    theta_0: float
    gamma_kickf: float
    v_kick_fps: float
    alt_kick_ft: float
    mass_kick_slug: float
    q_burnout_psf: float
    t_burnout_s: float
    times_s: np.ndarray          # zero-alpha reference from t_kick to burnout
    gamma_rad: np.ndarray
    vel_fps: np.ndarray
    alt_ft: np.ndarray
    qbar_psf: np.ndarray
    log_slope: float             # M, Eq. 5.15 (natural log)
    exp_ks: float                # k_s, Eq. 5.12
    exp_gamma_cmdf: float        # gamma_cmdf, Eq. 5.13
    t_maxq_s: float


def _zero_alpha_q(v, gam, alt, m, nom_tab, wtab=NO_WIND, air_path=False):
    tab = scaled_table(nom_tab, m, 1.0, 0.0, vm.ISP_S)
    return predict_burnout(v, gam, alt, m, tab, 0.1, RK4, 1.0, 1.0, wtab, vm.ISP_S, air_path)[3]


def wind_kick_offset(ref: "Reference", wtab: np.ndarray, q_desired_psf: float) -> float:
    """How much the kick's flight path angle at 12 s moves for a sounding's wind when the path
    is zero air-relative alpha and sideslip (fsw.wind_path = "air"), rad: the gamma at the
    reference's 12 s state whose continuation through the wind (predictor._air_deriv, from
    heading 0) reaches Q_desired, less the calm reference's. A tail wind lofts that path, so
    the kick ends lower; a head wind, or a cross wind's drift, bends it down."""
    v, alt, m, g0 = ref.v_kick_fps, ref.alt_kick_ft, ref.mass_kick_slug, ref.gamma_kickf
    tab = vm.NOMINAL_THRUST_TABLE
    g_w = _secant(lambda g: _zero_alpha_q(v, g, alt, m, tab, wtab, True) - q_desired_psf,
                  g0 - math.radians(1.0), g0 + math.radians(1.0), 0.01)
    return g_w - g0


def offset_kick_table(times: np.ndarray, table: np.ndarray, dgamma: float) -> np.ndarray:
    """A copy of a kick table whose rows end ``dgamma`` (rad) away: gamma_kickf moved by it,
    the reference velocity direction by it times the fraction of the kick after the pitchover
    (0 at its end, the whole at 12 s)."""
    out = table.copy()
    out[:, :, KT_GAMMA_KICKF] += dgamma
    t_pitch = table[0, 0, KT_T_PITCH]
    ramp = np.clip((times - t_pitch) / (T_KICK_S - t_pitch), 0.0, 1.0)
    out[:, :, KT_GAMMA:] += dgamma * ramp
    return np.ascontiguousarray(out)


def _secant(fun, x0, x1, tol, iters=30):
    f0, f1 = fun(x0), fun(x1)
    for _ in range(iters):
        if abs(f1) < tol or f1 == f0:
            break
        x0, x1, f0 = x1, x1 - f1 * (x1 - x0) / (f1 - f0), f1
        f1 = fun(x1)
    return x1


def _motor_table(kb: float) -> np.ndarray:
    """The stored nominal thrust table at thrust level ``kb``, its times by Eq. A.7."""
    if kb == 1.0:
        return vm.NOMINAL_THRUST_TABLE
    return scaled_table(vm.NOMINAL_THRUST_TABLE, vm.M0_SLUG, kb, 0.0, vm.ISP_S)


def target_kick(q_desired_psf: float, theta_launch: float, program: KickProgram,
                kb: float = 1.0, guess: tuple[float, float] | None = None
                ) -> tuple[float, float]:
    """(theta_0, gamma_kickf) for alpha(12 s) = 0 and Q(burnout) = Q_desired, thrust level
    ``kb`` (the nominal table scaled, its times by Eq. A.7), no wind, launched at
    ``theta_launch`` with ``program``'s pitchover; ``guess``, a neighbouring row's answer,
    starts the search."""
    tab = _motor_table(kb)
    th, tp = program.t_hold_s, program.t_pitchover_end_s
    d0 = guess[0] - guess[1] if guess else math.radians(9.0)

    def theta0_for(gk):
        # velocity meets attitude at the end of the kick
        return _secant(lambda th0: kick_flight(theta_launch, th0, gk, tab, T_KICK_S, th, tp)[1]
                       - gk, gk + d0 - math.radians(1.0), gk + d0 + math.radians(1.0), 1e-7)

    def q_miss(gk):
        th0 = theta0_for(gk)
        v, gam, alt, m = kick_flight(theta_launch, th0, gk, tab, T_KICK_S, th, tp)
        return _zero_alpha_q(v, gam, alt, m, tab) - q_desired_psf

    g0 = guess[1] if guess else math.radians(67.0)
    gk = _secant(q_miss, g0 - math.radians(1.0), g0 + math.radians(1.0), 0.01)
    return theta0_for(gk), gk


def kick_table(q_desired_psf: float, program: KickProgram) -> tuple[np.ndarray, np.ndarray]:
    """The launch maneuver's kick table (flight_sw/launch.py ``KT_*`` columns), indexed
    [thrust level, launch angle] over ``program``'s grids, each row the kick targeted for
    that motor and launch; with the times of its reference columns: (times, table)."""
    th, tp = program.t_hold_s, program.t_pitchover_end_s
    levels = []
    for kb in program.kb_grid:
        tab = _motor_table(kb)
        rows = []
        guess = None
        for angle_deg in program.launch_grid_deg:
            la = math.radians(angle_deg)
            th0, gk = guess = target_kick(q_desired_psf, la, program, kb, guess)
            v, gam, alt, m, times, gammas = kick_history(la, th0, gk, tab, T_KICK_S, th, tp)
            q_bo = _zero_alpha_q(v, gam, alt, m, tab)
            if not (abs(q_bo - q_desired_psf) < 1.0 and abs(gam - gk) < 1e-5):
                raise ValueError(
                    f"fsw.q_desired_psf: no launch maneuver reaches {q_desired_psf:g} psf at "
                    f"burnout from a {angle_deg:g} deg launch at thrust level {kb:g} "
                    f"(the best found: {q_bo:.0f} psf)")
            row = np.empty(KT_GAMMA + gammas.size)
            row[KT_LAUNCH], row[KT_THETA_0], row[KT_GAMMA_KICKF] = la, th0, gk
            row[KT_T_HOLD], row[KT_T_PITCH], row[KT_KB] = th, tp, kb
            row[KT_GAMMA:] = gammas
            rows.append(row)
        levels.append(rows)
    return times, np.ascontiguousarray(np.array(levels))


def stored_kick_table(q_desired_psf: float, program: KickProgram
                      ) -> tuple[np.ndarray, np.ndarray]:
    """``kick_table``, computed once per machine and version (~2 s for the targeted
    program's 6 x 71 rows) and kept beside the compiled kernels; a missing or unreadable
    file is computed again. Written whole (a temporary file, then renamed): two processes
    starting at once each write a complete file."""
    path = _numba_cache.cache_file(f"kick-{program.name}-{q_desired_psf!r}")
    try:
        with np.load(path) as z:
            return z["times"], z["table"]
    except (OSError, KeyError, ValueError):
        pass
    times, table = kick_table(q_desired_psf, program)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f"{path.stem}.{os.getpid()}.tmp.npz")
        np.savez(tmp, times=times, table=table)
        os.replace(tmp, path)
    except OSError:
        pass                          # a read-only cache: compute again next time
    return times, table


def build_reference(q_desired_psf: float, program: KickProgram = PROGRAMS["targeted"]
                    ) -> Reference:
    """The reference of the nominal flight (90 deg launch, ``program``'s pitchover), whose
    zero-alpha continuation the fixed steering laws are fitted to."""
    tab = vm.NOMINAL_THRUST_TABLE
    th0, gk = target_kick(q_desired_psf, math.pi / 2, program)
    v, gam, alt, m = kick_flight(math.pi / 2, th0, gk, tab, T_KICK_S, program.t_hold_s,
                                 program.t_pitchover_end_s)
    stab = scaled_table(tab, m, 1.0, 0.0, vm.ISP_S)
    tau_bo = float(stab[-1, 0])
    n = int(math.floor(tau_bo / 0.1))
    taus = np.concatenate([np.arange(n + 1) * 0.1, [tau_bo]])
    gams, vels, alts, qs = [gk], [v], [alt], [0.5 * vm.density_est(alt, 1.0) * v * v]
    state = (v, gk, alt, m)
    for i in range(1, len(taus)):
        # integrate segment by segment on the same thrust table (times relative to t_kick)
        seg = stab.copy()
        seg[:, 0] -= taus[i - 1]
        state = integrate(state[0], state[1], state[2], state[3], seg, taus[i] - taus[i - 1],
                          0.1, RK4, 1.0, 1.0, NO_WIND, vm.ISP_S)
        gams.append(state[1])
        vels.append(state[0])
        alts.append(state[2])
        qs.append(0.5 * vm.density_est(state[2], 1.0) * state[0] ** 2)
    times = T_KICK_S + taus
    gams, vels, alts, qs = np.array(gams), np.array(vels), np.array(alts), np.array(qs)
    t_bo = T_KICK_S + tau_bo
    # Eq. 5.15: M from the initial and final points of the reference
    log_slope = (gk - gams[-1]) / math.log(t_bo / T_KICK_S)
    # Eq. 5.12-5.13 at max q (t1) and just before tailoff (t2)
    i1 = int(np.argmax(qs))
    t_tailoff = T_KICK_S + float(stab[-2, 0])
    i2 = int(np.searchsorted(times, t_tailoff) - 1)
    t1, t2 = times[i1], times[i2]
    ks = math.log(vels[i2] * math.cos(gams[i1]) / (vels[i1] * math.cos(gams[i2]))) / (t2 - t1)
    g_cmdf = gk - vm.G_FPS2 * math.cos(gams[i1]) * math.exp(ks * (t1 - T_KICK_S)) / (vels[i1] * ks)
    return Reference(theta_0=th0, gamma_kickf=gk, v_kick_fps=v, alt_kick_ft=alt, mass_kick_slug=m,
                     q_burnout_psf=float(qs[-1]), t_burnout_s=t_bo, times_s=times,
                     gamma_rad=gams, vel_fps=vels, alt_ft=alts, qbar_psf=qs, log_slope=log_slope, exp_ks=ks,
                     exp_gamma_cmdf=g_cmdf, t_maxq_s=float(t1))
