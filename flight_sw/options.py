"""Typed, range-checked options keyed by dotted names, shared by scenario files and ``--set``.

The flight software owns its option schema (``fsw.*``, flight_sw/config.py); the simulator's
scenario schema (rt_sim/scenario.py) is built from the same ``Option`` type, so both sides
refuse bad input with the same one-line messages: ``propulsion.kburn2: must be > 0, got -1``.

An option that only means something under another option's value says so beside its
declaration, ``applies_when=("propulsion.profile", ("scaled",))``; ``check_applicable``
refuses such a key that was set explicitly while the condition is false:
``propulsion.kburn2: has no effect unless propulsion.profile = "scaled" (it is "nominal")``.

Each ``Option`` is also the key's documentation: its type, default, allowed values (``choices``,
or the ``Range`` that checks it, which says itself), ``unit``, one-line meaning (``doc``) and
condition are what ``rtsim keys`` lists, so the listing cannot drift from what is checked.
"""
from __future__ import annotations

import difflib
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any


class OptionError(ValueError):
    """A bad option value or key; ``str()`` is the one line to show the user."""


@dataclass(frozen=True)
class Range:
    """The numeric range an option's value must lie in: ``lo`` and ``hi`` (None: unbounded
    above), both ends excluded when ``exclusive``. Called with a value, it returns the error
    text or None; ``text`` is the range as ``rtsim keys`` shows it."""

    lo: float
    hi: float | None = None
    exclusive: bool = False

    def __call__(self, v: Any) -> str | None:
        lo, hi = self.lo, self.hi
        if hi is None:
            if self.exclusive:
                return None if v > lo else f"must be > {lo:g}"
            return None if v >= lo else f"must be >= {lo:g}"
        if self.exclusive:
            return None if lo < v < hi else f"must be between {lo:g} and {hi:g} (exclusive)"
        return None if lo <= v <= hi else f"must be between {lo:g} and {hi:g}"

    @property
    def text(self) -> str:
        """``> 0``, ``>= 0``, ``[1, 1000]`` (ends included) or ``(0, 180)`` (excluded)."""
        if self.hi is None:
            return f"{'>' if self.exclusive else '>='} {self.lo:g}"
        left, right = ("(", ")") if self.exclusive else ("[", "]")
        return f"{left}{self.lo:g}, {self.hi:g}{right}"


@dataclass(frozen=True)
class Option:
    kind: type                                  # bool, int, float or str
    default: Any
    doc: str                                    # one line: what the key means
    choices: tuple | None = None
    check: Range | None = None                  # the range a number must lie in
    # (other key, its values under which this option has an effect); None: always has one
    applies_when: tuple[str, tuple] | None = None
    unit: str = ""                              # of the value: "s", "deg", "psf"; "" none

    @property
    def type_name(self) -> str:
        return self.kind.__name__

    @property
    def allowed(self) -> str:
        """The values this option accepts, as ``rtsim keys`` shows them."""
        if self.choices is not None:
            return "|".join(str(c) for c in self.choices)
        if self.check is not None:
            return self.check.text
        return {bool: "true|false", str: "text"}.get(self.kind, "any")

    def coerce(self, key: str, value: Any) -> Any:
        if self.kind is bool:
            if not isinstance(value, bool):
                raise OptionError(f"{key}: must be true or false, got {value!r}")
            return value
        if self.kind is int:
            if isinstance(value, bool) or not isinstance(value, int):
                raise OptionError(f"{key}: must be an integer, got {value!r}")
        elif self.kind is float:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise OptionError(f"{key}: must be a number, got {value!r}")
            value = float(value)
            if not math.isfinite(value):
                raise OptionError(f"{key}: must be finite, got {value!r}")
        elif self.kind is str:
            if not isinstance(value, str):
                raise OptionError(f"{key}: must be a string, got {value!r}")
        if self.choices is not None and value not in self.choices:
            raise OptionError(f"{key}: must be one of {', '.join(map(str, self.choices))}, "
                              f"got {value!r}")
        if self.check is not None:
            msg = self.check(value)
            if msg:
                raise OptionError(f"{key}: {msg}, got {value!r}")
        return value


def greater(lo: float) -> Range:
    return Range(lo, exclusive=True)


def at_least(lo: float) -> Range:
    return Range(lo)


def between(lo: float, hi: float, open_ends: bool = False) -> Range:
    return Range(lo, hi, exclusive=open_ends)


def closest(word: str, candidates, cutoff: float = 0.75) -> str | None:
    """The candidate nearest to a misspelled ``word``, or None when none is near."""
    near = difflib.get_close_matches(word, list(candidates), n=1, cutoff=cutoff)
    return near[0] if near else None


def parse_assignment(text: str) -> tuple[str, Any]:
    """Parse one ``--set key=value``; the value is a TOML literal, or a bare word as a string."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key or not raw.strip():
        raise OptionError(f"--set {text!r}: expected KEY=VALUE, e.g. launch.angle_deg=118")
    raw = raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key, value


def format_assignment(key: str, value: Any) -> str:
    """The ``--set`` text that ``parse_assignment`` turns back into (key, value)."""
    return f"{key}={_lit(value)}"


def validate(schema: dict[str, Option], values: dict[str, Any]) -> dict[str, Any]:
    """Defaults overlaid with ``values`` (flat dotted keys), every key known and checked."""
    out = {k: opt.default for k, opt in schema.items()}
    for key, value in values.items():
        opt = schema.get(key)
        if opt is None:
            near = closest(key, schema)
            raise OptionError(f"{key}: unknown key" + (f"; did you mean {near}?" if near else ""))
        out[key] = opt.coerce(key, value)
    return out


def applies(schema: dict[str, Option], values: dict[str, Any], key: str) -> bool:
    """Does ``key`` have an effect under the resolved ``values``?"""
    cond = schema[key].applies_when
    return cond is None or values[cond[0]] in cond[1]


def condition_text(opt: Option) -> str:
    """``propulsion.profile = "scaled"`` (or ``is "a" or "b"``): when ``opt`` applies."""
    other, allowed = opt.applies_when
    if len(allowed) == 1:
        return f"{other} = {_lit(allowed[0])}"
    return f"{other} is {' or '.join(_lit(v) for v in allowed)}"


def inapplicable_reason(schema: dict[str, Option], values: dict[str, Any], key: str) -> str:
    """Why ``key`` has no effect under ``values`` (it must not apply)."""
    opt = schema[key]
    return f"has no effect unless {condition_text(opt)} (it is {_lit(values[opt.applies_when[0]])})"


def check_applicable(schema: dict[str, Option], values: dict[str, Any], explicit) -> None:
    """Refuse (OptionError, one line) the first key of ``explicit`` (the keys the user set,
    whatever their value) that has no effect under the resolved ``values``."""
    wanted = set(explicit)
    for key in schema:                      # schema order: the same key first every time
        if key in wanted and not applies(schema, values, key):
            raise OptionError(f"{key}: {inapplicable_reason(schema, values, key)}")


def check_conditions(schema: dict[str, Option]) -> None:
    """Every ``applies_when`` names another key of ``schema`` and values it accepts (a
    programming error otherwise: raised at import)."""
    for key, opt in schema.items():
        if opt.applies_when is None:
            continue
        other, allowed = opt.applies_when
        if other not in schema or other == key or not allowed:
            raise AssertionError(f"{key}: applies_when names {other!r}, not another key")
        for v in allowed:
            schema[other].coerce(other, v)


def flatten(table: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested TOML tables to dotted keys."""
    flat: dict[str, Any] = {}
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            flat.update(flatten(v, key + "."))
        else:
            flat[key] = v
    return flat


def to_toml(values: dict[str, Any], inactive: dict[str, str] | None = None) -> str:
    """Dotted keys back to TOML text (tables by first component), for recordings. Keys of
    ``inactive`` (key -> why) are written commented out with the reason, so the text flies
    again as it is."""
    inactive = inactive or {}

    def line(key: str, name: str, v: Any) -> str:
        if key in inactive:
            return f"# {name} = {_lit(v)}    # {inactive[key]}"
        return f"{name} = {_lit(v)}"
    top = {k: v for k, v in values.items() if "." not in k}
    groups: dict[str, dict[str, Any]] = {}
    for k, v in values.items():
        if "." in k:
            head, tail = k.split(".", 1)
            groups.setdefault(head, {})[tail] = v
    lines = [line(k, k, v) for k, v in sorted(top.items())]
    for head in sorted(groups):
        lines.append(f"\n[{head}]")
        lines += [line(f"{head}.{k}", k, v) for k, v in sorted(groups[head].items())]
    return "\n".join(lines) + "\n"


def toml_literal(v: Any) -> str:
    """``v`` as a TOML literal: ``"scaled"``, ``true``, ``1.1``."""
    return _lit(v)


def _lit(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    return repr(v)


def key_line(text: str, key: str) -> int | None:
    """The line (1-based) of a TOML text that sets the dotted ``key``: ``leaf = ...`` under
    its ``[section]``, or the dotted key written out; None if not found."""
    section = ""
    for n, raw in enumerate(text.splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if line.startswith("[") and line.endswith("]"):
            section = line.strip("[]").strip()
            continue
        name = line.split("=", 1)[0].strip().strip('"') if "=" in line else None
        if name and (f"{section}.{name}" if section else name) == key:
            return n
    return None


def read_user_text(path, what: str, error: type[Exception] = OptionError) -> str:
    """The text of a user's file (UTF-8), or ``error`` with one line naming it as given:
    ``{what} {path}: not found`` or ``{what} {path}: cannot read (why)``."""
    try:
        return Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise error(f"{what} {path}: not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"{what} {path}: cannot read ({exc.__class__.__name__})") from None
