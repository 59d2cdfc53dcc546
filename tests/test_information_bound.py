"""The information bound (rt_sim/studies/information.py): its linear algebra against closed
forms, the confound it must find, and the program's set's terms on the nominal flight."""
import math

import numpy as np
import pytest

from rt_sim.studies import information as I


def _profiles(n=200, thrust=100_000.0):
    t = 1.0 + 0.1 * np.arange(n)
    x = np.linspace(0.0, 0.9, n)
    return I.Profiles(t_s=t, thrust_lbf=np.full(n, thrust), drag_lbf=5_000.0 * np.sin(np.pi * x),
                      press_force_lbf=np.linspace(2_000.0, 100.0, n), accel_fps2=np.full(n, 50.0),
                      burned=x, mass_burned_slug=400.0 * x, propellant_slug=450.0, dry_slug=1_500.0)


def _case(*terms, residual=1e-9):
    return I.DispersionCase("test", (), tuple(terms), residual_sigma=residual, residual_tau_s=4.0,
                            limit_psf=25.0)


LEVEL = (I.Term("level", 0.01, "", None), I.LEVEL)
SLIVER = (I.Term("sliver", 0.001, "", None), I.SLIVER)


def test_one_term_matches_the_closed_form_posterior():
    p = _profiles()
    for noise in (300.0, 3_000.0):
        r = I.bound(p, _case(LEVEL), t_last_s=100.0, noise_lbf=noise)
        info = 1.0 / 0.01 ** 2 + len(p.t_s) * (100_000.0 / noise) ** 2
        assert r["level"] == pytest.approx(math.sqrt(1.0 / info) / 0.01, rel=1e-6)


def test_only_the_cycles_before_the_last_update_count():
    p = _profiles()
    early = I.bound(p, _case(LEVEL), t_last_s=2.0, noise_lbf=3_000.0)["level"]
    late = I.bound(p, _case(LEVEL), t_last_s=20.0, noise_lbf=3_000.0)["level"]
    assert early > 2.0 * late


def test_a_sliver_beside_a_wider_level_is_unobservable_and_alone_is_not():
    p = _profiles()
    both = I.bound(p, _case(LEVEL, SLIVER), t_last_s=20.0, noise_lbf=300.0)
    assert both["sliver"] > 0.99                    # the same signature as the burn rate
    alone = I.bound(p, _case(SLIVER), t_last_s=20.0, noise_lbf=300.0)
    assert alone["sliver"] < 0.5


def test_a_residual_competes_with_the_drag_factor():
    p = _profiles()
    drag = (I.Term("drag", 0.0373, "", None), I.DRAG)
    quiet = I.bound(p, _case(drag), t_last_s=20.0, noise_lbf=300.0)["drag"]
    noisy = I.bound(p, _case(drag, residual=0.003), t_last_s=20.0, noise_lbf=300.0)["drag"]
    assert quiet < 0.2 and noisy > 3.0 * quiet


def test_the_floor_is_the_root_sum_of_squares_and_its_failures_a_normal_tail():
    sens = [I.Sensitivity("a", 9.0, ""), I.Sensitivity("b", 4.0, "")]
    fl = I.floor({"a": 1.0, "b": 0.75}, sens, limit_psf=20.0, runs=1000)
    assert fl.q_sigma_psf == pytest.approx(math.hypot(9.0, 3.0))
    assert fl.failures_expected == pytest.approx(1000 * math.erfc(20.0 / fl.q_sigma_psf
                                                                  / math.sqrt(2.0)))


def test_the_programs_isp_and_sliver_are_past_what_the_accelerometer_sees():
    p = I.nominal_profiles(I.PROGRAM)
    r = I.bound(p, I.PROGRAM, t_last_s=42.0, noise_lbf=0.0)
    assert r["Isp as known"] > 0.95 and r["sliver S"] > 0.95 and r["weighed load"] > 0.95
    assert 0.3 < r["drag factor KD"] < 0.9             # learned, but only in part
