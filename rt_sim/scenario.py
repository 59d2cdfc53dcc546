"""Scenarios: TOML files (built-in names or paths) validated before any run.

Every key is dotted (``launch.angle_deg``) and typed; an unknown key, a wrong type or an
out-of-range value is refused with one line naming the key. ``--set KEY=VALUE`` overrides use
the same keys. Angles are degrees here, radians everywhere inside the code.
"""
from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from flight_sw.config import FSW_SCHEMA
from flight_sw.options import (Option, OptionError, at_least, between, flatten, greater,
                               parse_assignment, to_toml, validate)

PLANT_SCHEMA: dict[str, Option] = {
    "name": Option(str, "custom", "scenario name"),
    "description": Option(str, "", "one line on what the scenario is for"),
    "seed": Option(int, 0, "seed of every random draw (sensor noise)", check=at_least(0)),
    "launch.angle_deg": Option(float, 90.0, "launch angle in the pitch plane, deg",
                               check=between(0.0, 180.0, open_ends=True)),
    "propulsion.profile": Option(str, "nominal", "thrust profile (Appendix A)",
                                 choices=("nominal", "scaled", "gradient", "sawtooth")),
    "propulsion.kburn2": Option(float, 1.0, "thrust scale of the 'scaled' profile (KBURN2)",
                                check=greater(0.0)),
    "propulsion.gradient_pct": Option(float, 0.0, "thrust rise at burnout of 'gradient' (DELK)",
                                      check=between(-30.0, 30.0)),
    "wind.profile": Option(str, "none", "wind profile", choices=("none", "thesis99")),
    "wind.direction": Option(str, "head", "wind direction", choices=("head", "tail", "cross")),
    "wind.scale": Option(float, 1.0, "factor on the wind profile's speed", check=between(0, 5)),
    "sensors.noise": Option(str, "off", "IMU and navigation errors", choices=("off", "realistic")),
    "run.extra_s": Option(float, 0.0, "seconds flown past burnout", check=between(0.0, 60.0)),
    "fault.fsw_loss": Option(str, "hold", "when the flight software is lost: hold the last "
                             "command, center the nozzle, or abort the run",
                             choices=("hold", "center", "abort")),
    "fault.max_consecutive_late": Option(int, 20, "late commands in a row that count as losing "
                                         "the flight software", check=between(1, 100_000)),
    "fault.kill_fsw_at_s": Option(float, 0.0, "fault drill: SIGKILL the flight software rtsim "
                                  "started at this sim time (0: never)", check=at_least(0.0)),
    "fault.stop_fsw_at_s": Option(float, 0.0, "fault drill: SIGSTOP it (a hang) at this sim "
                                  "time (0: never)", check=at_least(0.0)),
    "run.lockstep_timeout_s": Option(float, 0.5, "lockstep: longest wait for one command, s",
                                     check=between(0.001, 60.0)),
    "run.stop_s": Option(float, 0.0, "stop the flight here (0: at burnout + run.extra_s)",
                         check=between(0.0, 600.0)),
}

SCHEMA: dict[str, Option] = {**PLANT_SCHEMA, **FSW_SCHEMA}

BUILTIN_PACKAGE = "rt_sim.scenarios"


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: every key of SCHEMA with its value."""

    name: str
    values: dict[str, Any] = field(repr=False)
    source: str = "built-in"

    def __getitem__(self, key: str) -> Any:
        return self.values[key]

    def to_toml(self) -> str:
        return to_toml(self.values)

    def fsw_options(self) -> dict[str, Any]:
        return {k: v for k, v in self.values.items() if k.startswith("fsw.")}

    def with_overrides(self, overrides: dict[str, Any]) -> "Scenario":
        merged = dict(self.values)
        merged.update(overrides)
        return Scenario(self.name, validate(SCHEMA, merged), self.source)


def builtin_names() -> list[str]:
    files = resources.files(BUILTIN_PACKAGE).iterdir()
    return sorted(p.name.removesuffix(".toml") for p in files if p.name.endswith(".toml"))


def _read_text(ref: str) -> tuple[str, str]:
    """(text, source) of a built-in name or a path; one-line errors for the rest."""
    if ref.endswith(".toml") or "/" in ref or Path(ref).exists():
        path = Path(ref)
        if not path.exists():
            raise OptionError(f"scenario file {ref}: not found")
        try:
            return path.read_text(encoding="utf-8"), str(path)
        except (OSError, UnicodeDecodeError) as exc:
            raise OptionError(f"scenario file {ref}: cannot read ({exc.__class__.__name__})")
    names = builtin_names()
    if ref not in names:
        raise OptionError(f"scenario {ref!r}: unknown; built-ins are {', '.join(names)}")
    return resources.files(BUILTIN_PACKAGE).joinpath(f"{ref}.toml").read_text("utf-8"), "built-in"


def load_scenario(ref: str, overrides: list[str] | dict[str, Any] | None = None) -> Scenario:
    """Load, overlay ``--set`` overrides, and validate; raises OptionError with one line."""
    text, source = _read_text(ref)
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise OptionError(f"scenario {ref}: malformed TOML ({exc})") from None
    values = flatten(table)
    values.setdefault("name", Path(ref).stem if source != "built-in" else ref)
    if isinstance(overrides, dict):
        values.update(overrides)
    else:
        for item in overrides or []:
            key, value = parse_assignment(item)
            values[key] = value
    checked = validate(SCHEMA, values)
    return Scenario(checked["name"], checked, source)
