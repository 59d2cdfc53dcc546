"""``rtsim stability`` (issue 13): the control-loop margins at the design points through the
CLI, with the units of every column."""
from flight_sw.stability import COLUMNS, DESIGN_TIMES_S
from rt_sim.cli.main import main


def test_rtsim_stability_prints_the_margins_with_units(capsys):
    assert main(["stability"]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    names, units, *rows = out.rstrip("\n").split("\n")
    assert [u for u in units.split() if u != "|"] == ["s", "dB", "dB", "deg", "rad/s", "dB",
                                                       "dB", "deg"]
    end = 0
    for name, unit in COLUMNS:                 # each unit right under its column's name
        end = names.index(name, end) + len(name)
        assert units[end - len(unit):end] == unit, (name, unit)
    assert [float(r.split()[0]) for r in rows] == list(DESIGN_TIMES_S)
    for r in rows:                             # 6 dB designed, 30 deg objective (Sec. 6.1-6.4)
        cells = [float(c) for c in r.split() if c != "|"]
        t, kc, gm_lo, gm_hi, pm, w_gc, gm_lo_s, gm_hi_s, pm_s = cells
        assert kc > 0 and min(gm_lo, gm_hi, gm_lo_s, gm_hi_s) >= 6.0 and min(pm, pm_s) >= 30
