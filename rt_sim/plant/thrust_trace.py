"""Your motor's thrust trace as the truth profile (``propulsion.profile = "trace"``).

A CSV of time and vacuum thrust, a static fire reduced to vacuum or a ballistics prediction:

    # comments and blank lines are skipped
    t_s,thrust_vac_lbf
    0.0,0.0
    1.0,101020.26
    ...

The header names the columns with their units (s, lbf), so a trace in other units is refused
rather than flown. Rows: the first at ignition (t_s = 0), times strictly increasing, thrust
finite and >= 0, thrust linear in time between rows as in every profile (rt_sim/plant/thrust.py).
The masses follow by Eq. A.5 from the liftoff mass at the vehicle's Isp (280 s), as the
built-in profiles' do; so the trace's total impulse implies a propellant mass (impulse /
(Isp g)), equivalently an Isp for the vehicle's propellant (impulse / (g (m0 - mf))). A trace
whose implied propellant is more than PROPELLANT_TOL off the vehicle's is refused, naming the
row where it has burnt more than the vehicle holds (or the last row, when it ends with
propellant left). A trace written from the nominal profile gives the nominal table bit for
bit.

The plant looks thrust up by a linear scan of the rows; a trace of a few thousand rows costs
well under a millisecond a frame, and MAX_ROWS bounds it.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from flight_sw.options import read_user_text
# Eq. A.5 and the table's form are thrust.py's (one definition of each)
from rt_sim.plant.thrust import (G_FPS2, ISP_S, M0_SLUG, MF_SLUG, _masses_from_thrust, _table,
                                 impulse_lbf_s)

HEADER = ("t_s", "thrust_vac_lbf")
PROPELLANT_TOL = 0.02          # the implied propellant may be this far (2 %) off the vehicle's
MAX_ROWS = 100_000


class TraceError(ValueError):
    """A trace that cannot be flown: ``str()`` names the file and row (exit 2)."""


def read_trace(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """(times s, vacuum thrusts lbf) of a trace file, every row checked (module docstring)."""
    if not str(path):
        raise TraceError('propulsion.trace_file: needed with propulsion.profile = "trace" '
                         "(a CSV of t_s, thrust_vac_lbf)")
    text = read_user_text(path, "propulsion.trace_file", TraceError)
    path = Path(path)
    header_seen = False
    t: list[float] = []
    f: list[float] = []
    for n, raw in enumerate(text.splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        cells = [c.strip() for c in line.split(",")]
        where = f"{path}:{n}"
        if not header_seen:
            if tuple(c.strip('"') for c in cells) != HEADER:
                raise TraceError(f"{where}: the header must be {','.join(HEADER)} (time in s, "
                                 f"vacuum thrust in lbf), got {line!r}")
            header_seen = True
            continue
        if len(cells) != 2:
            raise TraceError(f"{where}: expected two numbers ({', '.join(HEADER)}), got {line!r}")
        try:
            ti, fi = float(cells[0]), float(cells[1])
        except ValueError:
            raise TraceError(f"{where}: expected two numbers ({', '.join(HEADER)}), "
                             f"got {line!r}") from None
        if not (math.isfinite(ti) and math.isfinite(fi)):
            raise TraceError(f"{where}: not finite: {line!r}")
        if not t and ti != 0.0:
            raise TraceError(f"{where}: the trace starts at ignition, t_s = 0, not {ti:g} s")
        if t and ti <= t[-1]:
            raise TraceError(f"{where}: time {ti:g} s is not after the previous row's "
                             f"{t[-1]:g} s (times must increase)")
        if fi < 0.0:
            raise TraceError(f"{where}: thrust {fi:g} lbf is negative")
        t.append(ti)
        f.append(fi)
        if len(t) > MAX_ROWS:
            raise TraceError(f"{where}: more than {MAX_ROWS:,} rows (resample the trace)")
    if not header_seen:
        raise TraceError(f"propulsion.trace_file {path}: empty (expected the header "
                         f"{','.join(HEADER)} and rows)")
    if len(t) < 2:
        raise TraceError(f"propulsion.trace_file {path}: {len(t)} row(s); a trace needs two "
                         "or more")
    return np.array(t), np.array(f)


def trace_profile(path: str | Path) -> np.ndarray:
    """The profile table (t_s, F_vac_lbf, mass_slug) of a trace file: masses by Eq. A.5 from
    the liftoff mass at the vehicle's Isp, as every built-in profile's; refused (TraceError)
    when its propellant is more than PROPELLANT_TOL off the vehicle's (M0 - MF)."""
    t, f = read_trace(path)
    m = _masses_from_thrust(t, f)
    check_propellant(path, t, f, m)
    return _table(t, f, m)


def check_propellant(path, t, f, m) -> None:
    """The trace's implied propellant against the vehicle's (module docstring)."""
    load = M0_SLUG - MF_SLUG
    burnt = M0_SLUG - m[-1]
    if abs(burnt / load - 1.0) <= PROPELLANT_TOL:
        return
    impulse = impulse_lbf_s(_table(t, f, m))
    isp_implied = impulse / (G_FPS2 * load)
    if burnt > load:
        over = int(np.argmax(M0_SLUG - m > load * (1.0 + PROPELLANT_TOL)))
        what = f"by t = {t[over]:g} s it has burnt more than the vehicle holds, margin included"
    else:
        over = len(t) - 1
        what = "it ends with propellant left"
    row = _file_row(path, over)
    raise TraceError(f"{path}:{row}: the trace's impulse, {impulse:,.0f} lbf s, implies "
                     f"{burnt:.1f} slug of propellant at Isp {ISP_S:g} s (or Isp "
                     f"{isp_implied:.1f} s for the vehicle's {load:.1f} slug), more than "
                     f"{PROPELLANT_TOL:.0%} off the vehicle's: {what}")


def _file_row(path, k: int) -> int:
    """The file line of data row ``k`` (0-based), comments, blanks and the header counted."""
    seen = -1
    for n, raw in enumerate(Path(path).read_text(encoding="utf-8").splitlines(), 1):
        if raw.split("#", 1)[0].strip():
            if seen == k:
                return n
            seen += 1
    return n


def write_trace(path: str | Path, table: np.ndarray, comment: str = "") -> Path:
    """A profile table's (t_s, F_vac_lbf) as a trace file, every float written to round-trip
    (``repr``): read back it gives the same table."""
    lines = [f"# {ln}" for ln in comment.splitlines()] + [",".join(HEADER)]
    lines += [f"{float(t)!r},{float(f)!r}" for t, f in table[:, :2]]
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")
    return Path(path)
