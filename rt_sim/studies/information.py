"""What one axial accelerometer can tell the flight software before its last steering update.

The drag filter (flight_sw/drag_estimator.py) and the thrust-mass estimator read the motor and
the drag from one measurement a steering cycle: the net axial force the IMU's x-increments
show (Eq. 4.1-4.6). Around the flight the flight software expects, to first order,

    z_k = F (KB + KG x + KH sin(pi x) + E_k - S) - KD D + dP p A + dI a m_b + dW a m_p + v_k

with F the thrust at the mass burned, x the fraction burned, D the stored drag, p A the
back-pressure force, a the acceleration, m_b the mass burned and m_p the load. Each term is a
deviation with a Gaussian prior, the program's set's 1 sigma (rt_sim/studies/dispersions.toml):
the thrust level (the burn rate as predicted), the gradient (progressivity), the hump, the
drag factor (the truth's CA and the stored CA together), the sliver S (the truth's motor
burns its load but a sliver at a level S lower, in the same time: the same signature as a
slower burn until burnout), the pressure (the sounding's, or without one the stored
model's), the lot's Isp as the load knows it and the
weighed load. E is the motor's Gauss-Markov residual, one state a steering cycle with
covariance sigma^2 exp(-|t_i - t_j| / tau).

No estimator beats the Kalman filter on a linear-Gaussian model: its posterior covariance is
the Cramer-Rao bound. `bound` gives, for the measurements up to the last steering update, each
term's posterior standard deviation over its prior. A ratio near 1 is a term the measurements
do not tell apart from the others: whatever it costs at burnout stays.

What a term costs at burnout is measured, not modelled: `sensitivities` flies the nominal
vehicle (batch, with the set's data load and sounding) with each term off by a known amount
and takes the change in Q at burnout. For the drag factor, which the filter estimates, it is
Q per unit of the filter's remaining error (truth CA x1.1: the factor at the last update
that still steers against the truth's). The floor is then the root sum of squares of (Q per
unit) x (posterior sigma). The ratios bound every estimator that reads this accelerometer
with these priors; the psf per unit are this guidance's (another could steer a known error
out more cheaply), so the floor is this guidance's, with the best estimator it could have.

    python -m rt_sim.studies.information [--t-last S ...] [--noise-lbf N ...]
"""
from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from statistics import NormalDist

import numpy as np

from flight_sw.drag_estimator import SIGMA_KD
from flight_sw.state import PHASE_TERMINAL
from links.messages import STEER_PERIOD_S, STEERING_DIVIDER


@dataclass(frozen=True)
class Term:
    """One deviation the measurement may carry: its 1-sigma prior (a fraction), where that
    comes from, and the scenario keys that put it into a flight at +-3 sigma (None: the
    filter's own estimate, measured through its remaining error)."""
    name: str
    sigma: float
    source: str
    flight: tuple[str, str] | None


# the measurement columns a term can have (design_matrix)
LEVEL, GRADIENT, HUMP, DRAG, SLIVER, PRESSURE, ISP, LOAD, DRY = (
    "level", "gradient", "hump", "drag", "sliver", "pressure", "isp", "load", "dry")


@dataclass(frozen=True)
class DispersionCase:
    """A dispersion set as the bound sees it: the scenario keys of its data load, its terms
    (with the measurement column each has) and its motor residual."""
    name: str
    load: tuple[str, ...]
    terms: tuple[tuple[Term, str], ...]
    residual_sigma: float
    residual_tau_s: float
    limit_psf: float                  # its failure criterion on Q_err


KD_TERM = Term("drag factor KD", SIGMA_KD,
               "truth CA 10 % and stored CA 5 % (3 sigma), root sum of squares", None)
PRESSURE_TERM = Term("stored pressure", 0.0167, "5 % 3 sigma",
                     ("fsw.pressure_scale=1.05", "fsw.pressure_scale=0.95"))

PROGRAM = DispersionCase(
    "the program's set (dispersions.toml)",
    ("mission.load=vehicle", "mission.hump_sigma_pct=0.333", "mission.residual_sigma_pct=0.3",
     "mission.sounding=measured", "mission.sounding_pressure=measured"),
    ((Term("thrust level KB", 0.00667, "the burn rate as predicted, 2 % 3 sigma", None), LEVEL),
     (Term("thrust gradient KG", 0.00667, "progressivity, 2 % 3 sigma", None), GRADIENT),
     (Term("hump KH", 0.00333, "the mid-web hump, 1 % 3 sigma", None), HUMP),
     (KD_TERM, DRAG),
     (Term("sliver S", 0.000667, "0.2 % of the load 3 sigma",
           ("propulsion.sliver_pct=0.2", "propulsion.sliver_pct=-0.2")), SLIVER),
     (Term("the sounding's pressure", 0.00167, "0.5 % 3 sigma: the sonde and the change by "
           "launch time", ("mission.sounding_pressure_error_pct=0.5",
                           "mission.sounding_pressure_error_pct=-0.5")), PRESSURE),
     (Term("Isp as known", 0.001, "the lot's Isp, 0.3 % 3 sigma",
           ("mission.isp_error_pct=0.3", "mission.isp_error_pct=-0.3")), ISP),
     (Term("weighed load", 0.000333, "the propellant weighed, 0.1 % 3 sigma",
           ("mission.propellant_weight_error_pct=0.1",
            "mission.propellant_weight_error_pct=-0.1")), LOAD)),
    residual_sigma=0.003, residual_tau_s=4.0, limit_psf=25.0)

STRESS = DispersionCase(
    "the stress set (dispersions_stress.toml: nothing known before flight)",
    (),
    ((Term("thrust level KB", 0.0333, "KBURN2 10 % 3 sigma", None), LEVEL),
     (Term("thrust gradient KG", 0.0333, "DELK 10 % 3 sigma", None), GRADIENT),
     (KD_TERM, DRAG),
     (PRESSURE_TERM, PRESSURE),
     (Term("Isp", 0.00167, "delivered Isp, 0.5 % 3 sigma, not loaded",
           ("propulsion.isp_scale=1.005", "propulsion.isp_scale=0.995")), ISP),
     (Term("dry mass", 0.00333, "burnout mass, 1 % 3 sigma, not loaded",
           ("mass.dry_scale=1.01", "mass.dry_scale=0.99")), DRY)),
    residual_sigma=0.01, residual_tau_s=10.0, limit_psf=20.0)
CASES = {"program": PROGRAM, "stress": STRESS}
MIN_KD_LEFT = 0.02
CA_CASE = 0.1          # the truth CA x1.1, alone


@dataclass(frozen=True)
class Profiles:
    """The nominal flight at its steering cycles over the burn (arrays of one length)."""
    t_s: np.ndarray
    thrust_lbf: np.ndarray       # delivered thrust F - p A
    drag_lbf: np.ndarray         # the stored drag S q CA_est(V)
    press_force_lbf: np.ndarray  # p A
    accel_fps2: np.ndarray       # net axial force over mass
    burned: np.ndarray           # fraction burned x
    mass_burned_slug: np.ndarray
    propellant_slug: float
    dry_slug: float


def nominal_profiles(case: DispersionCase) -> Profiles:
    """The nominal flight with the case's data load, once a steering cycle over the burn."""
    from flight_sw import vehicle_model as vm
    from rt_sim.plant import kernel as K
    from rt_sim.run.flight import fly_batch
    from rt_sim.scenario import load_scenario
    rec = fly_batch(load_scenario("nominal", list(case.load)))
    tr, t = rec.truth, rec.truth_t_s
    idx = np.arange(STEERING_DIVIDER, len(t), STEERING_DIVIDER)
    idx = idx[(t[idx] >= 1.0) & (t[idx] < rec.summary.t_burnout_s - STEER_PERIOD_S)]
    q, vel, mass = tr[idx, K.T_QBAR], tr[idx, K.T_VAIR], tr[idx, K.T_MASS]
    drag = vm.REF_AREA_FT2 * q * np.array([vm.ca_est(v, 1.0) for v in vel])
    m0, mf = float(tr[0, K.T_MASS]), float(tr[-1, K.T_MASS])
    thrust = tr[idx, K.T_FDEL]
    return Profiles(t_s=t[idx], thrust_lbf=thrust, drag_lbf=drag,
                    press_force_lbf=tr[idx, K.T_PRESS] * vm.NOZZLE_AREA_FT2,
                    accel_fps2=(thrust - drag) / mass, burned=(m0 - mass) / (m0 - mf),
                    mass_burned_slug=m0 - mass, propellant_slug=m0 - mf, dry_slug=mf)


def design_matrix(p: Profiles, case: DispersionCase,
                  sigma_kd: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """H (steering cycles x parameters: the case's terms, then one residual state a cycle)
    and the prior covariance of the parameters; ``sigma_kd`` replaces the drag factor's prior."""
    n, m = len(p.t_s), len(case.terms)
    f, x = p.thrust_lbf, p.burned
    column = {LEVEL: f, GRADIENT: f * x, HUMP: f * np.sin(math.pi * np.clip(x, 0.0, 1.0)),
              DRAG: -p.drag_lbf, SLIVER: -f, PRESSURE: p.press_force_lbf,
              ISP: p.accel_fps2 * p.mass_burned_slug, LOAD: p.accel_fps2 * p.propellant_slug,
              DRY: p.accel_fps2 * p.dry_slug}
    h = np.zeros((n, m + n))
    prior = np.zeros((m + n, m + n))
    for j, (tm, col) in enumerate(case.terms):
        h[:, j] = column[col]
        prior[j, j] = (sigma_kd if col == DRAG and sigma_kd is not None else tm.sigma) ** 2
    h[np.arange(n), m + np.arange(n)] = f
    dt = np.abs(p.t_s[:, None] - p.t_s[None, :])
    prior[m:, m:] = case.residual_sigma ** 2 * np.exp(-dt / case.residual_tau_s)
    return h, prior


def bound(p: Profiles, case: DispersionCase, t_last_s: float, noise_lbf: float,
          sigma_kd: float | None = None) -> dict[str, float]:
    """Each term's posterior sigma over its prior, given the cycles up to ``t_last_s`` with
    measurement noise ``noise_lbf`` (1 sigma a cycle); ``sigma_kd`` replaces the drag
    factor's prior."""
    h, prior = design_matrix(p, case, sigma_kd)
    hs = h[p.t_s <= t_last_s]
    # P = P0 - P0 H' (H P0 H' + R)^-1 H P0: no inverse of P0 (the residual block is near singular)
    s = hs @ prior @ hs.T + max(noise_lbf, 1e-3) ** 2 * np.eye(hs.shape[0])
    post = prior - np.linalg.solve(s, hs @ prior).T @ hs @ prior
    return {tm.name: math.sqrt(max(post[i, i], 0.0) / prior[i, i])
            for i, (tm, _) in enumerate(case.terms)}


@dataclass(frozen=True)
class Sensitivity:
    name: str
    psf_per_sigma: float          # |delta Q at burnout| for a 1-sigma error the filter keeps
    how: str


def sensitivities(case: DispersionCase) -> list[Sensitivity]:
    """Q at burnout per 1 sigma of each term that reaches it, measured by batch flights."""
    from rt_sim.run.flight import fly_batch
    from rt_sim.scenario import load_scenario

    def fly(*keys):
        return fly_batch(load_scenario("nominal", list(case.load) + list(keys)))

    base = fly().summary.q_err_psf
    out = []
    for tm, _ in case.terms:
        if tm.flight is None:
            continue
        hi, lo = (fly(k).summary.q_err_psf for k in tm.flight)
        out.append(Sensitivity(tm.name, abs(hi - lo) / 6.0,
                               f"{tm.flight[0]} / {tm.flight[1]}: {hi - base:+.2f} / {lo - base:+.2f} psf"))
    # the drag factor: Q per unit of what the filter has not found by its last update; where
    # it found nearly all (less than MIN_KD_LEFT left: a ratio of two small numbers), per unit
    # of the whole error with the filter off (fsw.drag_model=fixed)
    per = []
    for ca in (1.1, 0.9):
        rec = fly(f"aero.ca_scale={ca}")
        # the last update that still steers: alpha_c is zero from the terminal phase on
        # (T_GO_ZERO_S before the estimated burnout; fsw.terminal_s_relieved with relief)
        terminal = rec.fsw["phase"] == PHASE_TERMINAL
        t_terminal = rec.fsw_t_s[np.argmax(terminal)] if terminal.any() else np.inf
        steers = [u.t_a_s for u in rec.predictive_updates if u.t_a_s <= t_terminal]
        t_last = steers[-1]
        kd = float(rec.fsw["drag_scale_est"][np.searchsorted(rec.fsw_t_s, t_last)])
        how = f"truth CA x{ca}: the factor at the last update {kd:.4f}"
        if abs(ca - kd) < MIN_KD_LEFT:
            rec, kd = fly(f"aero.ca_scale={ca}", "fsw.drag_model=fixed"), 1.0
            how = f"truth CA x{ca} with fsw.drag_model=fixed"
        slope = abs(rec.summary.q_err_psf - base) / abs(ca - kd)
        per.append((slope, f"{how}, {slope:.0f} psf per unit left"))
    out.insert(0, Sensitivity(KD_TERM.name, float(np.mean([p for p, _ in per])) * KD_TERM.sigma,
                              "; ".join(h for _, h in per)))
    return out


@dataclass(frozen=True)
class Floor:
    q_sigma_psf: float            # the floor's 1 sigma
    by_term: dict[str, float]     # each term's share, psf 1 sigma
    failures_expected: float      # of `runs` at |Q_err| > `limit_psf`, a normal of that sigma


def floor(ratios: dict[str, float], sens: list[Sensitivity], limit_psf: float = 25.0,
          runs: int = 1705) -> Floor:
    by = {s.name: s.psf_per_sigma * ratios[s.name] for s in sens}
    sig = math.sqrt(sum(v * v for v in by.values()))
    p_fail = 2.0 * (1.0 - NormalDist().cdf(limit_psf / sig))
    return Floor(sig, by, p_fail * runs)


def report(case: DispersionCase, t_lasts: list[float], noises: list[float]) -> str:
    """The bound's tables for one dispersion set, Markdown."""
    prof = nominal_profiles(case)
    names = [tm.name for tm, _ in case.terms]
    out = [f"### {case.name}", "", "Posterior sigma over prior (1.00: the measurements tell "
           "nothing of it)", "", "| t_last, s | noise, lbf | " + " | ".join(names) + " |",
           "|" + "---|" * (len(names) + 2)]
    for tl in t_lasts:
        for nz in noises:
            r = bound(prof, case, tl, nz)
            out.append(f"| {tl:g} | {nz:g} | " + " | ".join(f"{r[n]:.2f}" for n in names) + " |")
    sens = sensitivities(case)
    t_last, noise = max(t_lasts), min(noises)
    r = bound(prof, case, t_last, noise)
    fl = floor(r, sens, case.limit_psf)
    load = " ".join(case.load) or "no data load"
    out += ["", f"Q at burnout per 1 sigma, measured (batch flights of nominal, {load}), and its "
            f"share of the floor at t_last {t_last:g} s, noise {noise:g} lbf:", "",
            "| term | psf per 1 sigma | posterior / prior | floor share, psf 1 sigma | flights |",
            "|---|---|---|---|---|"]
    out += [f"| {s.name} | {s.psf_per_sigma:.2f} | {r[s.name]:.2f} | {fl.by_term[s.name]:.2f} | "
            f"{s.how} |" for s in sens]
    # a deterministic drag error d alone: the linear-Gaussian estimator leaves (P_post P0^-1) d
    # of it, and the drag factor's prior is independent of the rest, so the fraction left is
    # (posterior / prior)^2 (sensitivities always measures the drag factor's row)
    kd_sens = next(s for s in sens if s.name == KD_TERM.name)
    left, per_unit = r[KD_TERM.name] ** 2, kd_sens.psf_per_sigma / KD_TERM.sigma
    need = 2.0 / (CA_CASE * per_unit)
    out += ["", f"Truth CA x{1 + CA_CASE:g} alone (the drag factor {100 * CA_CASE:g} % off, "
            f"{CA_CASE / KD_TERM.sigma:.1f} sigma of its prior): the estimator best for "
            f"this set leaves {left:.2f} of it at the last update (a factor of "
            f"{1 + CA_CASE * (1 - left):.4f}; the flights above: the factor they reach), "
            f"{CA_CASE * left * per_unit:.1f} psf at {per_unit:.0f} psf per unit. Within "
            f"2 psf needs at most {need:.2f} left, a posterior / prior of "
            f"{math.sqrt(need):.2f}: an estimator that does it for this one flight does "
            "worse for the set."]
    out += ["", f"Floor, from these terms alone (the residual's own share, the hump, the wind and "
            f"the loop are not in it): Q_err 1 sigma {fl.q_sigma_psf:.1f} psf (3 sigma "
            f"{3 * fl.q_sigma_psf:.1f}); at |Q_err| > {case.limit_psf:g} psf, "
            f"{fl.failures_expected:.0f} of 1,705 runs expected to fail.", "",
            "With a better drag prior (the other terms as they are):", "",
            "| KD prior, % 1 sigma | posterior / prior | floor, psf 1 sigma | expected failures "
            f"of 1,705 at {case.limit_psf:g} psf |", "|---|---|---|---|"]
    for sig_kd in (KD_TERM.sigma, 0.025, 0.015, 0.01, 0.005, 0.0):
        sk = max(sig_kd, 1e-6)
        rr = bound(prof, case, t_last, noise, sigma_kd=sk)
        scaled = [Sensitivity(s.name, s.psf_per_sigma * (sk / KD_TERM.sigma if s.name ==
                                                         KD_TERM.name else 1.0), s.how)
                  for s in sens]
        f2 = floor(rr, scaled, case.limit_psf)
        out.append(f"| {100 * sig_kd:.2f} | {rr[KD_TERM.name]:.2f} | {f2.q_sigma_psf:.1f} | "
                   f"{f2.failures_expected:.0f} |")
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m rt_sim.studies.information",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("--set", dest="cases", choices=sorted(CASES), nargs="+",
                    default=["program", "stress"], help="the dispersion sets to bound")
    ap.add_argument("--t-last", type=float, nargs="+", default=[37.0, 42.0],
                    help="time of the last steering update, s (the default's: 42.0)")
    ap.add_argument("--noise-lbf", type=float, nargs="+", default=[300.0, 90.0, 0.0],
                    help="measurement noise a steering cycle, lbf 1 sigma (the filter assumes "
                         "300; the realistic IMU's velocity random walk is about 90)")
    a = ap.parse_args(argv)
    print("\n\n".join(report(CASES[c], a.t_last, a.noise_lbf) for c in a.cases))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
