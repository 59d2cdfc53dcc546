"""Linear stability analysis of the pitch control loop, and the design of K_c (Sec. 6.1-6.4).

At a point of the nominal trajectory the loop is linearised (rigid body, small alpha):

    alpha' = q - (Z_alpha alpha - F' delta) / (m V),   Z_alpha = q S (CN_alpha - CA) + F'
    q'     = (M_alpha alpha + M_delta delta) / I,     M_alpha = q S CN_alpha l_cp, M_delta = F' l_cg

with the nozzle actuator wn^2 / (s^2 + 2 zeta wn s + wn^2), 10 ms sampling as a zero-order
hold plus the 5 ms computational delay, the IMU's frame averaging A(s) = (1 - e^-sT)/(sT) in
the measured signals, and the 4 rad/s complementary filters (the rate estimator blends the
frame-averaged delta-theta rate below 4 rad/s with the model rate above it). Control law:

    delta_c = K_c [(1 + K_i/s)(alpha_c - alpha_est) - K_fb q_est]

With the steering loop closed, alpha_c = -K'_st K_st (1 + K_int/s) S(s) gamma, where S(s) is
the 10 Hz steering sample-and-hold and the 10-cycle flare-in (two 0.1 s averages) and
K'_st is Eq. D.17: the steering loop in parallel with the alpha feedback, as in Eq. 6.5.

The open loop is broken at the actuator input. K_c is set at each design point (t = 12.0,
24.0, 31.1, 42.5 s) for a 6 dB high-frequency gain margin; the objectives are a gain margin of
at least 6 dB at both -180 deg crossings and 30 deg of phase margin, with and without steering.

    rtsim stability             # margins with the stored schedule
    rtsim stability --design    # design K_c, print the schedule to store

(``python -m flight_sw.stability [--design]`` is the same, with the project's .venv python:
the flight software's model needs numba.)

Columns: t, the design time (s); K_c (rad/rad); GM lo, GM hi, the gain margins at the low- and
high-frequency -180 deg crossings (dB); PM, the smallest phase margin (deg); w_gc, the gain
crossover (rad/s); then GM lo, GM hi and PM again with the steering loop closed.

**With the actuator's limits.** The linear loop cannot see the nozzle's 40 deg/s rate limit
(nor its 6 deg stop): at the 21 rad/s crossover the rate limit is reached at ~1.8 deg of
command amplitude, and a rate-limited actuator lags. The second table replaces the actuator by
its describing function N(A, w): the first harmonic of the limited actuator's response to a
command A sin(wt), simulated over whole periods (``actuator_harmonic``; where neither limit
can be reached, the linear actuator times the stop's own describing function). A is the
controller's output, the break point, ahead of the 6 deg stop: above 6 deg the command is
saturated. Harmonic balance, 1 + L(jw, A) = 0, is a limit cycle of amplitude A at w, so a
margin near 0 at some A warns of one. The last lines give, per design point, the largest
amplitude at which the objectives still hold, and the amplitude and frequency at which the
loop comes closest to a limit cycle: a saturated command (8-12 deg) at ~10 rad/s, where the
nozzle runs stop to stop at its rate limit. Flights show that cycle (the thesis's terminal
step on the 10 % gradient, tests/run/test_transitions.py).
"""
from __future__ import annotations

import argparse
import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from flight_sw import vehicle_model as vm
from flight_sw.alpha_command import K_INT, K_ST, k_prime_st
from flight_sw.control import (ACTUATOR_WN, ACTUATOR_ZETA, K_FB_S, K_I, KC_SCHEDULE,
                               NOZZLE_LIMIT_RAD, NOZZLE_RATE_LIMIT_RPS, kc_for_mass)
from flight_sw.core import reference_for
from flight_sw.launch import T_KICK_S
from flight_sw.vehicle_estimate import estimate_vehicle
from links.jit import KERNEL
from links.messages import COMMAND_DELAY_NS, FRAME_S, STEER_PERIOD_S

DESIGN_TIMES_S = (12.0, 24.0, 31.1, 42.5)
T = FRAME_S                              # the control cycle: one link frame
DELAY_S = COMMAND_DELAY_NS / 1e9         # a command acts 5 ms after its frame
WN, ZETA = ACTUATOR_WN, ACTUATOR_ZETA
W_CROSS = 4.0
GM_TARGET_DB = 6.0
DESIGN_GM_DB = 6.05        # designed a little above the objective, so the stored 3 decimals keep it
OMEGA = np.logspace(-2.5, math.log10(250.0), 6000)
PM_TARGET_DEG = 30.0
# the nozzle actuator's rate limit (Sec. 2.1.1); its position stop is the command's, 6 deg
RATE_LIMIT_RPS = NOZZLE_RATE_LIMIT_RPS
# command amplitudes at the break point: the controller's output, ahead of the 6 deg stop
DF_AMPLITUDES_DEG = (0.5, 1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 10.0, 12.0, 20.0)
DF_EVERY = 8              # OMEGA's points per simulated one (actuator_df)


@dataclass(frozen=True)
class Margins:
    t_s: float
    kc: float
    gm_low_db: float      # gain reduction to instability at the low-frequency -180 crossing
    gm_high_db: float     # gain increase to instability at the high-frequency -180 crossing
    pm_deg: float         # smallest phase margin over the gain crossovers
    w_gc: float           # gain crossover, rad/s


def design_point_vehicle(t_s: float):
    """Vehicle estimate and speed on the flight software's nominal reference at t_s."""
    ref = reference_for(1200.0)
    tab = vm.NOMINAL_THRUST_TABLE
    # nominal mass and thrust at t_s from the stored table (thrust linear in time)
    f_vac = float(np.interp(t_s, tab[:, 0], tab[:, 1]))
    m = _nominal_mass(t_s)
    if t_s <= T_KICK_S:
        v = ref.v_kick_fps
        alt = ref.alt_kick_ft
    else:
        v = float(np.interp(t_s, ref.times_s, ref.vel_fps))
        alt = float(np.interp(t_s, ref.times_s, ref.alt_ft))
    return estimate_vehicle(m, f_vac, v, alt), v


def _nominal_mass(t_s: float) -> float:
    tab = vm.NOMINAL_THRUST_TABLE
    for i in range(1, tab.shape[0]):
        if t_s <= tab[i, 0]:
            tau = t_s - tab[i - 1, 0]
            slope = (tab[i, 1] - tab[i - 1, 1]) / (tab[i, 0] - tab[i - 1, 0])
            impulse = tab[i - 1, 1] * tau + 0.5 * slope * tau * tau
            return float(tab[i - 1, 2] - impulse / (vm.ISP_S * vm.G_FPS2))
    return float(tab[-1, 2])


def open_loop(veh, v: float, kc: float, steering: bool, w: np.ndarray = OMEGA,
              actuator: np.ndarray | None = None) -> np.ndarray:
    """L(jw), loop broken at the actuator input (negative feedback: closed loop = 1 + L);
    ``actuator``, its response on ``w`` (default: linear_actuator; actuator_df: a limited
    one's describing function)."""
    s = 1j * w
    m, I = veh.mass_slug, veh.inertia_slug_ft2
    z_a = veh.qbar_psf * vm.REF_AREA_FT2 * (veh.cn_alpha - veh.ca) + veh.thrust_lbf
    a11, a12, b1 = -z_a / (m * v), 1.0, veh.thrust_lbf / (m * v)
    a21, b2 = veh.m_alpha / I, veh.m_delta / I
    # [alpha, q] per unit delta: (sI - A)^-1 B
    det = (s - a11) * s - a12 * a21
    alpha = ((s) * b1 + a12 * b2) / det
    q = (a21 * b1 + (s - a11) * b2) / det
    gamma = (q / s) - alpha                           # gamma = theta - alpha
    avg = (1.0 - np.exp(-s * T)) / (s * T)            # frame-averaged increments
    lf = W_CROSS / (s + W_CROSS)
    alpha_est = alpha * avg
    q_est = lf * q * avg + (1.0 - lf) * q
    act = linear_actuator(w) if actuator is None else actuator
    hold = np.exp(-s * DELAY_S) * (1.0 - np.exp(-s * T)) / (s * T)
    pi = 1.0 + K_I / s
    fb = alpha_est
    if steering:
        kp = k_prime_st(veh.qbar_psf, veh.cn_alpha, veh.ca, veh.thrust_lbf, veh.l_cp_ft,
                        veh.l_cg_ft, veh.mass_slug, v)
        samp = ((1.0 - np.exp(-s * STEER_PERIOD_S)) / (s * STEER_PERIOD_S)) ** 2 * np.exp(-s * T)
        fb = fb + kp * K_ST * (1.0 + K_INT / s) * samp * gamma * avg
    return kc * hold * act * (pi * fb + K_FB_S * q_est)


def margins(L: np.ndarray, w: np.ndarray = OMEGA) -> tuple[float, float, float, float]:
    """(GM low dB, GM high dB, PM deg, gain crossover) of an open loop sampled on w."""
    phase = np.unwrap(np.angle(L))
    mag_db = 20.0 * np.log10(np.abs(L))
    # -180 deg crossings (mod 360)
    k = np.floor((phase + math.pi) / (2 * math.pi))
    idx = np.nonzero(np.diff(k) != 0)[0]
    gms = []
    for i in idx:
        f = _frac(phase[i], phase[i + 1], (k[i + 1] if phase[i + 1] > phase[i] else k[i]) * 2 * math.pi - math.pi)
        gms.append((w[i] + f * (w[i + 1] - w[i]), mag_db[i] + f * (mag_db[i + 1] - mag_db[i])))
    # The highest-frequency crossing is where added gain destabilises (margin: how far |L| sits
    # below 1); the lower ones, of the unstable airframe, are where lost gain does (margin: how
    # far |L| sits above 1). A negative margin means the loop is unstable there.
    gm_high = -gms[-1][1] if gms else math.inf
    gm_low = min((g for _, g in gms[:-1]), default=math.inf)
    gc = np.nonzero(np.diff(np.sign(mag_db)) != 0)[0]
    if len(gc):
        # Crossings above the last gain crossover, where |L| < 1 throughout, are all ones that
        # added gain would reach (a rate-limited actuator's phase keeps falling there): the
        # nearest to 0 dB is the margin, and none of them is a lost-gain one.
        w_last = w[gc[-1]]
        above = [g for wc, g in gms if wc > w_last]
        if above:
            gm_high = -max(above)
            gm_low = min((g for wc, g in gms if wc <= w_last), default=math.inf)
    pms, wgc = [], math.nan
    for i in gc:
        f = _frac(mag_db[i], mag_db[i + 1], 0.0)
        ph = phase[i] + f * (phase[i + 1] - phase[i])
        pm = math.degrees((ph + math.pi + math.pi) % (2 * math.pi) - math.pi)
        pms.append(abs(pm))
        wgc = w[i] + f * (w[i + 1] - w[i])
    return gm_low, gm_high, (min(pms) if pms else math.inf), wgc


def _frac(a: float, b: float, target: float) -> float:
    return 0.0 if b == a else (target - a) / (b - a)


def analyse(t_s: float, kc: float, steering: bool, actuator_df: np.ndarray | None = None
            ) -> Margins:
    """Margins at design time ``t_s``; ``actuator_df`` (N(A, w) on OMEGA) replaces the linear
    actuator by a limited one's describing function."""
    veh, v = design_point_vehicle(t_s)
    gl, gh, pm, wgc = margins(open_loop(veh, v, kc, steering, actuator=actuator_df))
    return Margins(t_s, kc, gl, gh, pm, wgc)


# ---- the actuator's rate and position limits: describing functions ----------------------------
def linear_actuator(w: np.ndarray = OMEGA) -> np.ndarray:
    s = 1j * w
    return WN ** 2 / (s ** 2 + 2.0 * ZETA * WN * s + WN ** 2)


@njit(**KERNEL)
def actuator_harmonic(amp_rad, w, wn, zeta, pos_limit, rate_limit):
    """N(A, w): the first harmonic of the limited actuator's position for the command
    A sin(w t), over A (complex: gain and phase). The actuator is the plant's second-order
    nozzle, delta'' = wn^2 (delta_c - delta) - 2 zeta wn delta', command clipped to the stop,
    no acceleration further into a rate stop, hard stops on rate and position (the plant's own
    rules, rt_sim/plant/actuator.py, as the flight software's designers model them). Simulated
    at 800 steps a period for 6 periods; the last 2 are analysed."""
    period = 2.0 * math.pi / w
    n = 800
    dt = period / n
    d = 0.0
    dd = 0.0
    a = 0.0
    b = 0.0
    settle, measured = 4, 2
    for k in range((settle + measured) * n):
        t = k * dt
        c = amp_rad * math.sin(w * (t + 0.5 * dt))
        c = max(-pos_limit, min(pos_limit, c))
        acc = wn * wn * (c - d) - 2.0 * zeta * wn * dd
        if (dd >= rate_limit and acc > 0.0) or (dd <= -rate_limit and acc < 0.0):
            acc = 0.0
        dd = max(-rate_limit, min(rate_limit, dd + acc * dt))       # semi-implicit Euler
        d += dd * dt
        if d > pos_limit:
            d = pos_limit
            dd = min(dd, 0.0)
        elif d < -pos_limit:
            d = -pos_limit
            dd = max(dd, 0.0)
        if k >= settle * n:
            tm = t + dt
            b += d * math.sin(w * tm) * dt
            a += d * math.cos(w * tm) * dt
    span = measured * period
    return complex(2.0 * b / span, 2.0 * a / span) / amp_rad


def saturation_gain(amp_rad: float, limit_rad: float = NOZZLE_LIMIT_RAD) -> float:
    """The describing function of the command's stop: 1 up to it, then
    (2 / pi) [asin(r) + r sqrt(1 - r^2)], r = limit / A."""
    if amp_rad <= limit_rad:
        return 1.0
    r = limit_rad / amp_rad
    return (2.0 / math.pi) * (math.asin(r) + r * math.sqrt(1.0 - r * r))


def actuator_df(amp_rad: float, w: np.ndarray = OMEGA) -> np.ndarray:
    """N(A, w) on ``w`` for a command of amplitude A ahead of the 6 deg stop. Where the clipped
    command cannot bring the actuator near either limit (its rate, A' w |act|, under 70 % of
    the limit and its position, A' |act|, 2 % past the stop at most, A' = min(A, stop)), the
    stop's own describing function times the linear actuator: below resonance |act| exceeds 1
    by less, and a stop clipping that little is no nonlinearity. Elsewhere simulated
    (actuator_harmonic)."""
    lin = linear_actuator(w)
    out = lin * saturation_gain(amp_rad)
    mag = np.abs(lin)
    a_cmd = min(amp_rad, NOZZLE_LIMIT_RAD)
    idx = np.nonzero((a_cmd * w * mag > 0.7 * RATE_LIMIT_RPS)
                     | (a_cmd * mag > 1.02 * NOZZLE_LIMIT_RAD))[0]
    if len(idx) == 0:
        return out
    # simulated at every DF_EVERY-th of those frequencies (and the last), gain and phase
    # interpolated in log w between them: N is smooth in w, and a simulation costs 5,000 steps
    sim = np.unique(np.append(idx[::DF_EVERY], idx[-1]))
    n_sim = _harmonics(amp_rad, np.ascontiguousarray(w[sim]), WN, ZETA, NOZZLE_LIMIT_RAD,
                       RATE_LIMIT_RPS)
    lw = np.log(w)
    gain = np.interp(lw[idx], lw[sim], np.log(np.abs(n_sim)))
    phase = np.interp(lw[idx], lw[sim], np.unwrap(np.angle(n_sim)))
    out[idx] = np.exp(gain + 1j * phase)
    return out


@njit(**KERNEL)
def _harmonics(amp_rad, ws, wn, zeta, pos_limit, rate_limit):
    out = np.empty(ws.shape[0], dtype=np.complex128)
    for i in range(ws.shape[0]):
        out[i] = actuator_harmonic(amp_rad, ws[i], wn, zeta, pos_limit, rate_limit)
    return out


def meets_objectives(m: Margins) -> bool:
    """6 dB at both -180 deg crossings and 30 deg of phase margin (Sec. 6.1)."""
    return min(m.gm_low_db, m.gm_high_db) >= GM_TARGET_DB and m.pm_deg >= PM_TARGET_DEG


@dataclass(frozen=True)
class LimitedMargins:
    """One design point's loop with the limited actuator at one command amplitude."""

    amplitude_deg: float
    alone: Margins          # the attitude loop
    steering: Margins       # with the steering loop closed


def limited_margins(schedule: np.ndarray = KC_SCHEDULE,
                    amplitudes_deg=DF_AMPLITUDES_DEG) -> list[list[LimitedMargins]]:
    """Per design point, the margins at each command amplitude."""
    dfs = {a: actuator_df(math.radians(a)) for a in amplitudes_deg}
    out = []
    for t in DESIGN_TIMES_S:
        kc = kc_for_mass(_nominal_mass(t), schedule)
        out.append([LimitedMargins(a, analyse(t, kc, False, dfs[a]), analyse(t, kc, True, dfs[a]))
                    for a in amplitudes_deg])
    return out


def holds(lm: LimitedMargins) -> bool:
    """The objectives, with and without steering, at one amplitude."""
    return meets_objectives(lm.alone) and meets_objectives(lm.steering)


def largest_amplitude_deg(t_s: float, schedule: np.ndarray = KC_SCHEDULE, lo_deg: float = 0.0,
                          hi_deg: float = math.degrees(NOZZLE_LIMIT_RAD)) -> float:
    """The largest command amplitude (deg, to 0.05) at which the objectives hold with and
    without steering at ``t_s``, searched between ``lo_deg`` (where they hold) and ``hi_deg``;
    ``hi_deg`` if they hold there."""
    kc = kc_for_mass(_nominal_mass(t_s), schedule)

    def ok(a_deg: float) -> bool:
        df = actuator_df(math.radians(a_deg))
        return holds(LimitedMargins(a_deg, analyse(t_s, kc, False, df),
                                    analyse(t_s, kc, True, df)))
    if ok(hi_deg):
        return hi_deg
    lo, hi = lo_deg, hi_deg
    while hi - lo > 0.05:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def design_kc(t_s: float) -> float:
    """K_c giving DESIGN_GM_DB of high-frequency gain margin (no steering)."""
    lo, hi = 0.05, 50.0
    for _ in range(60):
        mid = math.sqrt(lo * hi)
        if analyse(t_s, mid, False).gm_high_db > DESIGN_GM_DB:
            lo = mid
        else:
            hi = mid
    return math.sqrt(lo * hi)


def schedule_margins(schedule: np.ndarray = KC_SCHEDULE) -> list[tuple[Margins, Margins]]:
    rows = []
    for t in DESIGN_TIMES_S:
        kc = kc_for_mass(_nominal_mass(t), schedule)
        rows.append((analyse(t, kc, False), analyse(t, kc, True)))
    return rows


# the table's columns: (name, unit) of each, as they are printed
COLUMNS = (("t", "s"), ("K_c", ""), ("GM lo", "dB"), ("GM hi", "dB"), ("PM", "deg"),
           ("w_gc", "rad/s"), ("with steering: GM lo", "dB"), ("GM hi", "dB"), ("PM", "deg"))


# the limited-actuator table's: the command amplitude in K_c's place
LIMITED_COLUMNS = (("t", "s"), ("A", "deg")) + COLUMNS[2:]
LIMITED_TITLE = ("With the actuator's 40 deg/s rate limit and 6 deg stop (describing function), "
                 "at command amplitude A:")


def table_header(columns=COLUMNS) -> str:
    """Two lines: the column names, then their units, aligned with the rows."""
    widths = (6, 6, 6, 6, 6, 6, 20, 6, 6)
    lines = []
    for part in (0, 1):
        cells = [f"{c[part]:>{w}}" for c, w in zip(columns, widths)]
        lines.append(" ".join(cells[:2]) + " | " + " ".join(cells[2:6]) + " | "
                     + " ".join(cells[6:]))
    return "\n".join(lines)


def _row(t_s: float, second: str, a: Margins, b: Margins) -> str:
    return (f"{t_s:6.1f} {second} | {a.gm_low_db:6.2f} {a.gm_high_db:6.2f} {a.pm_deg:6.1f} "
            f"{a.w_gc:6.2f} | {b.gm_low_db:20.2f} {b.gm_high_db:6.2f} {b.pm_deg:6.1f}")


def print_table(rows) -> None:
    print(table_header())
    for a, b in rows:
        print(_row(a.t_s, f"{a.kc:6.3f}", a, b))


def print_limited_table(rows, largest_deg) -> None:
    """The limited-actuator margins (limited_margins) and, per design point, the largest
    amplitude meeting the objectives (largest_amplitude_deg)."""
    print(LIMITED_TITLE)
    print(table_header(LIMITED_COLUMNS))
    for point in rows:
        for lm in point:
            print(_row(lm.alone.t_s, f"{lm.amplitude_deg:6.2f}", lm.alone, lm.steering))
    print(f"6 dB and {PM_TARGET_DEG:g} deg hold up to a command amplitude of "
          + ", ".join(f"{a:.2f} deg at {t:g} s" for t, a in zip(DESIGN_TIMES_S, largest_deg)))
    lm, m = closest_to_a_limit_cycle(rows)
    print(f"closest to a limit cycle: PM {m.pm_deg:.1f} deg, GM hi {m.gm_high_db:.2f} dB at "
          f"A = {lm.amplitude_deg:g} deg, {m.w_gc:.1f} rad/s (t = {m.t_s:g} s"
          f"{', with steering' if m is lm.steering else ''})")


def closest_to_a_limit_cycle(rows) -> tuple[LimitedMargins, Margins]:
    """The row and loop (alone or with steering) of the least phase margin."""
    return min(((lm, m) for point in rows for lm in point for m in (lm.alone, lm.steering)),
               key=lambda pair: pair[1].pm_deg)


def run(design: bool = False) -> None:
    """Print the margins with the stored schedule, or (``design``) design K_c at the four
    points, print the schedule to store and its margins (``rtsim stability [--design]``)."""
    if design:
        pts = [(_nominal_mass(t), design_kc(t)) for t in DESIGN_TIMES_S]
        sched = np.array(sorted(pts))
        print("KC_SCHEDULE = np.array([")
        for m, k in sched:
            print(f"    [{m:.1f}, {k:.3f}],")
        print("])")
    else:
        sched = KC_SCHEDULE
    print_table(schedule_margins(sched))
    print()
    rows = limited_margins(sched)
    largest = []
    for t, point in zip(DESIGN_TIMES_S, rows):
        # bracket the search by the table's amplitudes: the last that holds, the first that not
        passing = [lm.amplitude_deg for lm in point if holds(lm)]
        failing = [lm.amplitude_deg for lm in point if not holds(lm)]
        largest.append(largest_amplitude_deg(t, sched, max(passing, default=0.0),
                                             min(failing, default=point[-1].amplitude_deg)))
    print_limited_table(rows, largest)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(prog="python -m flight_sw.stability", description=__doc__.split("\n")[0])
    ap.add_argument("--design", action="store_true", help="design K_c at the four points")
    run(ap.parse_args(argv).design)


if __name__ == "__main__":
    main()
