"""Flight-software options (scenario keys under ``fsw.``), with the thesis's defaults.

Defaults follow Sec. 7.2-7.4: Nsteer 25, COUNTdelay 2, update option 2, no altitude
compensation, RK4 at 0.1 s, Q_desired 1200 psf. Defaults beyond the thesis:

* the thrust-mass estimator takes its drag from air-relative q, with the wind estimated from
  the two angles of attack (Chapter 8's first recommendation, ``fsw.estimator_mode = "wind"``);
* a factor on the stored drag is estimated in flight beside thrust level and gradient and fed
  to the thrust-mass estimator and the predictor (``fsw.drag_model = "adaptive"``,
  flight_sw/drag_estimator.py): a drag-model error no longer reads as thrust and mass flow.

A third: the thrust-mass estimator's mass flow is the Eq. 4.12 thrust over Isp g
(``fsw.mass_flow = "midpoint"``, flight_sw/thrust_mass.py); Eq. 4.9 as written over-burns
~0.4 slug and cost the nominal predictive flight ~2.7 psf of Q_err.

``fsw.estimator_mode = "thesis"`` with ``fsw.drag_model = "fixed"`` and ``fsw.mass_flow =
"thesis"`` is Sec. 4's estimator exactly (earth-relative q, the stored CA as is, Eq. 4.9).

A fourth: the launch maneuver is targeted for the measured launch angle, with an earlier
pitchover (``fsw.launch_maneuver = "targeted"``, flight_sw/launch.py); ``"vertical"`` is the
reproduction's kick, targeted for a 90 deg launch whatever the launch.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

from flight_sw.alpha_command import FADE_S
from flight_sw.drag_estimator import T_SWITCH_MIN_S
from flight_sw.wind_dol import DIRECTIONS, SOUNDINGS
from flight_sw.launch import PROGRAMS
from flight_sw.options import (Option, OptionError, at_least, between, check_conditions, greater,
                               validate)

# read by flight_sw/predictive.py (predictive steering and its predictor) only
PREDICTIVE = ("fsw.steering", ("predictive",))

# the steering laws, each with what it does (fsw.steering's choices; rtsim fly --help)
STEERING_LAWS: dict[str, str] = {
    "predictive": "every Nsteer cycles, predict q at burnout along the zero-alpha trajectory "
                  "and correct the commanded flight path angle to meet fsw.q_desired_psf "
                  "(Chapter 3)",
    "logarithmic": "gamma_c = gamma_kick - M ln(t / t_kick) (Eq. 5.14, Sec. 5.3), M fitted "
                   "before launch on the nominal zero-alpha reference",
    "exponential": "gamma_c = gamma_cmdf + (gamma_kick - gamma_cmdf) exp(-k_s (t - t_kick)) "
                   "(Eq. 5.1, Sec. 5.2), fitted before launch on the nominal reference",
}

FSW_SCHEMA: dict[str, Option] = {
    "fsw.steering": Option(str, "predictive", "steering law from the end of the launch "
                           "maneuver (12 s) to burnout", choices=tuple(STEERING_LAWS)),
    "fsw.nsteer": Option(int, 25, "steering cycles between predictive updates (Nsteer)",
                         check=between(1, 1000), applies_when=PREDICTIVE, unit="cycles"),
    "fsw.nsteer_relieved": Option(int, 5, "steering cycles between predictive updates when "
                                  "load relief is on (a sounding, or without one a design "
                                  "shear: fsw.qalpha_budget_deg_psf keeps the loads of the "
                                  "more frequent corrections in budget)",
                                  check=between(1, 1000), applies_when=PREDICTIVE,
                                  unit="cycles"),
    "fsw.count_delay": Option(int, 2, "steering cycles from point A to point B (COUNTdelay)",
                              check=between(0, 100), applies_when=PREDICTIVE, unit="cycles"),
    "fsw.update_option": Option(int, 2, "1: step gamma_p at B; 2: parcel over Nsteer cycles",
                                choices=(1, 2), applies_when=PREDICTIVE),
    "fsw.altitude_compensation": Option(bool, False, "gamma_c = gamma_p - K_H (H - H_p)",
                                        applies_when=PREDICTIVE),
    "fsw.integrator": Option(str, "rk4", "predictor integrator",
                             choices=("rk4", "modified_euler", "euler"), applies_when=PREDICTIVE),
    "fsw.step_s": Option(float, 0.1, "predictor step", check=between(0.001, 5.0),
                         applies_when=PREDICTIVE, unit="s"),
    "fsw.q_desired_psf": Option(float, 1200.0, "targeted dynamic pressure at burnout",
                                check=greater(0.0), unit="psf"),
    "fsw.ca_scale": Option(float, 1.0, "error factor on the stored CA functionalization",
                           check=greater(0.0)),
    "fsw.pressure_scale": Option(float, 1.0, "error factor on stored density and pressure",
                                 check=greater(0.0)),
    "fsw.true_thrust_mass": Option(bool, False, "feed truth thrust and mass (Sec. 7.6)"),
    "fsw.kst_scale": Option(float, 1.0, "factor on the steering gain K_st (sensitivity studies)",
                            check=greater(0.0)),
    "fsw.kst_scale_relieved": Option(float, 2.0, "a further factor on K_st when load relief "
                                     "is on (a sounding, or without one a design shear): the "
                                     "steering closes its path errors "
                                     "twice as fast, its loads held by the relief's budget "
                                     "(docs/gnc.md, \"With relief\")",
                                     check=between(0.1, 10.0), applies_when=PREDICTIVE),
    "fsw.crossover_scale_relieved": Option(float, 8.0, "when load relief is on (a sounding, "
                                           "or without one the data load's design shear): "
                                           "the alpha estimate's crossover rises from the "
                                           "thesis's 4 rad/s at 375 psf in proportion to "
                                           "q, up to this many times it, 32 rad/s from "
                                           "3,000 psf (flight_sw/alpha_estimator.py; "
                                           "docs/gnc.md, \"The alpha estimate at the "
                                           "accelerometer's speed\"); 1: the thesis's 4 "
                                           "rad/s", check=between(1.0, 16.0)),
    "fsw.terminal_s_relieved": Option(float, 2.0, "when load relief is on (a sounding, or "
                                      "without one a design shear): the time to go to the "
                                      "estimated burnout from which the "
                                      "alpha command is zero (the thesis's 3 s without; "
                                      "docs/gnc.md, \"With relief\")",
                                      check=between(1.0, 10.0), applies_when=PREDICTIVE,
                                      unit="s"),
    "fsw.qalpha_limit_deg_psf": Option(float, 10_000.0, "q-alpha command limit",
                                       check=greater(0.0), unit="deg psf"),
    "fsw.qalpha_budget_deg_psf": Option(float, 7_750.0, "load relief with a sounding (the "
                                        "data load's or fsw.wind_dol), or without one with "
                                        "a design shear: the q-alpha the command and the "
                                        "shear transients share (flight_sw/core.py "
                                        "relief_limit, relief_room)", check=greater(0.0),
                                        unit="deg psf"),
    "fsw.wind_feedforward_s": Option(float, 0.25, "with a sounding: the alpha loop is led "
                                     "by the change the sounding's wind will make to the "
                                     "air-relative alpha over this much of the climb "
                                     "(flight_sw/core.py wind_feedforward); 0: none",
                                     check=between(0.0, 5.0), unit="s"),
    "fsw.design_shear_per_kft": Option(float, 0.0, "without a sounding: load relief for a "
                                       "shear not yet seen: the alpha command is left what "
                                       "the q-alpha budget leaves after the transient of a "
                                       "shear of this many ft/s per 1,000 ft (flight_sw/"
                                       "core.py relief_room), and the steering flies its "
                                       "relieved settings; 0: none, or the mission data "
                                       "load's relief.design_shear_per_kft (docs/MISSION.md)",
                                       check=between(0.0, 200.0), unit="ft/s per kft"),
    "fsw.sounding_check_z": Option(float, 50.0, "with a sounding: until the kick ends, the "
                                   "wind measured in flight is fitted as a factor on the "
                                   "sounding's, and once the fit is this far from 1 (in the "
                                   "estimate's noise, ft/s sqrt(s)) the sounding is flown "
                                   "times that factor (flight_sw/sounding_check.py); 0: off",
                                   check=at_least(0.0), unit="ft/s sqrt(s)"),
    "fsw.residual_hypothesis": Option(bool, True, "without a thrust residual stated by the "
                                      "data load: a second drag filter that models one runs "
                                      "beside the first and is flown once the measurements "
                                      "make it 100 times likelier, not before the kick's end "
                                      "and the model check's window after it "
                                      f"({T_SWITCH_MIN_S:g} s; flight_sw/drag_estimator.py, "
                                      "docs/gnc.md)"),
    "fsw.wind_path": Option(str, "air", "with a sounding, the path the predictive steering "
                            "holds and the kick is targeted for: zero air-relative alpha and "
                            "sideslip through the measured wind, a cross wind turning the "
                            "heading upwind (air: load relief by the path), or zero "
                            "earth-relative alpha in the launch plane (earth, the thesis's path; "
                            "flight_sw/predictor.py _air_deriv)", choices=("air", "earth"),
                            applies_when=PREDICTIVE),
    "fsw.nozzle_shaping": Option(str, "compensated", "the nozzle command sent: the controller's "
                                 "output (none), or kept within the actuator's rate limit "
                                 "by a phase-compensated rate limiter (compensated; "
                                 "flight_sw/control.py shaped_command)",
                                 choices=("none", "compensated")),
    "fsw.estimator_mode": Option(str, "wind",
                                 "thesis: earth-relative drag (Sec. 4); wind: air-relative, "
                                 "from the two angles of attack (Chapter 8)",
                                 choices=("thesis", "wind")),
    "fsw.drag_model": Option(str, "adaptive",
                             "fixed: the stored CA as is (Sec. 4); adaptive: a drag factor "
                             "estimated in flight beside thrust level and gradient, used by "
                             "the thrust-mass estimator and the predictor",
                             choices=("fixed", "adaptive")),
    "fsw.launch_maneuver": Option(str, "targeted",
                                  "; ".join(f"{p.name}: {p.what}" for p in PROGRAMS.values()),
                                  choices=tuple(PROGRAMS)),
    "fsw.thrust_trend": Option(str, "estimated",
                               "hold: the predictor holds the current thrust ratio to burnout "
                               "(Eq. 3.17-3.18); adaptive: hold it while the drag filter's "
                               "model (thrust level + gradient) fits, the burn's mean ratio "
                               "once it does not; estimated: as adaptive, flying the gradient "
                               "KG the drag filter estimates (Eq. A.8; "
                               "flight_sw/drag_estimator.py) while its model fits and KG is "
                               "one a motor has (flight_sw/thrust_mass.py), and re-targeting "
                               "the launch maneuver for it at 6-8 s (flight_sw/launch.py)",
                               choices=("hold", "adaptive", "estimated"),
                               applies_when=PREDICTIVE),
    "fsw.wind_dol": Option(str, "none",
                           "day-of-launch wind: none, or the sounding (flight_sw/wind_dol.py) "
                           "uploaded before launch. The predictor flies it (drag from the "
                           "air-relative speed, air-relative Q targeted at burnout) and the "
                           "thrust-mass estimator takes its drag from the same speed",
                           choices=("none",) + tuple(SOUNDINGS), applies_when=PREDICTIVE),
    "fsw.wind_dol_direction": Option(str, "head", "the direction the sounding's wind blows "
                                     "toward, as wind.direction",
                                     choices=tuple(DIRECTIONS),
                                     applies_when=("fsw.wind_dol", tuple(SOUNDINGS))),
    "fsw.wind_dol_scale": Option(float, 1.0, "factor on the sounding's speed, as wind.scale",
                                 check=at_least(0.0),
                                 applies_when=("fsw.wind_dol", tuple(SOUNDINGS))),
    "fsw.transitions": Option(str, "bumpless",
                              "the phase changes of the alpha loop. thesis: at 12 s E_bias is "
                              "the attitude error (Sec. 3.6), and alpha_c steps to 0 at 3 s to "
                              "go; bumpless: E_bias takes in the alpha estimate too, so the "
                              "command does not step by K_c alpha, and alpha_c fades to 0 over "
                              f"the {FADE_S:g} s before",
                              choices=("thesis", "bumpless")),
    "fsw.mass_flow": Option(str, "midpoint",
                            "thesis: dM = M_{k-1} A_thrust Ts / (Isp g) (Eq. 4.9); midpoint: "
                            "dM = F_est Ts / (Isp g) with F_est of Eq. 4.12, mass flow "
                            "consistent with the thrust estimate",
                            choices=("thesis", "midpoint")),
}


@dataclass(frozen=True)
class FswConfig:
    steering: str = "predictive"
    nsteer: int = 25
    nsteer_relieved: int = 5
    count_delay: int = 2
    update_option: int = 2
    altitude_compensation: bool = False
    integrator: str = "rk4"
    step_s: float = 0.1
    q_desired_psf: float = 1200.0
    ca_scale: float = 1.0
    pressure_scale: float = 1.0
    true_thrust_mass: bool = False
    kst_scale: float = 1.0
    kst_scale_relieved: float = 2.0
    terminal_s_relieved: float = 2.0
    crossover_scale_relieved: float = 8.0
    qalpha_limit_deg_psf: float = 10_000.0
    qalpha_budget_deg_psf: float = 7_750.0
    wind_feedforward_s: float = 0.25
    design_shear_per_kft: float = 0.0
    sounding_check_z: float = 50.0
    residual_hypothesis: bool = True
    wind_path: str = "air"
    nozzle_shaping: str = "compensated"
    estimator_mode: str = "wind"
    drag_model: str = "adaptive"
    mass_flow: str = "midpoint"
    launch_maneuver: str = "targeted"
    thrust_trend: str = "estimated"
    wind_dol: str = "none"
    wind_dol_direction: str = "head"
    wind_dol_scale: float = 1.0
    transitions: str = "bumpless"

    @classmethod
    def from_options(cls, values: dict[str, Any]) -> "FswConfig":
        """From dotted ``fsw.*`` keys (other keys are ignored); raises OptionError."""
        mine = {k: v for k, v in values.items() if k.startswith("fsw.")}
        checked = validate(FSW_SCHEMA, mine)
        return cls(**{k.removeprefix("fsw."): v for k, v in checked.items()})

    def as_options(self) -> dict[str, Any]:
        return {f"fsw.{f.name}": getattr(self, f.name) for f in fields(self)}


# a mismatch between the schema and the dataclass is a programming error: fail at import
assert {f"fsw.{f.name}" for f in fields(FswConfig)} == set(FSW_SCHEMA), "FSW schema drift"
assert all(getattr(FswConfig, k.removeprefix("fsw.")) == o.default for k, o in FSW_SCHEMA.items())
check_conditions(FSW_SCHEMA)

__all__ = ["FSW_SCHEMA", "FswConfig", "OptionError", "STEERING_LAWS"]
