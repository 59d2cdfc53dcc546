"""The mission data load: what the flight software is told of this vehicle and this day.

A launch program does not fly its vehicle as an unknown. Before flight the assembled vehicle
is weighed, the motor's lot has a measured Isp, the grain temperature is measured and the
ballisticians predict the burn rate (or the whole thrust trace) from it, and a balloon
sounding measures the day's winds (NASA/TP-2010-216447 calls these the uncertainties "known
for each vehicle" and "known on flight day"). The data load hands these to the flight
software as one typed file before launch (``python -m flight_sw --mission PATH``; docs/
MISSION.md gives the format, beside links/PROTOCOL.md). Without one, the flight software knows
the nominal vehicle, as the thesis's does (Sec. 4.2.2).

What the data load changes in flight:

* the motor the flight software flies (vehicle_model.set_motor): its (t, F, m) table, which
  the thrust-mass estimator starts from (liftoff mass), the drag filter models thrust against
  (F_nom(M), Eq. 3.17-3.18 and A.8) and the predictor flies to burnout (Eq. 3.13-3.18), and
  its vacuum Isp (mass flow, Eq. 4.9 and 3.16). Built from the nominal table at the predicted
  burn rate (thrust times it, times over it: Eq. A.6-A.7), the lot's Isp and the weighed
  masses; or from the lot's predicted trace;
* the sounding the predictor flies and the thrust-mass estimator's drag takes its air speed
  from (flight_sw/wind_dol.py), in place of a named built-in one; with its optional
  pressure column, the ambient pressure on the nozzle's exit wherever the flight software
  uses one, in place of its stored models (wind_dol.pressure_at).

Every field is checked when the file is read; a bad one is refused with one line naming the
file, line and field (``MissionError``).
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flight_sw import state as S
from flight_sw import vehicle_model as vm
from flight_sw.options import OptionError, flatten, key_line, read_user_text

FORMAT = "rtsim-mission 1"
MISSION_ENV = "RTSIM_MISSION_FILE"    # how rtsim hands the file's path to a flight software
NOMINAL_BURNOUT_WEIGHT_LB = vm.MF_SLUG * vm.G_FPS2
NOMINAL_PROPELLANT_WEIGHT_LB = (vm.M0_SLUG - vm.MF_SLUG) * vm.G_FPS2
TRACE_MISMATCH_MAX = 0.03     # a trace's impulse / (Isp g) this far off the weighed propellant


class MissionError(OptionError):
    """A data load that cannot be flown: one line naming the file, line and field."""


@dataclass(frozen=True)
class Field:
    """One scalar field of the file: its table, type, range and unit."""

    key: str
    default: float
    lo: float
    hi: float
    unit: str
    doc: str
    required: bool = True


SCALARS = (
    Field("vehicle.burnout_weight_lb", NOMINAL_BURNOUT_WEIGHT_LB, 5_000.0, 25_000.0, "lb",
          "weighed burnout weight: case, nozzle, payload and the propellant residual"),
    Field("vehicle.propellant_weight_lb", NOMINAL_PROPELLANT_WEIGHT_LB, 5_000.0, 25_000.0,
          "lb", "weighed propellant load (the cast grain)"),
    Field("motor.isp_s", vm.ISP_S, 200.0, 350.0, "s", "the lot's measured vacuum Isp"),
    Field("motor.burn_rate_scale", 1.0, 0.8, 1.2, "",
          "predicted burn rate against the nominal motor's at the measured grain temperature "
          "(thrust times it, burn time over it: Eq. A.6-A.7); not with motor.trace",
          required=False),
    Field("motor.hump_sigma_pct", 0.0, 0.0, 10.0, "%",
          "1 sigma of the motor's mid-web hump, thrust times 1 + H sin(pi x), about the "
          "trace: the drag filter then estimates H (0: not modelled)", required=False),
    Field("motor.residual_sigma_pct", 0.0, 0.0, 10.0, "%",
          "1 sigma of the trace's residual no mode explains, a Gauss-Markov process in time: "
          "the drag filter then estimates it (0: not modelled)", required=False),
    Field("motor.residual_tau_s", 4.0, 0.5, 60.0, "s",
          "that residual's correlation time", required=False),
    Field("relief.design_shear_per_kft", 0.0, 0.0, 200.0, "ft/s per kft",
          "without a sounding: the load relief leaves the alpha command room for a shear not "
          "yet seen, this large, and the steering flies its relieved settings (0: none)",
          required=False),
)
ARRAYS = {
    "motor.trace": (("t_s", "s"), ("thrust_lbf", "lbf")),
    "sounding": (("alt_ft", "ft"), ("speed_fps", "ft/s"), ("toward_deg", "deg")),
}
# a table's columns that may be left out (a sounding of winds alone carries no pressure)
OPTIONAL_COLUMNS = {"sounding": (("pressure_psf", "psf"),)}
PRESSURE_MAX_PSF = 2_500.0    # above any sea-level pressure (2,116 psf standard)
TOP = {"format", "name"}


@dataclass(frozen=True)
class Mission:
    """A parsed, checked data load (the nominal vehicle by default)."""

    burnout_weight_lb: float = NOMINAL_BURNOUT_WEIGHT_LB
    propellant_weight_lb: float = NOMINAL_PROPELLANT_WEIGHT_LB
    isp_s: float = vm.ISP_S
    burn_rate_scale: float = 1.0
    hump_sigma_pct: float = 0.0            # the motor's reproducibility, for the drag filter
    residual_sigma_pct: float = 0.0
    residual_tau_s: float = 4.0
    design_shear_per_kft: float = 0.0      # the load relief's shear without a sounding
    trace_t_s: tuple = ()                  # the lot's predicted vacuum thrust trace
    trace_thrust_lbf: tuple = ()
    sounding_alt_ft: tuple = ()            # the day's sounding: where the wind blows toward,
    sounding_speed_fps: tuple = ()         # in degrees from downrange toward crossrange
    sounding_toward_deg: tuple = ()        # (0 tail wind, 180 head wind, 90 cross)
    sounding_pressure_psf: tuple = ()      # its pressure at each level (optional)
    name: str = ""
    source: str = field(default="", compare=False)

    # ---- what the flight software flies ------------------------------------------------
    def motor(self) -> tuple[np.ndarray, float, float]:
        """(table (t s, F lbf, m slug), vacuum Isp s, level against the nominal motor)."""
        m_bo = self.burnout_weight_lb / vm.G_FPS2
        m_prop = self.propellant_weight_lb / vm.G_FPS2
        if self.trace_t_s:
            return self._trace_motor(m_bo, m_prop)
        nom = vm.NOMINAL_THRUST_TABLE
        k, r = self.burn_rate_scale, self.isp_s / vm.ISP_S
        p = m_prop / (vm.M0_SLUG - vm.MF_SLUG)
        if k == 1.0 and r == 1.0 and p == 1.0 and m_bo == vm.MF_SLUG:
            return nom, vm.ISP_S, 1.0
        # burn rate k: thrust x k, times / k (Eq. A.6-A.7); p more propellant burns in the
        # same time (mass flow x p) and r more Isp gives r more thrust from it
        tab = np.empty_like(nom)
        tab[:, 0] = nom[:, 0] / k
        tab[:, 1] = nom[:, 1] * k * r * p
        tab[:, 2] = m_bo + p * (nom[:, 2] - vm.MF_SLUG)
        return tab, self.isp_s, k * r * p

    def _trace_motor(self, m_bo: float, m_prop: float) -> tuple[np.ndarray, float, float]:
        t = np.array(self.trace_t_s, dtype=float)
        f = np.array(self.trace_thrust_lbf, dtype=float)
        if len(t) > S.MOTOR_ROWS:            # a static fire's trace: resampled, thrust linear
            t_new = np.linspace(t[0], t[-1], S.MOTOR_ROWS)
            f = np.interp(t_new, t, f)
            t = t_new
        impulse = float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(t)))
        f = f * (m_prop * self.isp_s * vm.G_FPS2 / impulse)   # the weighed propellant burns
        tab = np.empty((len(t), 3))
        tab[:, 0], tab[:, 1] = t, f
        tab[0, 2] = m_bo + m_prop
        for i in range(1, len(t)):                                           # Eq. A.5
            tab[i, 2] = tab[i - 1, 2] - (f[i] + f[i - 1]) * (t[i] - t[i - 1]) / (
                2.0 * self.isp_s * vm.G_FPS2)
        tab[-1, 2] = m_bo
        nom_mean = (vm.M0_SLUG - vm.MF_SLUG) * vm.ISP_S * vm.G_FPS2 / vm.NOMINAL_THRUST_TABLE[-1, 0]
        level = m_prop * self.isp_s * vm.G_FPS2 / t[-1] / nom_mean
        return tab, self.isp_s, level

    def drag_prior(self) -> dict[str, float]:
        """The motor's reproducibility as the drag filter's prior on its hump and residual
        states (drag_estimator.init_drag_state; 0: not modelled)."""
        return {"sigma_kh": 0.01 * self.hump_sigma_pct,
                "sigma_shape": 0.01 * self.residual_sigma_pct,
                "tau_shape_s": self.residual_tau_s}

    def has_sounding(self) -> bool:
        return bool(self.sounding_alt_ft)

    def sounding_table(self) -> np.ndarray:
        """The sounding as (alt ft, w_x, w_y) rows, as wind_dol.sounding_table gives them,
        with a fourth column, its pressure in psf, when it carries one
        (wind_dol.pressure_at)."""
        a = np.radians(np.array(self.sounding_toward_deg, dtype=float))
        v = np.array(self.sounding_speed_fps, dtype=float)
        cols = [np.array(self.sounding_alt_ft, dtype=float), v * np.cos(a), v * np.sin(a)]
        if self.sounding_pressure_psf:
            cols.append(np.array(self.sounding_pressure_psf, dtype=float))
        return np.ascontiguousarray(np.column_stack(cols))

    # ---- the file ------------------------------------------------------------------------
    def to_toml(self) -> str:
        """The data load as its file (docs/MISSION.md); ``read_mission`` reads it back equal."""
        out = [f'format = "{FORMAT}"']
        if self.name:
            out.append(f"name = {_str(self.name)}")
        out += ["", "[vehicle]", f"burnout_weight_lb = {self.burnout_weight_lb!r}",
                f"propellant_weight_lb = {self.propellant_weight_lb!r}", "", "[motor]",
                f"isp_s = {self.isp_s!r}", f"hump_sigma_pct = {self.hump_sigma_pct!r}",
                f"residual_sigma_pct = {self.residual_sigma_pct!r}",
                f"residual_tau_s = {self.residual_tau_s!r}"]
        if not self.trace_t_s:
            out.append(f"burn_rate_scale = {self.burn_rate_scale!r}")
        else:
            out += ["", "[motor.trace]", f"t_s = {_array(self.trace_t_s)}",
                    f"thrust_lbf = {_array(self.trace_thrust_lbf)}"]
        if self.design_shear_per_kft:
            out += ["", "[relief]", f"design_shear_per_kft = {self.design_shear_per_kft!r}"]
        if self.has_sounding():
            out += ["", "[sounding]", f"alt_ft = {_array(self.sounding_alt_ft)}",
                    f"speed_fps = {_array(self.sounding_speed_fps)}",
                    f"toward_deg = {_array(self.sounding_toward_deg)}"]
            if self.sounding_pressure_psf:
                out.append(f"pressure_psf = {_array(self.sounding_pressure_psf)}")
        return "\n".join(out) + "\n"


def _str(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _array(values) -> str:
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"


# ---- reading and checking ------------------------------------------------------------------
def read_mission(path: str | Path) -> Mission:
    """The data load in ``path``; raises MissionError (one line: file, line, field)."""
    text = read_user_text(path, "mission data load", MissionError)
    return parse_mission(text, str(Path(path)))


def parse_mission(text: str, source: str = "<mission>") -> Mission:
    """A data load from its TOML text; ``source`` names it in errors."""
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise MissionError(f"{source}: malformed TOML ({exc})") from None

    def fail(key: str, why: str) -> MissionError:
        line = key_line(text, key) or key_line(text, key.rsplit(".", 1)[0]) or _table_line(
            text, key)
        where = f"{source}:{line}" if line else source
        return MissionError(f"{where}: {key}: {why}")

    flat = flatten(table)
    known = {f.key for f in SCALARS} | TOP | {f"{t}.{c}" for t, cols in _all_columns()
                                              for c, _u in cols}
    for key in flat:
        if key not in known:
            raise fail(key, "unknown field (docs/MISSION.md lists the fields)")
    if flat.get("format") != FORMAT:
        raise fail("format", f'must be "{FORMAT}" (got {flat.get("format")!r})')
    if "name" in flat and not isinstance(flat["name"], str):
        raise fail("name", "must be a string")
    values: dict[str, Any] = {}
    for f in SCALARS:
        if f.key not in flat and not f.required:
            values[f.key] = f.default
            continue
        if f.key not in flat:
            raise fail(f.key, f"missing ({f.doc}, {f.unit or 'a factor'})")
        v = flat[f.key]
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise fail(f.key, f"must be a number, not {type(v).__name__} {v!r}")
        v = float(v)
        if not (math.isfinite(v) and f.lo <= v <= f.hi):
            raise fail(f.key, f"{v:g} {f.unit} is out of range [{f.lo:g}, {f.hi:g}]".replace(
                "  ", " "))
        values[f.key] = v
    arrays = {}
    for tab, cols in ARRAYS.items():
        present = [c for c, _u in cols if f"{tab}.{c}" in flat]
        optional = [(c, u) for c, u in OPTIONAL_COLUMNS.get(tab, ()) if f"{tab}.{c}" in flat]
        if not present and not optional:
            continue
        if len(present) != len(cols):
            missing = next(c for c, _u in cols if c not in present)
            raise fail(f"{tab}.{missing}", f"missing (the [{tab}] table has "
                       f"{', '.join(c for c, _u in cols)})")
        arr = {}
        for c, unit in cols + tuple(optional):
            key = f"{tab}.{c}"
            v = flat[key]
            if not isinstance(v, list) or not all(
                    isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
                raise fail(key, f"must be a list of numbers ({unit})")
            if not all(math.isfinite(x) for x in v):
                raise fail(key, "holds a value that is not finite")
            arr[c] = tuple(float(x) for x in v)
        n0 = len(arr[cols[0][0]])
        short = next((c for c in arr if len(arr[c]) != n0), None)
        if short is not None:
            raise fail(f"{tab}.{short}", f"{len(arr[short])} rows; {tab}.{cols[0][0]} has {n0} "
                       "(its columns differ in length)")
        arrays[tab] = arr
    if "motor.trace" in arrays:
        _check_trace(arrays["motor.trace"], values, flat, fail)
    if "sounding" in arrays:
        _check_sounding(arrays["sounding"], fail)
    tr = arrays.get("motor.trace", {})
    snd = arrays.get("sounding", {})
    return Mission(burnout_weight_lb=values["vehicle.burnout_weight_lb"],
                   propellant_weight_lb=values["vehicle.propellant_weight_lb"],
                   isp_s=values["motor.isp_s"], burn_rate_scale=values["motor.burn_rate_scale"],
                   hump_sigma_pct=values["motor.hump_sigma_pct"],
                   residual_sigma_pct=values["motor.residual_sigma_pct"],
                   residual_tau_s=values["motor.residual_tau_s"],
                   design_shear_per_kft=values["relief.design_shear_per_kft"],
                   trace_t_s=tr.get("t_s", ()), trace_thrust_lbf=tr.get("thrust_lbf", ()),
                   sounding_alt_ft=snd.get("alt_ft", ()),
                   sounding_speed_fps=snd.get("speed_fps", ()),
                   sounding_toward_deg=snd.get("toward_deg", ()),
                   sounding_pressure_psf=snd.get("pressure_psf", ()),
                   name=flat.get("name", ""), source=source)


def _check_trace(tr, values, flat, fail) -> None:
    t, f = np.array(tr["t_s"]), np.array(tr["thrust_lbf"])
    if len(t) < 3:
        raise fail("motor.trace.t_s", f"{len(t)} rows; a trace has at least 3")
    if t[0] != 0.0:
        raise fail("motor.trace.t_s", f"starts at {t[0]:g} s; a trace starts at ignition, 0 s")
    _check_increasing(t, "motor.trace.t_s", "s", "after", "times", fail)
    neg = np.nonzero(f < 0.0)[0]
    if neg.size:
        raise fail("motor.trace.thrust_lbf", f"row {int(neg[0]) + 1}: {f[neg[0]]:g} lbf is "
                   "negative")
    if values["motor.burn_rate_scale"] != 1.0 and "motor.burn_rate_scale" in flat:
        raise fail("motor.burn_rate_scale", "must be 1 with a [motor.trace] (the trace is the "
                   "prediction at the grain temperature)")
    impulse = float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(t)))
    implied_lb = impulse / values["motor.isp_s"]
    weighed = values["vehicle.propellant_weight_lb"]
    if not abs(implied_lb / weighed - 1.0) <= TRACE_MISMATCH_MAX:
        raise fail("motor.trace.thrust_lbf", f"the trace's impulse at motor.isp_s burns "
                   f"{implied_lb:,.0f} lb of propellant, the vehicle's load is {weighed:,.0f} "
                   f"lb (more than {TRACE_MISMATCH_MAX:.0%} apart)")


def _check_increasing(x, key: str, unit: str, word: str, what: str, fail,
                      falling: bool = False) -> None:
    """A column that must increase row by row (``falling``: decrease): the first row that
    does not, named."""
    step = np.diff(x)
    bad = np.nonzero(step >= 0.0 if falling else step <= 0.0)[0]
    if bad.size:
        i = int(bad[0]) + 1
        raise fail(key, f"row {i + 1}: {x[i]:g} {unit} is not {word} {x[i - 1]:g} {unit} "
                   f"({what} must {'fall' if falling else 'increase'})")


def _check_sounding(snd, fail) -> None:
    alt, v = np.array(snd["alt_ft"]), np.array(snd["speed_fps"])
    if len(alt) < 2:
        raise fail("sounding.alt_ft", f"{len(alt)} rows; a sounding has at least 2")
    _check_increasing(alt, "sounding.alt_ft", "ft", "above", "altitudes", fail)
    out = np.nonzero((v < 0.0) | (v > 1000.0))[0]
    if out.size:
        raise fail("sounding.speed_fps", f"row {int(out[0]) + 1}: {v[out[0]]:g} ft/s is out of "
                   "range [0, 1000]")
    if "pressure_psf" in snd:
        p = np.array(snd["pressure_psf"])
        out = np.nonzero((p <= 0.0) | (p > PRESSURE_MAX_PSF))[0]
        if out.size:
            raise fail("sounding.pressure_psf", f"row {int(out[0]) + 1}: {p[out[0]]:g} psf is out "
                       f"of range (0, {PRESSURE_MAX_PSF:g}]")
        _check_increasing(p, "sounding.pressure_psf", "psf", "below", "pressures",
                          fail, falling=True)


def _table_line(text: str, key: str) -> int | None:
    """The line of the ``[table]`` header the key's table is written under."""
    table = key.rsplit(".", 1)[0]
    for n, raw in enumerate(text.splitlines(), 1):
        if raw.split("#", 1)[0].strip() == f"[{table}]":
            return n
    return None


def _all_columns():
    """(table, its required and optional columns) of every array table."""
    return [(t, cols + OPTIONAL_COLUMNS.get(t, ())) for t, cols in ARRAYS.items()]


def mission_fields() -> list[tuple[str, str, str]]:
    """(field, unit, what it is) of every field, for the documentation and its test."""
    rows = [(f.key, f.unit, f.doc) for f in SCALARS]
    rows += [(f"{t}.{c}", u, "") for t, cols in _all_columns() for c, u in cols]
    return rows

