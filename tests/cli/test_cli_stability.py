"""``rtsim stability`` (issue 13): the control-loop margins at the design points through the
CLI, with the units of every column."""
import re

from flight_sw.stability import (COLUMNS, DESIGN_TIMES_S, DF_AMPLITUDES_DEG, LIMITED_COLUMNS,
                                 LIMITED_TITLE)
from rt_sim.cli.main import main


def _check_header(names: str, units: str, columns) -> None:
    end = 0
    for name, unit in columns:                 # each unit right under its column's name
        end = names.index(name, end) + len(name)
        assert units[end - len(unit):end] == unit, (name, unit)


def _cells(row: str) -> list[float]:
    return [float(c) for c in row.split() if c != "|"]


def test_rtsim_stability_prints_the_margins_with_units(capsys):
    assert main(["stability"]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    linear, limited = out.rstrip("\n").split("\n\n")
    names, units, *rows = linear.split("\n")
    assert [u for u in units.split() if u != "|"] == ["s", "dB", "dB", "deg", "rad/s", "dB",
                                                       "dB", "deg"]
    _check_header(names, units, COLUMNS)
    assert [float(r.split()[0]) for r in rows] == list(DESIGN_TIMES_S)
    for r in rows:                             # 6 dB designed, 30 deg objective (Sec. 6.1-6.4)
        t, kc, gm_lo, gm_hi, pm, w_gc, gm_lo_s, gm_hi_s, pm_s = _cells(r)
        assert kc > 0 and min(gm_lo, gm_hi, gm_lo_s, gm_hi_s) >= 6.0 and min(pm, pm_s) >= 30

    # with the actuator's limits: a row per design point and amplitude, then the largest
    # amplitude meeting the objectives at each point
    title, names, units, *rows, last, closest = limited.split("\n")
    assert title == LIMITED_TITLE
    _check_header(names, units, LIMITED_COLUMNS)
    assert [tuple(_cells(r)[:2]) for r in rows] == [(t, a) for t in DESIGN_TIMES_S
                                                     for a in DF_AMPLITUDES_DEG]
    assert last.startswith("6 dB and 30 deg hold up to a command amplitude of ")
    largest = {float(t): float(a) for a, t in re.findall(r"([\d.]+) deg at ([\d.]+) s", last)}
    assert list(largest) == list(DESIGN_TIMES_S)
    least_pm = min(min(_cells(r)[4], _cells(r)[8]) for r in rows)
    for r in rows:
        t, a, gm_lo, gm_hi, pm, w_gc, gm_lo_s, gm_hi_s, pm_s = _cells(r)
        ok = min(gm_lo, gm_hi, gm_lo_s, gm_hi_s) >= 6.0 and min(pm, pm_s) >= 30.0
        assert ok == (a <= 6.0 and a <= largest[t]), r    # beyond the stop: saturated
    # the row of the least phase margin, named with its amplitude and frequency
    m = re.fullmatch(r"closest to a limit cycle: PM ([\d.]+) deg, GM hi ([\d.]+) dB at "
                     r"A = ([\d.]+) deg, ([\d.]+) rad/s \(t = ([\d.]+) s(, with steering)?\)",
                     closest)
    assert m, closest
    assert float(m[1]) == least_pm
