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
"""
from __future__ import annotations

import argparse
import math
from dataclasses import dataclass

import numpy as np

from flight_sw import vehicle_model as vm
from flight_sw.alpha_command import K_INT, K_ST, k_prime_st
from flight_sw.control import K_FB_S, K_I, KC_SCHEDULE, kc_for_mass
from flight_sw.core import reference_for
from flight_sw.launch import T_KICK_S
from flight_sw.vehicle_estimate import estimate_vehicle

DESIGN_TIMES_S = (12.0, 24.0, 31.1, 42.5)
T = 0.01
DELAY_S = 0.005
TS = 0.1
WN, ZETA = 62.8, 0.5
W_CROSS = 4.0
GM_TARGET_DB = 6.0
DESIGN_GM_DB = 6.05        # designed a little above the objective, so the stored 3 decimals keep it
OMEGA = np.logspace(-2.5, math.log10(250.0), 6000)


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


def open_loop(veh, v: float, kc: float, steering: bool, w: np.ndarray = OMEGA) -> np.ndarray:
    """L(jw), loop broken at the actuator input (negative feedback: closed loop = 1 + L)."""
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
    act = WN ** 2 / (s ** 2 + 2.0 * ZETA * WN * s + WN ** 2)
    hold = np.exp(-s * DELAY_S) * (1.0 - np.exp(-s * T)) / (s * T)
    pi = 1.0 + K_I / s
    fb = alpha_est
    if steering:
        kp = k_prime_st(veh, v)
        samp = ((1.0 - np.exp(-s * TS)) / (s * TS)) ** 2 * np.exp(-s * T)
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


def analyse(t_s: float, kc: float, steering: bool) -> Margins:
    veh, v = design_point_vehicle(t_s)
    gl, gh, pm, wgc = margins(open_loop(veh, v, kc, steering))
    return Margins(t_s, kc, gl, gh, pm, wgc)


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


def table_header() -> str:
    """Two lines: the column names, then their units, aligned with the rows."""
    widths = (6, 6, 6, 6, 6, 6, 20, 6, 6)
    lines = []
    for part in (0, 1):
        cells = [f"{c[part]:>{w}}" for c, w in zip(COLUMNS, widths)]
        lines.append(" ".join(cells[:2]) + " | " + " ".join(cells[2:6]) + " | "
                     + " ".join(cells[6:]))
    return "\n".join(lines)


def print_table(rows) -> None:
    print(table_header())
    for a, b in rows:
        print(f"{a.t_s:6.1f} {a.kc:6.3f} | {a.gm_low_db:6.2f} {a.gm_high_db:6.2f} {a.pm_deg:6.1f} "
              f"{a.w_gc:6.2f} | {b.gm_low_db:20.2f} {b.gm_high_db:6.2f} {b.pm_deg:6.1f}")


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
        print_table(schedule_margins(sched))
    else:
        print_table(schedule_margins())


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(prog="python -m flight_sw.stability", description=__doc__.split("\n")[0])
    ap.add_argument("--design", action="store_true", help="design K_c at the four points")
    run(ap.parse_args(argv).design)


if __name__ == "__main__":
    main()
