"""The thesis campaign: every Chapter 7 case of SPEC section 7, our numbers beside the thesis's.

``rtsim campaign thesis`` flies, in batch mode on the distributed engine, the cases of

* Tables 7-9 to 7-13 (predictive vs logarithmic: off-nominal thrust, thrust gradients, launch
  angles, winds, CA and pressure functionalization errors) and the SPEC's summary of them,
* Table 5-1 (exponential vs logarithmic), Table 4-2 (thrust-mass estimator, 11 runs),
* Tables 7-3, 7-5, 7-6 and 7-8 (Nsteer, COUNTdelay, update option, altitude compensation) on
  the flight conditions the thesis names for each,

computes Tables 7-1 and 7-2 (predictor integrators from the zero-alpha reference at 12 and
32 s; no flight), and writes for each table a Markdown and a CSV file (ours beside the
thesis's, and the command that re-flies each row), ``README_table.md`` (the main table, ready
for the README) and PNG plots.

Each distinct flight is flown once (rows of different tables that are the same scenario share
it). Every flight is deterministic (sensor noise off, as in the thesis), so the campaign's
numbers do not depend on which worker flies which case.

Thesis numbers are from the OCR text of the thesis (seed/000_a64e70de97fbc583.txt).
"""
from __future__ import annotations

import csv
import io
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flight_sw.options import format_assignment

HEAD = {"wind.profile": "thesis99", "wind.direction": "head"}
TAIL = {"wind.profile": "thesis99", "wind.direction": "tail"}
CROSS = {"wind.profile": "thesis99", "wind.direction": "cross"}
WINDS = {"none": {}, "tail": TAIL, "head": HEAD, "cross": CROSS}
LAUNCH = {62: "launch62", 90: "nominal", 118: "launch118"}
# the thrust-mass estimator of Sec. 4 exactly: earth-relative drag, the stored CA as is, and
# the mass flow of Eq. 4.9
THESIS_ESTIMATOR = {"fsw.estimator_mode": "thesis", "fsw.drag_model": "fixed",
                    "fsw.mass_flow": "thesis"}
# its drag and mass flow alone (wind-aware q kept): what table 8-drag isolates
THESIS_DRAG = {"fsw.drag_model": "fixed", "fsw.mass_flow": "thesis"}
EST_T_START_S = 16.0              # Table 4-2: maximum errors for t > 16 s
EST_T_CHECK_S = 39.0              # and the errors at 39 s
HISTORY_T_START_S = 5.0
PREDICTIVE_Q_ERR_BOUND_PSF = 20.0
LOG_MISS_PSF = 80.0


# --------------------------------------------------------------------------- the model
@dataclass(frozen=True)
class Case:
    """One batch flight: a built-in scenario, a steering law and ``--set`` overrides."""

    scenario: str
    steering: str = "predictive"
    sets: tuple = ()                      # sorted ((key, value), ...)

    @staticmethod
    def of(scenario: str, steering: str = "predictive", **sets) -> "Case":
        return Case(scenario, steering, tuple(sorted(sets.items())))

    def with_sets(self, **more) -> "Case":
        merged = dict(self.sets)
        merged.update(more)
        return Case(self.scenario, self.steering, tuple(sorted(merged.items())))

    def overrides(self) -> dict[str, Any]:
        return {**dict(self.sets), "fsw.steering": self.steering}

    def command(self) -> str:
        cmd = f"rtsim fly {self.scenario} --mode batch"
        if self.steering != "predictive":
            cmd += f" --steering {self.steering}"
        for k, v in self.sets:
            text = f"{k}={v}" if isinstance(v, str) and v.isidentifier() \
                else format_assignment(k, v)
            cmd += f" --set {text}"
        return cmd

    def scenario_obj(self):
        from rt_sim.scenario import load_scenario
        return load_scenario(self.scenario, self.overrides())

    def flight_key(self) -> tuple:
        """Identical for two cases that are the same flight."""
        vals = self.scenario_obj().values
        return tuple(sorted((k, v) for k, v in vals.items() if k not in ("name", "description")))


@dataclass(frozen=True)
class Metric:
    id: str                   # CSV column stem
    label: str                # Markdown header
    key: str                  # result key of the flight (or of the computed row)
    tkey: str | None = None   # time of occurrence
    case: str = ""            # which of the row's cases
    fmt: str = "{:,.0f}"


QA = Metric("max_qalpha", "max q-alpha (t)", "max_qalpha_deg_psf", "t_max_qalpha_s")
QERR = Metric("q_err", "Q_err psf", "q_err_psf", fmt="{:+.2f}")
FLIGHT_METRICS = (QA, QERR)


@dataclass
class Row:
    cond: tuple                               # condition column values
    cases: dict                               # case name -> Case
    thesis: dict                              # metric id -> value or (value, t) or None
    ours: dict = field(default_factory=dict)  # metric id -> value or (value, t)
    commands: dict = field(default_factory=dict)


@dataclass
class Table:
    id: str
    title: str
    cond_cols: tuple
    metrics: tuple
    rows: list
    notes: tuple = ()
    kind: str = "flight"                      # flight | integrator

    @property
    def slug(self) -> str:
        return f"table_{self.id}"


def _r(cond, case, qa=None, t=None, qerr=None) -> Row:
    return Row(tuple(cond), {"": case},
               {"max_qalpha": (qa, t) if qa is not None else None, "q_err": qerr})


def _steer_label(s: str) -> str:
    return {"predictive": "predictive", "logarithmic": "logarithmic",
            "exponential": "exponential"}[s]


# --------------------------------------------------------------------------- the tables
def table_7_9() -> Table:
    rows = []
    for steer, vals in (("predictive", ((0.9, 6957, 15.35, -8.63), (1.1, 11258, 14.71, -9.26))),
                        ("logarithmic", ((0.9, 1523, 20.70, -272.09),
                                         (1.1, 1441, 17.08, 316.64)))):
        for k, qa, t, qe in vals:
            name = "thrust90" if k < 1 else "thrust110"
            rows.append(_r((steer, f"{k:.0%}"), Case.of(name, steer), qa, t, qe))
    return Table("7-9", "Adaptability to off-nominal constant thrust profile",
                 ("steering", "thrust level"), FLIGHT_METRICS, rows)


def table_7_10() -> Table:
    rows = []
    for steer, vals in (("predictive", ((5, 5447, 37.52, -4.23), (10, 9406, 36.70, 0.35))),
                        ("logarithmic", ((5, 534, 21.82, 135.89), (10, 419, 21.82, 278.45)))):
        for g, qa, t, qe in vals:
            rows.append(_r((steer, f"{g} %"), Case.of(f"gradient{g}", steer), qa, t, qe))
    return Table("7-10", "Adaptability to thrust gradients", ("steering", "gradient"),
                 FLIGHT_METRICS, rows)


def table_7_11() -> Table:
    rows = []
    for steer, vals in (("predictive", ((62, 3674, 37.65, -9.77), (90, 3730, 37.65, -9.76),
                                        (118, 5207, 15.20, -9.99))),
                        ("logarithmic", ((62, 606, 22.38, 3.79), (90, 647, 22.38, -1.20),
                                         (118, 905, 20.70, 82.00)))):
        for a, qa, t, qe in vals:
            rows.append(_r((steer, f"{a} deg"), Case.of(LAUNCH[a], steer), qa, t, qe))
    return Table("7-11", "Adaptability to off-nominal launch angles", ("steering", "launch"),
                 FLIGHT_METRICS, rows)


# Table 7-12: launch -> wind -> (predictive qa, t, Q_err, logarithmic qa, t, Q_err)
T7_12 = {
    90: {"none": (3730, 37.65, -9.76, 647, 22.38, -1.20),
         "tail": (6305, 31.34, -14.52, 4391, 30.87, -2.42),
         "head": (4992, 28.25, -3.72, 5022, 30.91, -1.69),
         "cross": (4632, 37.69, -2.18, 2699, 28.99, 13.17)},
    62: {"none": (3674, 37.65, -9.77, 606, 22.38, 3.79),
         "tail": (6303, 31.43, -14.39, 4442, 30.89, 3.20),
         "head": (4971, 28.29, -3.76, 4990, 30.93, 4.06),
         "cross": (4668, 37.69, -2.15, 2701, 29.03, 18.92)},
    118: {"none": (5207, 15.20, -9.99, 905, 20.70, 82.00),
          "tail": (6334, 31.51, -14.06, 4261, 31.43, 81.03),
          "head": (5864, 15.23, -4.03, 5246, 31.42, 82.81),
          "cross": (5193, 15.20, -1.53, 2780, 29.52, 99.02)},
}


def wind_case(launch: int, wind: str, steering: str) -> Case:
    return Case.of(LAUNCH[launch], steering, **WINDS[wind])


def table_7_12() -> Table:
    rows = []
    for steer in ("predictive", "logarithmic"):
        for launch in (90, 62, 118):
            for wind in ("none", "tail", "head", "cross"):
                v = T7_12[launch][wind]
                qa, t, qe = v[:3] if steer == "predictive" else v[3:]
                rows.append(_r((steer, f"{launch} deg", wind), wind_case(launch, wind, steer),
                               qa, t, qe))
    return Table("7-12", "Predictive vs logarithmic responses to wind and launch conditions",
                 ("steering", "launch", "wind"), FLIGHT_METRICS, rows,
                 ("Winds: our synthetic 99th-percentile-style profile (SPEC Sec. 3); the "
                  "thesis's Fig. 2-6 is lost.",))


def table_7_13() -> Table:
    rows = [_r(("1.00", "1.00"), Case.of("nominal"), 3730.22, 37.65, -9.76),
            _r(("1.05", "1.00"), Case.of("nominal", **{"fsw.ca_scale": 1.05}),
               3289.74, 37.05, -21.36),
            _r(("1.00", "1.05"), Case.of("nominal", **{"fsw.pressure_scale": 1.05}),
               3548.04, 37.67, -18.86)]
    return Table("7-13", "Effects of atmospheric estimate errors on predictive steering",
                 ("CA/CA_nom", "P/P_nom"), FLIGHT_METRICS, rows,
                 ("Predictive steering, 90 deg launch, no wind. The flight software's stored CA "
                  "(fsw.ca_scale) or density and pressure (fsw.pressure_scale) x 1.05; the "
                  "thesis's own CA row misses 20 psf (-21.36).",))


def table_5_1() -> Table:
    rows = [_r(("exponential",), Case.of("nominal", "exponential"), 484, 14.29, 6.23),
            _r(("logarithmic",), Case.of("nominal", "logarithmic"), 647, 22.38, -1.20)]
    return Table("5-1", "Exponential vs logarithmic steering, nominal conditions",
                 ("steering",), FLIGHT_METRICS, rows)


# Flight conditions of Tables 7-3, 7-6, 7-8 (A, B, C) and of Table 7-5 (A, B)
COND_A = ("A: 90 deg, nominal thrust, no wind", Case.of("nominal"))
COND_118H = ("B: 118 deg, nominal thrust, head wind", Case.of("launch118", **HEAD))
COND_G10H = ("C: 90 deg, 10 % thrust gradient, head wind", Case.of("gradient10", **HEAD))

T7_3 = {12: ((4403, 34.49, -10.46), (7830, 34.66, -4.94), (10287, 30.95, -0.42)),
        25: ((6843, 35.69, -10.80), (9727, 35.71, -5.32), (12808, 25.75, 5.16)),
        50: ((8033, 38.23, -9.73), (12182, 38.39, -5.19), (13255, 23.38, 18.18)),
        75: ((4919, 28.16, -9.13), (7756, 28.50, -2.05), (11807, 20.82, 28.58)),
        100: ((1541, 23.08, -0.06), (5917, 14.03, 10.75), (13443, 23.37, 49.25))}


def table_7_3() -> Table:
    rows = []
    for n, vals in T7_3.items():
        for (label, case), (qa, t, qe) in zip((COND_A, COND_118H, COND_G10H), vals):
            c = case.with_sets(**{"fsw.nsteer": n, "fsw.count_delay": 0,
                                  "fsw.update_option": 1})
            rows.append(_r((str(n), label), c, qa, t, qe))
    return Table("7-3", "Nsteer studies", ("Nsteer", "flight condition"), FLIGHT_METRICS, rows,
                 ("Update option 1 (no parcelling) and no altitude compensation, as the thesis "
                  "says of these runs (Sec. 7.2); COUNTdelay 0, since its Nsteer-25 rows are "
                  "Table 7-5's COUNTdelay-0 rows.",))


def table_7_5() -> Table:
    cond_b = ("B: 90 deg, 10 % thrust gradient, head wind", COND_G10H[1])
    vals = {0: ((6842, 35.69, -10.80), (12808, 25.75, 5.16)),
            2: ((6433, 35.89, -10.90), (12998, 25.92, 5.50)),
            4: ((6556, 36.09, -10.56), (13110, 26.10, 6.62))}
    rows = []
    for cd, pair in vals.items():
        for (label, case), (qa, t, qe) in zip((COND_A, cond_b), pair):
            c = case.with_sets(**{"fsw.nsteer": 25, "fsw.count_delay": cd,
                                  "fsw.update_option": 1})
            rows.append(_r((str(cd), label), c, qa, t, qe))
    return Table("7-5", "COUNTdelay studies", ("COUNTdelay", "flight condition"),
                 FLIGHT_METRICS, rows, ("Nsteer 25, update option 1 (Sec. 7.2.2).",))


def table_7_6() -> Table:
    vals = {1: ((6433, 35.89, -10.90), (9593, 35.91, -5.33), (12998, 25.92, 5.50)),
            2: ((3730, 37.65, -9.76), (5864, 15.23, -4.03), (10210, 34.06, 9.40))}
    rows = []
    for opt, trip in vals.items():
        for (label, case), (qa, t, qe) in zip((COND_A, COND_118H, COND_G10H), trip):
            c = case.with_sets(**{"fsw.nsteer": 25, "fsw.count_delay": 2,
                                  "fsw.update_option": opt})
            rows.append(_r((str(opt), label), c, qa, t, qe))
    return Table("7-6", "gamma_c update option studies", ("update option", "flight condition"),
                 FLIGHT_METRICS, rows, ("Nsteer 25, COUNTdelay 2.",))


def table_7_8() -> Table:
    vals = {False: ((3730, 37.65, -9.76), (5864, 15.23, -4.03), (10210, 34.06, 9.40)),
            True: ((4371, 37.58, -10.29), (5886, 15.22, -4.07), (10259, 33.95, 9.69))}
    rows = []
    for comp, trip in vals.items():
        for (label, case), (qa, t, qe) in zip((COND_A, COND_118H, COND_G10H), trip):
            c = case.with_sets(**{"fsw.altitude_compensation": comp}) if comp else case
            rows.append(_r(("yes" if comp else "no", label), c, qa, t, qe))
    return Table("7-8", "Height compensation studies II", ("altitude compensation",
                                                           "flight condition"),
                 FLIGHT_METRICS, rows, ("Nsteer 25, COUNTdelay 2, option 2.",))


EST_METRICS = (
    Metric("thrust_max_err", "vac. thrust max err % (t)", "thrust_est_max_err_pct",
           "thrust_est_max_err_t_s", fmt="{:+.2f}"),
    Metric("mass_max_err", "mass max err % (t)", "mass_est_max_err_pct",
           "mass_est_max_err_t_s", fmt="{:+.3f}"),
    Metric("thrust_err_39", "vac. thrust err % at 39 s", "thrust_est_err_39_pct", fmt="{:+.3f}"),
    Metric("mass_err_39", "mass err % at 39 s", "mass_est_err_39_pct", fmt="{:+.4f}"),
)


def table_4_2() -> Table:
    spec = [  # run, steering, wind, conditions, case, thrust (v,t), mass (v,t), at39 (F, M)
        (1, "predictive", "none", "nominal", Case.of("nominal"),
         (-0.41, 16.80), (0.035, 23.09), (0.091, -0.027)),
        (2, "predictive", "none", "5 % error in CA", Case.of("nominal", **{"fsw.ca_scale": 1.05}),
         (0.55, 26.39), (-0.23, 39.00), (0.13, -0.23)),
        (3, "predictive", "none", "5 % error in rho, P",
         Case.of("nominal", **{"fsw.pressure_scale": 1.05}),
         (-0.39, 30.39), (-0.23, 39.00), (-0.041, -0.23)),
        (4, "predictive", "tail", "nominal", Case.of("tailwind"),
         (0.57, 26.99), (-0.17, 39.00), (-0.016, -0.17)),
        (5, "predictive", "head", "nominal", Case.of("headwind"),
         (-0.65, 27.89), (-0.18, 33.00), (0.23, 0.14)),
        (6, "predictive", "cross", "nominal", Case.of("crosswind"),
         (-0.43, 17.09), (0.052, 32.39), (0.091, -0.0021)),
        (7, "predictive", "none", "10 % gradient", Case.of("gradient10"),
         (-0.44, 16.79), (0.034, 31.29), (-0.14, -0.027)),
        (8, "predictive", "head", "10 % gradient", Case.of("gradient10", **HEAD),
         (-0.73, 27.39), (0.17, 31.89), (0.011, 0.13)),
        (9, "predictive", "none", "variable (sawtooth) profile", Case.of("sawtooth"),
         (-0.40, 16.79), (0.034, 22.99), (0.096, -0.032)),
        (10, "logarithmic", "none", "nominal", Case.of("nominal", "logarithmic"),
         (-0.44, 16.79), (0.032, 23.09), (0.091, -0.031)),
        (11, "logarithmic", "head", "nominal", Case.of("headwind", "logarithmic"),
         (-0.64, 18.49), (0.18, 32.99), (0.26, 0.14)),
    ]
    # the thesis's estimator (earth-relative drag, the stored CA), which this table is about
    rows = [Row((str(n), steer, wind, what),
                {"": case.with_sets(**THESIS_ESTIMATOR)},
                {"thrust_max_err": f, "mass_max_err": m, "thrust_err_39": a39[0],
                 "mass_err_39": a39[1]})
            for n, steer, wind, what, case, f, m, a39 in spec]
    return Table("4-2", "Thrust-mass estimation errors (90 deg launch)",
                 ("run", "steering", "wind", "conditions"), EST_METRICS, rows,
                 ("Maximum percentage errors for t > 16 s (to the start of tailoff) and the "
                  "errors at 39 s, vacuum thrust and mass, estimate vs truth.",
                  "Thesis run 7's values at 39 s are displaced in the OCR text "
                  "(-0.14 / -0.027); read with care."))


INTEGRATORS = (("rk4", "Runge-Kutta"), ("modified_euler", "rectangular (mod. Euler)"),
               ("euler", "simplified rect. (Euler)"))
T7_1 = {0.1: (0.0, -0.32, -22.66), 0.5: (-1.88, -3.64, -111.6), 1.0: (-4.25, -8.11, -215.1),
        2.0: (-8.80, -17.84, -397.5)}
T7_2 = {0.1: (0.0, -0.02, -20.08), 0.5: (-0.34, -0.51, -98.83), 1.0: (-0.81, -1.29, -193.2),
        2.0: (-1.75, -3.28, -365.9)}


def _integrator_table(tid: str, t0: float, thesis: dict) -> Table:
    metrics = tuple(Metric(name, label, f"{name}_q_err_psf", fmt="{:+.2f}")
                    for name, label in INTEGRATORS)
    rows = [Row((f"{step:g}",), {}, dict(zip((n for n, _ in INTEGRATORS), vals)))
            for step, vals in thesis.items()]
    for row in rows:
        row.commands[""] = ""
    return Table(tid, f"Predictor integrators from the state at t = {t0:.2f} s", ("step s",),
                 metrics, rows,
                 (f"Q at burnout predicted from the nominal zero-alpha reference state at "
                  f"{t0:g} s (nominal thrust, KB = 1), minus the RK4 0.1 s prediction "
                  "(the thesis's 0.0 row). No flight.",), kind="integrator")


def table_7_1() -> Table:
    return _integrator_table("7-1", 12.0, T7_1)


def table_7_2() -> Table:
    return _integrator_table("7-2", 32.0, T7_2)


# The SPEC section 7 summary: case -> (predictive case, logarithmic case or None, thesis
# predictive (qa, t, Q_err), thesis logarithmic (qa, t, Q_err) or None)
def main_cases() -> list:
    out = [("90 deg launch, nominal, no wind", Case.of("nominal"),
            (3730, 37.65, -9.76), (647, 22.38, -1.20)),
           ("thrust 90 %", Case.of("thrust90"), (6957, 15.35, -8.63), (1523, 20.70, -272.09)),
           ("thrust 110 %", Case.of("thrust110"), (11258, 14.71, -9.26),
            (1441, 17.08, 316.64)),
           ("gradient 5 %", Case.of("gradient5"), (5447, 37.52, -4.23), (534, 21.82, 135.89)),
           ("gradient 10 %", Case.of("gradient10"), (9406, 36.70, 0.35),
            (419, 21.82, 278.45)),
           ("launch 62 deg", Case.of("launch62"), (3674, 37.65, -9.77), (606, 22.38, 3.79)),
           ("launch 118 deg", Case.of("launch118"), (5207, 15.20, -9.99), (905, 20.70, 82.00))]
    for launch in (90, 62, 118):
        for wind in ("tail", "head", "cross"):
            v = T7_12[launch][wind]
            out.append((f"{launch} deg, {wind} wind", wind_case(launch, wind, "predictive"),
                        v[:3], v[3:]))
    out += [("FSW CA x 1.05", Case.of("nominal", **{"fsw.ca_scale": 1.05}),
             (3290, 37.05, -21.36), None),
            ("FSW pressure x 1.05", Case.of("nominal", **{"fsw.pressure_scale": 1.05}),
             (3548, 37.67, -18.86), None)]
    return out


MAIN_METRICS = (
    Metric("pred_max_qalpha", "predictive max q-alpha (t)", "max_qalpha_deg_psf",
           "t_max_qalpha_s", case="pred"),
    Metric("pred_q_err", "predictive Q_err", "q_err_psf", case="pred", fmt="{:+.2f}"),
    Metric("log_max_qalpha", "logarithmic max q-alpha (t)", "max_qalpha_deg_psf",
           "t_max_qalpha_s", case="log"),
    Metric("log_q_err", "logarithmic Q_err", "q_err_psf", case="log", fmt="{:+.2f}"),
)


def table_main() -> Table:
    rows = []
    for label, pred, tp, tl in main_cases():
        cases = {"pred": pred}
        thesis = {"pred_max_qalpha": tp[:2], "pred_q_err": tp[2], "log_max_qalpha": None,
                  "log_q_err": None}
        if tl is not None:
            cases["log"] = Case(pred.scenario, "logarithmic", pred.sets)
            thesis.update(log_max_qalpha=tl[:2], log_q_err=tl[2])
        rows.append(Row((label,), cases, thesis))
    return Table("main", "Chapter 7 results (SPEC section 7)", ("case",), MAIN_METRICS, rows,
                 ("Q_err = q at burnout - 1200 psf; max q-alpha in deg psf (time, s). "
                  "Predictive: estimated thrust and mass, Nsteer 25, COUNTdelay 2, option 2.",))


def table_8_wind() -> Table:
    """Reproduction beside improvement: the wind cases with the thesis's own estimator.

    Since the wind-aware estimator (Chapter 8) is the flight software's default, Tables 7-9 to
    7-13 fly it; this table flies the same wind cases with ``fsw.estimator_mode = thesis``
    (drag from earth-relative q, Sec. 4), the estimator the thesis flew."""
    rows = []
    for launch in (90, 62, 118):
        for wind in ("tail", "head", "cross"):
            v = T7_12[launch][wind]
            case = wind_case(launch, wind, "predictive").with_sets(**THESIS_ESTIMATOR)
            rows.append(_r((f"{launch} deg", f"{wind}, nominal thrust"), case, *v[:3]))
    rows.append(_r(("90 deg", "head, 10 % gradient"),
                   COND_G10H[1].with_sets(**THESIS_ESTIMATOR),
                   10210, 34.06, 9.40))
    return Table("8-wind", "The wind cases with the thesis's estimator (earth-relative q)",
                 ("launch", "wind"), FLIGHT_METRICS, rows,
                 ("Predictive steering with the thrust-mass estimator of Sec. 4 "
                  "(fsw.estimator_mode = thesis, fsw.drag_model = fixed): drag from "
                  "earth-relative q and the stored CA. The default, wind-aware estimator "
                  "(Chapter 8: air-relative q from the estimated and earth-relative angles of "
                  "attack) with the adaptive drag model flies Tables 7-9 to 7-13; this is the "
                  "reproduction it improves on.",))


def table_8_drag() -> Table:
    """Reproduction beside improvement: the main table's cases with Sec. 4's drag and mass flow.

    The adaptive drag model (flight_sw/drag_estimator.py) and the midpoint mass flow
    (thrust_mass.py) are the defaults; this table flies the same cases with
    ``fsw.drag_model = fixed`` and ``fsw.mass_flow = thesis``, the thesis's estimator in those
    respects (the wind-aware q of the default is kept)."""
    rows = [_r((label,), pred.with_sets(**THESIS_DRAG), *tp)
            for label, pred, tp, _tl in main_cases()]
    return Table("8-drag", "Predictive steering with the stored drag model and Eq. 4.9 "
                 "(fsw.drag_model = fixed, fsw.mass_flow = thesis)", ("case",), FLIGHT_METRICS,
                 rows,
                 ("The main table's predictive cases with the thrust-mass estimator crediting "
                  "thrust with every unexplained axial force and burning mass by Eq. 4.9, as "
                  "in Sec. 4. The defaults estimate a factor on the stored drag in flight "
                  "(beside thrust level and gradient), fly it in the predictor, and burn mass "
                  "at the estimated thrust over Isp g; this is the reproduction they improve "
                  "on (the CA x 1.05 row above all).",))


def all_tables() -> list[Table]:
    return [table_main(), table_7_9(), table_7_10(), table_7_11(), table_7_12(), table_7_13(),
            table_5_1(), table_4_2(), table_7_1(), table_7_2(), table_7_3(), table_7_5(),
            table_7_6(), table_7_8(), table_8_wind(), table_8_drag()]


# --------------------------------------------------------------------------- flying
def estimator_errors(rec) -> dict:
    """Table 4-2 numbers and the error histories, compared at the estimator's update
    instants as ``rt_sim.run.summary`` does (thrust: the cycle's mean, vs truth half a cycle
    earlier; mass: its end value)."""
    from rt_sim.run.summary import estimate_errors
    t = rec.fsw_t_s
    f_est = rec.fsw.get("thrust_est_lbf")
    m_est = rec.fsw.get("mass_est_slug")
    out: dict[str, Any] = {}
    if f_est is None or m_est is None or t.size == 0:
        return out
    tw, ef, em = estimate_errors(t, f_est, m_est, rec.truth_t_s, rec.truth,
                                 float(rec.model.thrust_tab[-2, 0]), HISTORY_T_START_S)
    win = tw > EST_T_START_S
    if win.any():
        i = int(np.argmax(np.abs(ef[win])))
        j = int(np.argmax(np.abs(em[win])))
        out["thrust_est_max_err_t_s"] = float(tw[win][i])
        out["mass_est_max_err_t_s"] = float(tw[win][j])
        out["thrust_est_max_err_pct_check"] = float(ef[win][i])
        out["mass_est_max_err_pct_check"] = float(em[win][j])
    k = np.nonzero(np.abs(tw - EST_T_CHECK_S) < 1e-6)[0]
    out["thrust_est_err_39_pct"] = float(ef[k[0]]) if k.size else math.nan
    out["mass_est_err_39_pct"] = float(em[k[0]]) if k.size else math.nan
    out["history"] = {"t_s": tw.tolist(), "thrust_err_pct": ef.tolist(),
                      "mass_err_pct": em.tolist()}
    return out


def fly_case(scenario: str, overrides: dict) -> dict:
    """One campaign flight (runs on a worker): summary without timings, estimator numbers
    and error histories."""
    from rt_sim.run.flight import fly_batch
    from rt_sim.scenario import load_scenario
    rec = fly_batch(load_scenario(scenario, overrides))
    out = {k: v for k, v in rec.summary.items() if k not in ("wall_s", "realtime_factor")}
    out.update(estimator_errors(rec))
    out["wall_s"] = rec.summary.get("wall_s", math.nan)
    return out


def integrator_errors(t0_s: float) -> dict[float, dict[str, float]]:
    """Tables 7-1 / 7-2: predicted burnout q from the zero-alpha reference at ``t0_s``,
    minus the RK4 0.1 s prediction, per step and integrator."""
    from flight_sw import vehicle_model as vm
    from flight_sw.core import reference_for
    from flight_sw.predictor import INTEGRATORS as METHODS
    from flight_sw.predictor import predict_burnout, scaled_table
    ref = reference_for(1200.0)
    i = int(np.argmin(np.abs(ref.times_s - t0_s)))
    tab_nom = vm.NOMINAL_THRUST_TABLE
    # nominal mass at t0 on the constant-thrust segment (Eq. A.5)
    m = tab_nom[1, 2] - tab_nom[1, 1] * (ref.times_s[i] - tab_nom[1, 0]) / (vm.ISP_S * vm.G_FPS2)
    v, g, h = float(ref.vel_fps[i]), float(ref.gamma_rad[i]), float(ref.alt_ft[i])
    tab = scaled_table(tab_nom, m, 1.0)
    q_ref = predict_burnout(v, g, h, m, tab, 0.1, METHODS["rk4"], 1.0, 1.0)[3]
    out = {}
    for step in (0.1, 0.5, 1.0, 2.0):
        out[step] = {name: float(predict_burnout(v, g, h, m, tab, step, METHODS[name], 1.0,
                                                 1.0)[3] - q_ref)
                     for name, _ in INTEGRATORS}
    return out


@dataclass
class CampaignResult:
    tables: list
    flights: dict                 # flight key -> result dict
    case_results: dict            # Case -> result dict
    wall_s: float
    engine: str


def distinct_flights(tables: list[Table]) -> tuple[dict, dict]:
    """{flight key: Case} (one per distinct flight) and {Case: flight key}."""
    by_key: dict[tuple, Case] = {}
    case_key: dict[Case, tuple] = {}
    for tab in tables:
        for row in tab.rows:
            for case in row.cases.values():
                if case in case_key:
                    continue
                key = case.flight_key()
                case_key[case] = key
                by_key.setdefault(key, case)
    return by_key, case_key


def run_thesis(engine=None, tables: list[Table] | None = None) -> CampaignResult:
    """Fly every distinct flight of ``tables`` (default: all) on ``engine`` (a started
    rt_sim.studies.distributed Engine; None: in this process) and fill in the tables."""
    from rt_sim.studies.distributed import INPROCESS, Engine
    tables = tables if tables is not None else all_tables()
    by_key, case_key = distinct_flights(tables)
    keys = list(by_key)
    own = engine is None
    if own:
        engine = Engine(INPROCESS, progress=False).start()
    try:
        t0 = time.perf_counter()
        results = engine.map(fly_case, [(by_key[k].scenario, by_key[k].overrides())
                                        for k in keys], desc="thesis campaign")
        wall = time.perf_counter() - t0
    finally:
        if own:
            engine.close()
    flights = dict(zip(keys, results))
    case_results = {c: flights[k] for c, k in case_key.items()}
    for tab in tables:
        if tab.kind == "integrator":
            errs = integrator_errors(12.0 if tab.id == "7-1" else 32.0)
            for row in tab.rows:
                row.ours = dict(errs[float(row.cond[0])])
            continue
        for row in tab.rows:
            for m in tab.metrics:
                case = row.cases.get(m.case)
                if case is None:
                    row.ours[m.id] = None
                    continue
                res = case_results[case]
                val = res.get(m.key, math.nan)
                row.ours[m.id] = (val, res.get(m.tkey, math.nan)) if m.tkey else val
            row.commands = {name: c.command() for name, c in row.cases.items()}
    return CampaignResult(tables, flights, case_results, wall, engine.description)


# --------------------------------------------------------------------------- output
def _cell(m: Metric, v) -> str:
    if v is None:
        return ""
    if isinstance(v, tuple):
        val, t = v
        if val is None or (isinstance(val, float) and math.isnan(val)):
            return ""
        return f"{m.fmt.format(val)} ({t:.2f})" if t is not None and not math.isnan(t) \
            else m.fmt.format(val)
    if isinstance(v, float) and math.isnan(v):
        return "n/a"
    return m.fmt.format(v)


def table_markdown(tab: Table, title: bool = True) -> str:
    heads = list(tab.cond_cols)
    for m in tab.metrics:
        heads += [f"{m.label} ours", "thesis"]
    lines = []
    if title:
        lines += [f"### {tab.title}" if tab.id in ("main", "8-wind")
                  else f"### Table {tab.id}: {tab.title}", ""]
    lines += ["| " + " | ".join(heads) + " |", "|" + "---|" * len(heads)]
    for row in tab.rows:
        cells = list(row.cond)
        for m in tab.metrics:
            cells += [_cell(m, row.ours.get(m.id)), _cell(m, row.thesis.get(m.id))]
        lines.append("| " + " | ".join(cells) + " |")
    if tab.notes:
        lines.append("")
        lines += [f"{n}" for n in tab.notes]
    return "\n".join(lines) + "\n"


def _split(v):
    if isinstance(v, tuple):
        return v
    return v, None


def table_csv(tab: Table) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    heads = ["table", *[c.replace(" ", "_").replace("/", "_per_") for c in tab.cond_cols]]
    for m in tab.metrics:
        heads += [f"ours_{m.id}"] + ([f"ours_{m.id}_t_s"] if m.tkey else [])
        heads += [f"thesis_{m.id}"] + ([f"thesis_{m.id}_t_s"] if m.tkey else [])
    case_names = sorted({n for r in tab.rows for n in r.cases})
    heads += [f"command{'_' + n if n else ''}" for n in case_names]
    w.writerow(heads)
    for row in tab.rows:
        out: list = [tab.id, *row.cond]
        for m in tab.metrics:
            for src in (row.ours, row.thesis):
                val, t = _split(src.get(m.id))
                out.append("" if val is None else repr(float(val)))
                if m.tkey:
                    out.append("" if t is None else repr(float(t)))
        out += [row.commands.get(n, "") for n in case_names]
        w.writerow(out)
    return buf.getvalue()


def readme_table(tab: Table) -> str:
    """The main table as README.md shows it: ours, the thesis's in brackets."""
    lines = ["Q_err = q at burnout - 1200 psf; max q-alpha in deg psf (time, s). Thesis values "
             "in brackets. Written by `rtsim campaign thesis`.", "",
             "| case | predictive max q-alpha | predictive Q_err | logarithmic max q-alpha | "
             "logarithmic Q_err |", "|---|---|---|---|---|"]
    for row in tab.rows:
        cells = [row.cond[0]]
        for m in tab.metrics:
            ours, th = _cell(m, row.ours.get(m.id)), _cell(m, row.thesis.get(m.id))
            cells.append(f"{ours} [{th}]" if th else ours)
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def acceptance(result: CampaignResult) -> list[tuple[str, bool, str]]:
    """The issue's acceptance checks on the campaign's numbers: (check, ok, detail)."""
    out = []
    tabs = {t.id: t for t in result.tables}
    misses = []
    for tid in ("7-9", "7-10", "7-11", "7-12", "7-13"):
        for row in tabs[tid].rows:
            if row.cases[""].steering != "predictive":
                continue
            q = row.ours["q_err"]
            if not abs(q) <= PREDICTIVE_Q_ERR_BOUND_PSF:
                misses.append(f"Table {tid} {' / '.join(row.cond)}: {q:+.2f}")
    out.append((f"predictive |Q_err| <= {PREDICTIVE_Q_ERR_BOUND_PSF:g} psf in Tables 7-9..7-13",
                not misses, "; ".join(misses) or "all rows"))
    misses = []
    for tid in ("7-9", "7-10", "7-11", "7-12"):
        for row in tabs[tid].rows:
            if row.cases[""].steering != "logarithmic":
                continue
            if abs(row.thesis["q_err"]) > LOG_MISS_PSF and not abs(row.ours["q_err"]) > LOG_MISS_PSF:
                misses.append(f"Table {tid} {' / '.join(row.cond)}: {row.ours['q_err']:+.2f} "
                              f"(thesis {row.thesis['q_err']:+.2f})")
    out.append((f"logarithmic |Q_err| > {LOG_MISS_PSF:g} psf where the thesis's is", not misses,
                "; ".join(misses) or "all rows"))
    qa = [(row.ours[m.id][0], row.cond[0], m.case) for row in tabs["main"].rows
          for m in tabs["main"].metrics if m.tkey and row.ours.get(m.id)]
    worst = max(qa)
    out.append(("max q-alpha under 12,000 deg psf in every main-table flight",
                worst[0] < 12_000.0, f"largest {worst[0]:,.0f}: {worst[1]}, {worst[2]}"))
    return out


def plot_all(result: CampaignResult, out: Path) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    paths = []
    tabs = {t.id: t for t in result.tables}
    main = [r for r in tabs["main"].rows if "log" in r.cases]
    labels = [r.cond[0] for r in main]
    x = np.arange(len(main))
    fig, axes = plt.subplots(2, 1, figsize=(13, 8.5), sharex=True)
    for ax, (mp, ml, ylabel) in zip(axes, (("pred_q_err", "log_q_err", "Q_err, psf"),
                                           ("pred_max_qalpha", "log_max_qalpha",
                                            "max q-alpha, deg psf"))):
        ours_p = [_split(r.ours[mp])[0] for r in main]
        ours_l = [_split(r.ours[ml])[0] for r in main]
        th_p = [_split(r.thesis[mp])[0] for r in main]
        th_l = [_split(r.thesis[ml])[0] for r in main]
        ax.bar(x - 0.2, ours_p, 0.4, label="predictive (ours)", color="tab:blue")
        ax.bar(x + 0.2, ours_l, 0.4, label="logarithmic (ours)", color="tab:orange")
        ax.plot(x - 0.2, th_p, "k_", ms=14, mew=2, label="predictive (thesis)")
        ax.plot(x + 0.2, th_l, "kx", ms=7, mew=1.5, label="logarithmic (thesis)")
        ax.set_ylabel(ylabel)
        ax.grid(axis="y", alpha=0.3)
        if mp == "pred_max_qalpha":
            ax.axhline(12_000, color="red", ls="--", lw=1, label="design limit")
        else:
            ax.axhline(0, color="k", lw=0.6)
        ax.legend(fontsize=8, ncol=3)
    axes[1].set_xticks(x, labels, rotation=35, ha="right", fontsize=8)
    fig.suptitle("Predictive vs logarithmic steering (Tables 7-9 to 7-12)")
    fig.tight_layout()
    p = out / "pred_vs_log.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)

    fig, axes = plt.subplots(2, 1, figsize=(11, 8), sharex=True)
    for row in tabs["4-2"].rows:
        h = result.case_results[row.cases[""]].get("history")
        if not h:
            continue
        steer = {"predictive": "pred.", "logarithmic": "log."}[row.cond[1]]
        lab = f"{row.cond[0]}: {steer}, {row.cond[2]} wind, {row.cond[3]}"
        ls = "-" if row.cond[1] == "predictive" else "--"
        axes[0].plot(h["t_s"], h["thrust_err_pct"], ls, lw=0.9, label=lab)
        axes[1].plot(h["t_s"], h["mass_err_pct"], ls, lw=0.9, label=lab)
    for ax, yl in zip(axes, ("vacuum thrust error, %", "mass error, %")):
        ax.axvline(EST_T_START_S, color="grey", ls=":", lw=1)
        ax.set_ylabel(yl)
        ax.grid(alpha=0.3)
    axes[0].set_ylim(-2.0, 2.0)
    axes[1].set_xlabel("time, s")
    axes[0].legend(fontsize=7, ncol=2)
    fig.suptitle("Thrust-mass estimator errors, Table 4-2 runs (estimate - truth)")
    fig.tight_layout()
    p = out / "estimator_errors.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    t73 = tabs["7-3"]
    for ci, color in zip(range(3), ("tab:blue", "tab:orange", "tab:green")):
        rows = t73.rows[ci::3]
        ns = [int(r.cond[0]) for r in rows]
        lab = rows[0].cond[1].split(":")[0]
        for ax, mid in zip(axes, ("q_err", "max_qalpha")):
            ax.plot(ns, [_split(r.ours[mid])[0] for r in rows], "o-", color=color,
                    label=f"{lab} ours")
            ax.plot(ns, [_split(r.thesis[mid])[0] for r in rows], "s--", color=color,
                    mfc="none", label=f"{lab} thesis")
    axes[0].set_ylabel("Q_err, psf")
    axes[1].set_ylabel("max q-alpha, deg psf")
    for ax in axes:
        ax.set_xlabel("Nsteer")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("Nsteer studies (Table 7-3): A 90 deg no wind, B 118 deg head wind, "
                 "C 10 % gradient head wind")
    fig.tight_layout()
    p = out / "nsteer.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)
    return paths


def write_campaign(result: CampaignResult, out_dir: str | Path) -> list[Path]:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    index = ["# Thesis campaign: ours beside the thesis's", "",
             f"{len(result.flights)} distinct batch flights on {result.engine}, "
             f"{result.wall_s:.1f} s.", ""]
    for tab in result.tables:
        md, cs = out / f"{tab.slug}.md", out / f"{tab.slug}.csv"
        md.write_text(table_markdown(tab))
        cs.write_text(table_csv(tab))
        paths += [md, cs]
        index += [table_markdown(tab), ""]
    readme = out / "README_table.md"
    readme.write_text(readme_table(next(t for t in result.tables if t.id == "main")))
    paths.append(readme)
    index += ["## Acceptance checks", ""]
    for name, ok, detail in acceptance(result):
        index.append(f"- {'PASS' if ok else 'MISS'}: {name} ({detail})")
    try:
        pngs = plot_all(result, out)
        paths += pngs
        index += [""] + [f"![{p.stem}]({p.name})" for p in pngs]
    except ImportError:
        pass
    summary = out / "campaign.md"
    summary.write_text("\n".join(index) + "\n")
    paths.insert(0, summary)
    return paths
