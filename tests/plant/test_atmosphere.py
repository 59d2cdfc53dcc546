"""USSA-76 kernel against fluids' independent implementation (thesis Sec. 2.4; docs/REFERENCE.md)."""

import numpy as np
import pytest

fluids = pytest.importorskip("fluids")

from rt_sim.plant.atmosphere import FT_M, PSF_PA, SLUG_FT3_KGM3, atmosphere

ALTS_FT = np.linspace(0.0, 160000.0, 201)


@pytest.mark.parametrize("alt_ft", ALTS_FT)
def test_matches_fluids(alt_ft):
    ref = fluids.ATMOSPHERE_1976(alt_ft * FT_M)
    rho, p, t, a = atmosphere(alt_ft)
    expected = (
        ref.rho / SLUG_FT3_KGM3,
        ref.P / PSF_PA,
        ref.T * 1.8,
        fluids.ATMOSPHERE_1976.sonic_velocity(ref.T) / FT_M,
    )
    for got, want in zip((rho, p, t, a), expected):
        assert got == pytest.approx(want, rel=1e-5)


def test_sea_level_anchors():
    rho, p, t, a = atmosphere(0.0)
    assert rho == pytest.approx(0.0023769, abs=5e-8)
    assert p == pytest.approx(2116.22, abs=5e-3)
    assert t == pytest.approx(518.67, abs=1e-9)
    assert a == pytest.approx(1116.45, abs=5e-3)


def test_layer_boundaries_continuous():
    # Geometric altitudes of the geopotential layer bases: both sides must agree.
    r0 = 6356766.0
    for h_m in (11000.0, 20000.0, 32000.0, 47000.0, 51000.0, 71000.0, 84852.0):
        z_ft = r0 * h_m / (r0 - h_m) / FT_M
        below = np.array(atmosphere(z_ft * (1.0 - 1e-12)))
        above = np.array(atmosphere(z_ft * (1.0 + 1e-12)))
        np.testing.assert_allclose(below, above, rtol=1e-9)


def test_out_of_range_is_finite():
    # Below sea level the first layer is extrapolated (denser, warmer); far above 86 km
    # the last isothermal layer continues.
    rho_low = atmosphere(-1000.0)[0]
    assert rho_low > atmosphere(0.0)[0]
    # Clamped at USSA-76's lower limit, H = -5 km, where T = 320.65 K.
    assert atmosphere(-1.0e6) == atmosphere(-2.0e6)
    assert atmosphere(-1.0e6)[2] == pytest.approx(320.65 * 1.8, rel=1e-12)
    state = atmosphere(400000.0)
    assert all(np.isfinite(state)) and state[0] > 0.0
