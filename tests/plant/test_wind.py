"""Synthetic thesis99 wind profile and directions (thesis Sec. 2.4, Fig. 2-6 lost: our stand-in, docs/REFERENCE.md)."""

import numpy as np
import pytest

from rt_sim.plant.wind import (THESIS99_TABLE, _segment, make_wind_table, wind_direction_unit,
                               wind_speed_fps)

REFERENCE_BREAKPOINTS = (
    "0:15 2:30 5:50 10:90 15:130 20:170 25:210 27:235 28:235 29:242.5 29.5:257.5 30:265 "
    "30.5:257.5 31:242.5 32:235 33:235 35:225 40:195 45:160 50:125 55:90 60:65 65:50 70:45 "
    "80:50 90:60 100:70"
)


def _spec_points():
    return [tuple(float(v) for v in p.split(":")) for p in REFERENCE_BREAKPOINTS.split()]


def test_table_shape_and_order():
    assert THESIS99_TABLE.shape == (27, 2)
    assert THESIS99_TABLE.dtype == np.float64
    assert np.all(np.diff(THESIS99_TABLE[:, 0]) > 0.0)


def test_breakpoints_reproduced():
    table = make_wind_table("thesis99")
    for kft, fps in _spec_points():
        assert wind_speed_fps(table, kft * 1000.0) == pytest.approx(fps, abs=1e-12)


def test_gust_peak():
    table = make_wind_table("thesis99")
    alts = np.linspace(0.0, 110000.0, 22001)
    speeds = np.array([wind_speed_fps(table, h) for h in alts])
    assert speeds.max() == 265.0
    assert alts[speeds.argmax()] == 30000.0


def test_interpolation_midway():
    table = make_wind_table("thesis99")
    assert wind_speed_fps(table, 7500.0) == pytest.approx(70.0)  # between 5:50 and 10:90
    assert wind_speed_fps(table, 29250.0) == pytest.approx(250.0)  # between 29:242.5 and 29.5:257.5
    assert wind_speed_fps(table, 95000.0) == pytest.approx(65.0)


def test_ends():
    table = make_wind_table("thesis99")
    assert wind_speed_fps(table, 100000.0) == 70.0
    assert wind_speed_fps(table, 100000.001) == 0.0
    assert wind_speed_fps(table, 150000.0) == 0.0
    assert wind_speed_fps(table, -50.0) == 15.0


def test_no_wind():
    table = make_wind_table("none")
    for h in (-10.0, 0.0, 30000.0, 99999.0, 200000.0):
        assert wind_speed_fps(table, h) == 0.0


def test_directions():
    np.testing.assert_array_equal(wind_direction_unit("head"), [-1.0, 0.0, 0.0])
    np.testing.assert_array_equal(wind_direction_unit("tail"), [1.0, 0.0, 0.0])
    np.testing.assert_array_equal(wind_direction_unit("cross"), [0.0, 1.0, 0.0])
    with pytest.raises(ValueError):
        wind_direction_unit("up")
    with pytest.raises(ValueError):
        make_wind_table("gale")


def test_the_segment_lookup_finds_the_row_a_bisection_finds_on_any_table():
    """wind._segment guesses the row as if the table's rows were evenly spaced and walks to
    it: on even and uneven tables, at the rows' own altitudes, between them and at the ends,
    it returns numpy's searchsorted row (the first with altitude >= alt)."""
    rng = np.random.default_rng(5)
    tables = [make_wind_table("thesis99"),
              np.column_stack([np.arange(0.0, 100_250.0, 250.0), np.ones(401)])]
    for n in (2, 3, 7, 60):
        alt = np.cumsum(rng.exponential(1.0, n) ** 3) * 1000.0 - 500.0    # very uneven rows
        tables.append(np.column_stack([alt, np.ones(n)]))
    for table in tables:
        h = table[:, 0]
        probes = np.concatenate([h[1:], np.nextafter(h[1:], -np.inf), np.nextafter(h[:-1], np.inf),
                                 rng.uniform(h[0], h[-1], 500)])
        probes = probes[(probes > h[0]) & (probes <= h[-1])]
        for a in probes:
            assert _segment(table, a) == np.searchsorted(h, a, side="left"), (len(h), a)
