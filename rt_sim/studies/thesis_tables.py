"""The thesis campaign's tables: every case of the thesis's Chapter 7 and the thesis's numbers.

What each table flies (a ``Case``: built-in scenario, steering law, ``--set`` overrides), what
it reports (``Metric``) and the thesis's value of each (from the OCR text of the thesis,
seed/000_a64e70de97fbc583.txt): Tables 7-9 to 7-13, 5-1, 4-2, 7-1 and 7-2 (no flight), 7-3,
7-5, 7-6, 7-8, the main table ("main", Tables 7-9 to 7-13 in one) and the reproductions
8-wind, 8-drag and 8-kick.
Flying them is rt_sim.studies.campaign, writing them rt_sim.studies.campaign_report.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from flight_sw.options import format_assignment
from rt_sim.scenario import load_scenario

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
# the reproduction's launch maneuver, targeted for a 90 deg launch whatever the launch
THESIS_KICK = {"fsw.launch_maneuver": "vertical"}
# the alpha loop's phase changes as in Sec. 3.6: E_bias the attitude error alone, alpha_c
# stepping to 0 at 3 s to go
THESIS_TRANSITIONS = {"fsw.transitions": "thesis"}
EST_T_START_S = 16.0              # Table 4-2: maximum errors for t > 16 s
EST_T_CHECK_S = 39.0              # and the errors at 39 s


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
        return load_scenario(self.scenario, self.overrides())

    def flight_key(self) -> tuple:
        """Identical for two cases that are the same flight."""
        vals = self.scenario_obj().values
        return tuple(sorted((k, v) for k, v in vals.items() if k not in ("name", "description")))


def flown_with(rows) -> str:
    """Which flight-software options flew ``rows``: the ``fsw.*`` settings every case of
    every row shares (the steering law aside), or the defaults."""
    shared = None
    for row in rows:
        for case in row.cases.values():
            fsw = {(k, v) for k, v in case.sets if k.startswith("fsw.") and k != "fsw.steering"}
            shared = fsw if shared is None else shared & fsw
    if not shared:
        return "default flight-software options (rtsim keys fsw.)"
    return "flight-software options " + ", ".join(f"{k}={v}" for k, v in sorted(shared))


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


def _t7_12_rows(launches: tuple, **sets) -> list[Row]:
    """Table 7-12's rows for ``launches`` (both laws, every wind), flown with ``sets``."""
    rows = []
    for steer in ("predictive", "logarithmic"):
        for launch in launches:
            for wind in ("none", "tail", "head", "cross"):
                v = T7_12[launch][wind]
                qa, t, qe = v[:3] if steer == "predictive" else v[3:]
                rows.append(_r((steer, f"{launch} deg", wind),
                               wind_case(launch, wind, steer).with_sets(**sets), qa, t, qe))
    return rows


def table_7_12() -> Table:
    rows = _t7_12_rows((90, 62, 118))
    return Table("7-12", "Predictive vs logarithmic responses to wind and launch conditions",
                 ("steering", "launch", "wind"), FLIGHT_METRICS, rows,
                 ("Winds: our synthetic 99th-percentile-style profile (docs/REFERENCE.md); the "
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


# The main table (Tables 7-9 to 7-13 in one): case -> (predictive case, logarithmic case or None, thesis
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
    return Table("main", "Chapter 7 results (Tables 7-9 to 7-13)", ("case",), MAIN_METRICS, rows,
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


def table_8_kick() -> Table:
    """Reproduction beside improvement: Table 7-12's tilted launches with the reproduction's
    launch maneuver.

    The default kick is targeted for the measured launch angle (``fsw.launch_maneuver =
    targeted``, flight_sw/launch.py); this table flies the 62 and 118 deg rows of Table 7-12
    with ``fsw.launch_maneuver = vertical``, the kick targeted for a 90 deg launch that the
    thesis's tables were reproduced with. The logarithmic law's misses at 118 deg (82-99 psf in
    the thesis) are a property of that kick: with the targeted one they shrink."""
    rows = _t7_12_rows((62, 118), **THESIS_KICK)
    return Table("8-kick", "Tilted launches with the kick targeted for a vertical launch "
                 "(fsw.launch_maneuver = vertical)", ("steering", "launch", "wind"),
                 FLIGHT_METRICS, rows,
                 ("Table 7-12's 62 and 118 deg rows with the launch maneuver the thesis's "
                  "tables were first reproduced with: targeted for a 90 deg launch, pitchover "
                  "at 2-5 s, its correction pulling every launch toward the vertical launch's "
                  "gamma history. The default (fsw.launch_maneuver = targeted) is targeted for "
                  "the measured launch angle, pitchover at 1.5-3 s; this is the reproduction "
                  "it improves on.",))


NOZZLE_LIMIT = Metric("nozzle_limit", "nozzle at a limit, frames", "nozzle_at_limit_frames",
                      fmt="{:,.0f}")


def table_beyond() -> Table:
    """Off the thesis's matrix, where the thesis's algorithms are weakest: its own variable-
    thrust profile flown with steering (no table of the thesis does), and the worst corners of
    a sweep over thrust profile x launch angle x wind. No thesis values: the goals are issue
    14's (|Q_err| <= 3 psf, max q-alpha under the limits, no frame at a nozzle limit)."""
    rows = []
    for wind in ("none", "head", "tail", "cross"):
        rows.append(Row(("sawtooth", "90 deg", wind), {"": Case.of("sawtooth", **WINDS[wind])},
                        {"max_qalpha": None, "q_err": None, "nozzle_limit": None}))
    at118 = {**HEAD, "launch.angle_deg": 118.0}
    for cond, case in ((("thrust 110 %", "118 deg", "head"), Case.of("thrust110", **at118)),
                       (("10 % gradient", "118 deg", "head"), Case.of("gradient10", **at118)),
                       (("nominal", "90 deg", "cross"), Case.of("crosswind"))):
        rows.append(Row(cond, {"": case},
                        {"max_qalpha": None, "q_err": None, "nozzle_limit": None}))
    return Table("beyond", "Beyond the thesis's matrix (predictive steering, default options)",
                 ("thrust", "launch", "wind"), (QA, QERR, NOZZLE_LIMIT), rows,
                 ("The thesis flies the sawtooth profile (Fig. 2-5) in Table 4-2 only, for its "
                  "estimator; here it is flown with steering. The other rows are the worst "
                  "corners of a sweep of thrust profile x launch angle x wind. Goals (issue "
                  "14): |Q_err| <= 3 psf, max q-alpha under 12,000 deg psf, no frame at a "
                  "nozzle limit after 12 s.",))


def table_8_transitions() -> Table:
    """Reproduction beside improvement: the main table's predictive cases with Sec. 3.6's phase
    changes (``fsw.transitions = thesis``).

    By default the alpha loop starts bumpless at 12 s (E_bias takes in the alpha estimate) and
    fades alpha_c out over the second before the terminal phase. The thesis's step at either
    end saturates the command, and a saturated command drives the rate-limited nozzle into a
    limit cycle between its stops at ~10 rad/s (``rtsim stability``'s second table)."""
    rows = []
    for label, pred, tp, _tl in main_cases():
        row = _r((label,), pred.with_sets(**THESIS_TRANSITIONS), *tp)
        row.thesis["nozzle_limit"] = None
        rows.append(row)
    return Table("8-transitions", "Predictive steering with the thesis's phase changes "
                 "(fsw.transitions = thesis)", ("case",), (QA, QERR, NOZZLE_LIMIT), rows,
                 ("The main table's predictive cases with E_bias the attitude error alone at "
                  "12 s and alpha_c stepping to 0 at 3 s to go (Sec. 3.6). Each step saturates "
                  "the nozzle command; the rate-limited nozzle then cycles between its stops "
                  "(nozzle at a limit: frames after 12 s). The default, fsw.transitions = "
                  "bumpless, is the improvement on it.",))


def sounding(direction: str, scale: float = 1.0) -> dict:
    """The ``fsw.wind_dol`` options of a thesis99 sounding blowing toward ``direction``."""
    out = {"fsw.wind_dol": "thesis99", "fsw.wind_dol_direction": direction}
    if scale != 1.0:
        out["fsw.wind_dol_scale"] = scale
    return out


def table_dol() -> Table:
    """Beyond the thesis: the main table's wind rows with a day-of-launch sounding
    (``fsw.wind_dol``, flight_sw/wind_dol.py) that the predictor and the thrust-mass estimator
    fly, then the 90 deg head and tail winds with the truth 20 % under and over the sounding
    (the sounding-to-flight change)."""
    rows = []
    for launch in (90, 62, 118):
        for wind in ("tail", "head", "cross"):
            v = T7_12[launch][wind]
            rows.append(_r((f"{launch} deg, {wind} wind", "x1.0"),
                           wind_case(launch, wind, "predictive").with_sets(**sounding(wind)),
                           *v[:3]))
    for wind in ("tail", "head"):
        for truth in (0.8, 1.2):
            rows.append(_r((f"90 deg, {wind} wind", f"x{truth:g}"),
                           wind_case(90, wind, "predictive").with_sets(
                               **sounding(wind), **{"wind.scale": truth}), None))
    return Table("dol", "Predictive steering with a day-of-launch sounding (fsw.wind_dol = "
                 "thesis99)", ("case", "truth wind / sounding"), FLIGHT_METRICS, rows,
                 ("The sounding is the thesis99 profile in the flight's wind direction; the "
                  "predictor takes its drag from the air-relative speed and targets the "
                  "air-relative Q at burnout (the Q that Q_err scores), and the thrust-mass "
                  "estimator its drag from the same speed. The thesis's values are its flights "
                  "without one. The last rows fly a truth wind 0.8 and 1.2 times the sounding.",))


def all_tables() -> list[Table]:
    return [table_main(), table_7_9(), table_7_10(), table_7_11(), table_7_12(), table_7_13(),
            table_5_1(), table_4_2(), table_7_1(), table_7_2(), table_7_3(), table_7_5(),
            table_7_6(), table_7_8(), table_8_wind(), table_8_drag(), table_8_kick(),
            table_8_transitions(), table_dol(), table_beyond()]



def split_value(v) -> tuple:
    """A row's metric value as (value, time of occurrence or None)."""
    if isinstance(v, tuple):
        return v
    return v, None
