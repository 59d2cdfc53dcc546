"""Scenarios: TOML files (built-in names or paths) validated before any run.

Every key is dotted (``launch.angle_deg``) and typed; an unknown key, a wrong type or an
out-of-range value is refused with one line naming the key. ``--set KEY=VALUE`` overrides use
the same keys. Angles are degrees here, radians everywhere inside the code.

A key that only has an effect under another key's value declares it (``applies_when``, beside
the option); a key set in the scenario file or by ``--set`` (whatever its value) whose
condition is false under the resolved scenario is refused with one line naming both keys:
``propulsion.kburn2: has no effect unless propulsion.profile = "scaled" (it is "nominal")``.
"""
from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from flight_sw.config import FSW_SCHEMA
from flight_sw.options import (Option, OptionError, applies, at_least, between,
                               check_applicable, check_conditions, closest, flatten, greater,
                               inapplicable_reason, key_line, parse_assignment,
                               read_user_text, to_toml, validate)

WIND_MODEL = ("wind.profile", ("model",))       # the wind model's own keys apply with it
MISSION = ("mission.load", ("vehicle",))        # the data load's knowledge errors apply with it
SOUNDING = ("mission.sounding", ("measured",))
SOUNDING_PRESSURE = ("mission.sounding_pressure", ("measured",))
# what the mission data load knows of the truth vehicle, each off by its error
# mission.<name>_error_pct (rt_sim/run/mission_load.py)
KNOWLEDGE_ERRORS = {
    "burnout_weight": "the weighed burnout weight's error",
    "propellant_weight": "the weighed propellant load's error",
    "isp": "the lot's measured Isp's error",
    "burn_rate": "the error of the burn rate predicted from the measured grain temperature",
}

PLANT_SCHEMA: dict[str, Option] = {
    "name": Option(str, "custom", "scenario name"),
    "description": Option(str, "", "one line on what the scenario is for"),
    "seed": Option(int, 0, "seed of every random draw (sensor noise)", check=at_least(0),
                   applies_when=("sensors.noise", ("realistic",))),
    "launch.angle_deg": Option(float, 90.0, "launch angle in the pitch plane above downrange "
                               "(90: vertical; Sec. 2.3)",
                               check=between(0.0, 180.0, open_ends=True), unit="deg"),
    "propulsion.profile": Option(str, "nominal", "vacuum thrust profile (Sec. 2.2, Appendix A)",
                                 choices=("nominal", "scaled", "gradient", "sawtooth", "trace")),
    "propulsion.trace_file": Option(str, "", "your motor's trace: a CSV of t_s, thrust_vac_lbf "
                                    "(path from the working directory; rt_sim/plant/"
                                    "thrust_trace.py)", applies_when=("propulsion.profile",
                                                                      ("trace",))),
    "propulsion.kburn2": Option(float, 1.0, "thrust scale of the 'scaled' profile (KBURN2, "
                                "Eq. A.6)", check=greater(0.0),
                                applies_when=("propulsion.profile", ("scaled",))),
    "propulsion.gradient_pct": Option(float, 0.0, "thrust rise at burnout of 'gradient' "
                                      "(100 DELK, Eq. A.8)", check=between(-30.0, 30.0),
                                      applies_when=("propulsion.profile", ("gradient",)),
                                      unit="%"),
    "propulsion.isp_scale": Option(float, 1.0, "truth: factor on the motor's Isp (more thrust "
                                   "from the same mass flow)", check=between(0.8, 1.2)),
    "propulsion.propellant_scale": Option(float, 1.0, "truth: factor on the propellant load, "
                                          "burned in the same time (mass flow and thrust "
                                          "times it)", check=between(0.8, 1.2)),
    "propulsion.shape_pct": Option(float, 0.0, "truth: 1-sigma of a smooth random "
                                   "perturbation of the thrust's shape between rise and "
                                   "tailoff, total impulse kept (a spline through first-"
                                   "order Gauss-Markov knots; 0: none)",
                                   check=between(0.0, 10.0), unit="%"),
    "propulsion.shape_tau_s": Option(float, 5.0, "truth: correlation time of the thrust-shape "
                                     "perturbation", check=between(0.5, 60.0), unit="s"),
    "propulsion.shape_seed": Option(int, 0, "truth: seed of the thrust-shape perturbation",
                                    check=at_least(0)),
    "propulsion.burn_rate_scale": Option(float, 1.0, "truth: the motor's burn rate against "
                                         "the nominal (grain temperature and lot): thrust "
                                         "times it, burn time over it, impulse kept (Eq. "
                                         "A.6-A.7 on any profile)", check=between(0.8, 1.2)),
    "propulsion.progressivity_pct": Option(float, 0.0, "truth: thrust times 1 + P (x - 1/2) "
                                           "over the web, x the fraction burned, impulse kept",
                                           check=between(-20.0, 20.0), unit="%"),
    "propulsion.hump_pct": Option(float, 0.0, "truth: a mid-web hump, thrust times "
                                  "1 + H sin(pi x), impulse kept", check=between(-20.0, 20.0),
                                  unit="%"),
    "propulsion.sliver_pct": Option(float, 0.0, "truth: propellant left unburned at burnout, "
                                    "% of the load (thrust and mass flow times 1 - it)",
                                    check=between(-5.0, 5.0), unit="%"),
    "mass.dry_scale": Option(float, 1.0, "truth: factor on the dry (burnout) mass",
                             check=between(0.8, 1.2)),
    "mass.xcg_shift_ft": Option(float, 0.0, "truth: shift of the centre of gravity toward "
                                "the nose, at liftoff and burnout alike", check=between(-5, 5),
                                unit="ft"),
    "mass.inertia_scale": Option(float, 1.0, "truth: factor on the pitch and yaw inertia",
                                 check=between(0.5, 1.5)),
    "aero.ca_scale": Option(float, 1.0, "truth: factor on the axial-force coefficient CA(M)",
                            check=between(0.5, 1.5)),
    "aero.cn_alpha_scale": Option(float, 1.0, "truth: factor on the normal-force slope "
                                  "CN_alpha(M)", check=between(0.5, 1.5)),
    "aero.xcp_shift_ft": Option(float, 0.0, "truth: shift of the centre of pressure toward "
                                "the nose (less static stability)", check=between(-10, 10),
                                unit="ft"),
    "actuator.wn_scale": Option(float, 1.0, "truth: factor on the nozzle actuator's natural "
                                "frequency (62.8 rad/s)", check=between(0.5, 2.0)),
    "actuator.zeta_scale": Option(float, 1.0, "truth: factor on the actuator's damping ratio "
                                  "(0.5)", check=between(0.3, 2.0)),
    "actuator.bias_pitch_deg": Option(float, 0.0, "truth: nozzle misalignment in pitch: the "
                                      "thrust points this far off the actuator's position",
                                      check=between(-1.0, 1.0), unit="deg"),
    "actuator.bias_yaw_deg": Option(float, 0.0, "truth: nozzle misalignment in yaw",
                                    check=between(-1.0, 1.0), unit="deg"),
    "wind.profile": Option(str, "none", "wind profile (thesis99: the Fig. 2-6 stand-in; model: "
                           "a seeded random vector profile with thesis99 as its 99th "
                           "percentile, and a discrete gust; docs/REFERENCE.md)",
                           choices=("none", "thesis99", "model")),
    "wind.direction": Option(str, "head", "wind direction: along the pitch plane (head, tail) "
                             "or across it (cross)", choices=("head", "tail", "cross"),
                             applies_when=("wind.profile", ("thesis99",))),
    "wind.scale": Option(float, 1.0, "factor on the wind profile's speed", check=between(0, 5),
                         applies_when=("wind.profile", ("thesis99", "model"))),
    "wind.seed": Option(int, 0, "seed of the model's profile", check=at_least(0),
                        applies_when=WIND_MODEL),
    "wind.length_ft": Option(float, 3000.0, "the model's correlation length in altitude",
                             check=between(250.0, 50_000.0), unit="ft",
                             applies_when=WIND_MODEL),
    "wind.gust_fps": Option(float, 0.0, "the model's discrete 1-cosine gust: peak speed "
                            "(0: none)", check=between(0.0, 200.0), unit="ft/s",
                            applies_when=WIND_MODEL),
    "wind.gust_alt_ft": Option(float, 30_000.0, "altitude of the gust's peak",
                               check=between(0.0, 100_000.0), unit="ft",
                               applies_when=WIND_MODEL),
    "wind.gust_depth_ft": Option(float, 2_000.0, "the gust's thickness in altitude, "
                                 "calm to calm", check=between(100.0, 20_000.0), unit="ft",
                                 applies_when=WIND_MODEL),
    "wind.gust_direction_deg": Option(float, 0.0, "where the gust blows toward: 0 downrange "
                                      "(tail), 90 crossrange, 180 uprange (head)",
                                      check=between(0.0, 360.0), unit="deg",
                                      applies_when=WIND_MODEL),
    "mission.load": Option(str, "none", "the mission data load rtsim hands the flight "
                           "software before launch (docs/MISSION.md): none, it knows the "
                           "nominal vehicle; vehicle: this truth vehicle as weighed and "
                           "measured, off by the knowledge errors mission.*_error_pct",
                           choices=("none", "vehicle")),
    **{f"mission.{name}_error_pct": Option(float, 0.0, what, check=between(-10.0, 10.0),
                                           applies_when=MISSION, unit="%")
       for name, what in KNOWLEDGE_ERRORS.items()},
    "mission.hump_sigma_pct": Option(float, 0.0, "the data load's 1 sigma of the motor's "
                                     "mid-web hump (its reproducibility; the drag filter then "
                                     "estimates the hump)", check=between(0.0, 10.0),
                                     applies_when=MISSION, unit="%"),
    "mission.residual_sigma_pct": Option(float, 0.0, "the data load's 1 sigma of the trace's "
                                         "residual (the drag filter then estimates it)",
                                         check=between(0.0, 10.0), applies_when=MISSION,
                                         unit="%"),
    "mission.residual_tau_s": Option(float, 4.0, "that residual's correlation time",
                                     check=between(0.5, 60.0), applies_when=MISSION, unit="s"),
    "mission.design_shear_per_kft": Option(float, 0.0, "the data load's design shear: "
                                           "without a sounding, the load relief leaves the "
                                           "alpha command room for a shear not yet seen, "
                                           "this large (0: none; the program's set: 30; "
                                           "docs/gnc.md, \"Without a sounding, from the data "
                                           "load\")", check=between(0.0, 200.0),
                                           applies_when=MISSION, unit="ft/s per kft"),
    "mission.trace": Option(bool, False, "hand over the lot's predicted trace: the truth "
                            "profile and its modes (not its random residual) at the predicted "
                            "burn rate; false: the nominal shape at the predicted burn rate",
                            applies_when=MISSION),
    "mission.sounding": Option(str, "none", "the day's sounding in the data load (with "
                               "mission.load = \"none\", beside the nominal vehicle): none; "
                               "measured: the truth wind as a balloon measured it before "
                               "launch, changed by launch time (mission.sounding_change)",
                               choices=("none", "measured")),
    "mission.sounding_change": Option(float, 0.15, "the wind's change between the sounding "
                                      "and the flight: an independent wind-model profile "
                                      "times this (0.15: about 13 ft/s rms at 30 kft)",
                                      check=between(0.0, 2.0), applies_when=SOUNDING),
    "mission.sounding_seed": Option(int, 0, "seed of that change", check=at_least(0),
                                    applies_when=SOUNDING),
    "mission.sounding_step_ft": Option(float, 1000.0, "the sounding's levels: 1,000 ft, a "
                                       "rawinsonde's reporting levels, roughly; 250 ft, the "
                                       "wind model's own rows, as a radar-tracked Jimsphere "
                                       "resolves them (the program's set's; docs/gnc.md, "
                                       "\"What a finer sounding buys\")",
                                       check=between(250.0, 5000.0), applies_when=SOUNDING,
                                       unit="ft"),
    "mission.sounding_pressure": Option(str, "none", "the sounding's pressure: none, it "
                                        "carries winds alone (a radar-tracked Jimsphere's; "
                                        "the flight software flies its stored pressure, Eq. "
                                        "4.5); measured: the truth's at each level, off by "
                                        "mission.sounding_pressure_error_pct (a rawinsonde's, "
                                        "flown beside it)", choices=("none", "measured"),
                                        applies_when=SOUNDING),
    "mission.sounding_pressure_error_pct": Option(float, 0.0, "that pressure's error at every "
                                                  "level: the sonde's calibration and the "
                                                  "change by launch time",
                                                  check=between(-5.0, 5.0), unit="%",
                                                  applies_when=SOUNDING_PRESSURE),
    "plant.step_ms": Option(float, 2.5, "truth: the plant's RK4 integration step "
                            "(each choice divides the 5 ms command delay; why 2.5: the Integration "
                            "step section of docs/REFERENCE.md)",
                            choices=(0.25, 0.5, 1.0, 2.5, 5.0), unit="ms"),
    "sensors.noise": Option(str, "off", "IMU and navigation errors", choices=("off", "realistic")),
    "run.extra_s": Option(float, 0.0, "time flown past burnout", check=between(0.0, 60.0),
                          unit="s"),
    "fault.fsw_loss": Option(str, "hold", "when the flight software is lost: hold the last "
                             "command, center the nozzle, or abort the run",
                             choices=("hold", "center", "abort")),
    "fault.max_consecutive_late": Option(int, 20, "late commands in a row that count as losing "
                                         "the flight software", check=between(1, 100_000)),
    "fault.kill_fsw_at_s": Option(float, 0.0, "fault drill: SIGKILL the flight software rtsim "
                                  "started at this sim time (0: never)", check=at_least(0.0),
                                  unit="s"),
    "fault.stop_fsw_at_s": Option(float, 0.0, "fault drill: SIGSTOP it (a hang) at this sim "
                                  "time (0: never)", check=at_least(0.0), unit="s"),
    "run.max_late_commands": Option(int, 10, "realtime: late commands a flight may have and "
                                    "still be ok (more: outcome late, exit 4); lockstep allows "
                                    "none (a command missing run.lockstep_timeout_s is a fault)",
                                    check=at_least(0)),
    "run.lockstep_timeout_s": Option(float, 10.0, "lockstep: longest wait for one command; "
                                     "a miss is a fault (a dead flight software is seen at "
                                     "once by liveliness, a hung one within the 3 s lease)",
                                     check=between(0.001, 60.0), unit="s"),
    "run.stop_s": Option(float, 0.0, "stop the flight here (0: at burnout + run.extra_s)",
                         check=between(0.0, 600.0), unit="s"),
}

SCHEMA: dict[str, Option] = {**PLANT_SCHEMA, **FSW_SCHEMA}
check_conditions(SCHEMA)

BUILTIN_PACKAGE = "rt_sim.scenarios"


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: every key of SCHEMA with its value; ``explicit``: the keys its
    file(s) and overrides set (the rest are defaults)."""

    name: str
    values: dict[str, Any] = field(repr=False)
    source: str = "built-in"
    explicit: frozenset = field(default=frozenset(), repr=False)

    def __getitem__(self, key: str) -> Any:
        return self.values[key]

    def inactive(self) -> dict[str, str]:
        """{key: why it has no effect} for the keys that have none in this scenario."""
        return {k: inapplicable_reason(SCHEMA, self.values, k) for k in SCHEMA
                if not applies(SCHEMA, self.values, k)}

    def to_toml(self) -> str:
        """Every key; those without effect here commented out, with the reason."""
        return to_toml(self.values, self.inactive())

    def fsw_options(self) -> dict[str, Any]:
        return {k: v for k, v in self.values.items() if k.startswith("fsw.")}

    def with_overrides(self, overrides: dict[str, Any]) -> "Scenario":
        """This scenario with ``overrides`` on top, validated; an override without effect on
        the result is refused. (Keys of this scenario that the overrides leave without effect,
        e.g. its wind.direction under an override wind.profile = "none", are not: the
        override decided.)"""
        merged = dict(self.values)
        merged.update(overrides)
        checked = validate(SCHEMA, merged)
        check_applicable(SCHEMA, checked, overrides)
        return Scenario(self.name, checked, self.source, self.explicit | frozenset(overrides))


def builtin_names() -> list[str]:
    files = resources.files(BUILTIN_PACKAGE).iterdir()
    return sorted(p.name.removesuffix(".toml") for p in files if p.name.endswith(".toml"))


def _read_text(ref: str) -> tuple[str, str]:
    """(text, source) of a built-in name or a path; one-line errors for the rest."""
    if ref.endswith(".toml") or "/" in ref or Path(ref).exists():
        return read_user_text(ref, "scenario file"), str(Path(ref))
    names = builtin_names()
    if ref not in names:
        near = closest(ref, names, cutoff=0.6)
        hint = f"did you mean {near}? " if near else ""
        raise OptionError(f"scenario {ref!r}: unknown; {hint}built-ins are {', '.join(names)}")
    return resources.files(BUILTIN_PACKAGE).joinpath(f"{ref}.toml").read_text("utf-8"), "built-in"


def load_scenario(ref: str, overrides: list[str] | dict[str, Any] | None = None) -> Scenario:
    """Load, overlay ``--set`` overrides, and validate; raises OptionError with one line."""
    text, source = _read_text(ref)
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise OptionError(f"scenario {ref}: malformed TOML ({exc})") from None
    values = flatten(table)
    explicit = set(values)
    if source != "built-in":             # a user's file: its errors name the file and line
        try:
            validate(SCHEMA, values)
        except OptionError as exc:
            key = str(exc).split(":", 1)[0]
            line = key_line(text, key)
            raise OptionError(f"{source}:{line}: {exc}" if line else f"{source}: {exc}") \
                from None
    values.setdefault("name", Path(ref).stem if source != "built-in" else ref)
    if isinstance(overrides, dict):
        values.update(overrides)
        explicit |= set(overrides)
    else:
        for item in overrides or []:
            key, value = parse_assignment(item)
            values[key] = value
            explicit.add(key)
    checked = validate(SCHEMA, values)
    check_applicable(SCHEMA, checked, explicit)
    if checked["propulsion.profile"] == "trace":       # the trace read and checked now
        from rt_sim.plant.thrust_trace import trace_profile
        trace_profile(checked["propulsion.trace_file"])
    return Scenario(checked["name"], checked, source, frozenset(explicit))
