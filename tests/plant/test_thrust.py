"""Thrust profile tables and the plant's thrust/mass kernel (thesis Sec. 2.2, Appendix A; docs/REFERENCE.md)."""

import numpy as np
import pytest

from rt_sim.plant.thrust import (
    G_FPS2,
    ISP_S,
    M0_SLUG,
    MF_SLUG,
    NOMINAL_IMPULSE_LBF_S,
    burnout_time,
    gradient_profile,
    impulse_lbf_s,
    make_profile,
    nominal_profile,
    sawtooth_profile,
    scaled_profile,
    thrust_mass_at,
)

PROFILES = {
    "nominal": nominal_profile(),
    "scaled 0.9": scaled_profile(0.9),
    "scaled 1.1": scaled_profile(1.1),
    "gradient 0.05": gradient_profile(0.05),
    "gradient 0.10": gradient_profile(0.10),
    "sawtooth": sawtooth_profile(),
}


def _trapezoid(table):
    t, f = table[:, 0], table[:, 1]
    return float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(t)))


@pytest.mark.parametrize("name", PROFILES)
def test_same_impulse_and_burnout_mass(name):
    table = PROFILES[name]
    assert table.dtype == np.float64 and table.shape[1] == 3 and table.flags.c_contiguous
    assert np.all(np.diff(table[:, 0]) > 0.0)
    assert _trapezoid(table) == pytest.approx(NOMINAL_IMPULSE_LBF_S, rel=1e-9)
    assert table[-1, 2] == pytest.approx(MF_SLUG, rel=1e-9)
    assert table[0, 2] == M0_SLUG
    # Eq. A.5 holds row by row.
    dm = -np.diff(table[:, 2])
    impulse = 0.5 * (table[1:, 1] + table[:-1, 1]) * np.diff(table[:, 0])
    np.testing.assert_allclose(dm * ISP_S * G_FPS2, impulse, rtol=1e-9)


def test_propellant_and_burnout_weight():
    assert NOMINAL_IMPULSE_LBF_S / ISP_S == pytest.approx(15225.0, abs=1.0)
    assert MF_SLUG * G_FPS2 == pytest.approx(12675.0, abs=1.0)
    assert M0_SLUG * G_FPS2 == pytest.approx(27900.0, rel=1e-15)


def test_nominal_table():
    np.testing.assert_array_equal(nominal_profile()[:, 0], [0.0, 1.0, 42.2, 43.2])
    np.testing.assert_array_equal(nominal_profile()[:, 1], [0.0, 101020.26, 101020.26, 0.0])


def test_thesis_figures_scaled():
    low = scaled_profile(0.9)
    assert round(low[1, 1], 2) == 90918.23
    assert round(low[2, 0], 2) == 46.89  # tailoff start, printed in Fig. 2-3
    assert round(low[-1, 0], 2) == 48.00
    high = scaled_profile(1.1)
    # Exact arithmetic gives 111,122.286; the thesis printed 111,122.28 (truncated).
    assert high[1, 1] == pytest.approx(111122.286, abs=1e-6)
    assert high[1, 1] == pytest.approx(111122.28, abs=0.01)
    assert round(high[2, 0], 2) == 38.36
    assert round(high[-1, 0], 2) == 39.27


def test_thesis_figures_gradient():
    grad = gradient_profile(0.10)
    assert round(grad[1, 1], 2) == 101139.95
    assert round(grad[2, 1], 2) == 111002.59
    assert round(grad[2, 0], 2) == 40.24


def test_sawtooth_shape():
    saw = sawtooth_profile()
    np.testing.assert_allclose(saw[:, 0], [0.0, 1.0, 11.3, 21.6, 31.9, 42.2, 43.2])
    f = saw[1:-1, 1]
    mean = 0.5 * (f.max() + f.min())
    np.testing.assert_allclose(f / mean, [1.04, 0.96, 1.04, 0.96, 1.04], rtol=1e-12)
    assert saw[0, 1] == 0.0 and saw[-1, 1] == 0.0


def test_make_profile_dispatch():
    np.testing.assert_array_equal(make_profile("nominal"), nominal_profile())
    np.testing.assert_array_equal(make_profile("scaled", kburn2=1.1), scaled_profile(1.1))
    np.testing.assert_array_equal(make_profile("gradient", gradient_pct=10.0), gradient_profile(0.10))
    np.testing.assert_array_equal(make_profile("sawtooth"), sawtooth_profile())
    with pytest.raises(ValueError):
        make_profile("boost")


@pytest.mark.parametrize("name", PROFILES)
def test_kernel_at_table_rows(name):
    table = PROFILES[name]
    for t, f, m in table:
        f_k, m_k = thrust_mass_at(table, t)
        assert f_k == pytest.approx(f, rel=1e-12, abs=1e-9)
        assert m_k == pytest.approx(m, rel=1e-12)
    assert burnout_time(table) == table[-1, 0]


@pytest.mark.parametrize("name", PROFILES)
def test_kernel_outside_table(name):
    table = PROFILES[name]
    assert thrust_mass_at(table, -0.5) == (0.0, M0_SLUG)
    assert thrust_mass_at(table, burnout_time(table) + 1e-9) == (0.0, table[-1, 2])
    assert thrust_mass_at(table, 1000.0) == (0.0, table[-1, 2])


@pytest.mark.parametrize("name", PROFILES)
def test_kernel_continuous_and_mass_rate(name):
    table = PROFILES[name]
    h = 1e-5
    eps = 1e-9
    # Largest changes the profile allows over 2 eps: anything more is a jump.
    f_step = 2.0 * eps * np.max(np.abs(np.diff(table[:, 1]) / np.diff(table[:, 0]))) * 1.001 + 1e-9
    m_step = 2.0 * eps * table[:, 1].max() / (ISP_S * G_FPS2) * 1.001 + 1e-12
    ts = np.concatenate((np.linspace(0.0, burnout_time(table), 2001), table[1:-1, 0]))
    for t in ts:
        f_lo, m_lo = thrust_mass_at(table, t - eps)
        f_hi, m_hi = thrust_mass_at(table, t + eps)
        # No jumps in thrust or mass, including across rows.
        assert abs(f_hi - f_lo) <= f_step and abs(m_hi - m_lo) <= m_step
        # Within a segment m(t) is quadratic, so the central difference is its exact slope
        # (up to roundoff, about 1e-8 slug/s here); across a row it sees the mean thrust.
        if 0.0 < t - h and t + h < burnout_time(table):
            dmdt = (thrust_mass_at(table, t + h)[1] - thrust_mass_at(table, t - h)[1]) / (2.0 * h)
            f_lo, f, f_hi = (thrust_mass_at(table, tt)[0] for tt in (t - h, t, t + h))
            if np.any(table[:, 0] == t):
                # Kink at t: the exact mean of the two linear pieces.
                f = 0.25 * (f_lo + 2.0 * f + f_hi)
            elif np.min(np.abs(table[:, 0] - t)) < 2.0 * h:
                continue
            assert dmdt == pytest.approx(-f / (ISP_S * G_FPS2), abs=2e-7)


@pytest.mark.parametrize("name", PROFILES)
def test_kernel_mass_is_integral_of_thrust(name):
    table = PROFILES[name]
    tb = burnout_time(table)
    ts = np.linspace(0.0, tb, 40001)
    f = np.array([thrust_mass_at(table, t)[0] for t in ts])
    m = np.array([thrust_mass_at(table, t)[1] for t in ts])
    # Trapezoid of the kernel's own thrust reproduces its mass change.
    impulse = np.concatenate(([0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(ts))))
    np.testing.assert_allclose(M0_SLUG - m, impulse / (ISP_S * G_FPS2), rtol=1e-6, atol=1e-6)
    assert impulse_lbf_s(table) == pytest.approx(NOMINAL_IMPULSE_LBF_S, rel=1e-9)
