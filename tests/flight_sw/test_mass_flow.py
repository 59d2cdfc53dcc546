"""Thrust-mass estimator bias fixes: midpoint mass flow (fsw.mass_flow), the estimator's
liftoff latch on navigation speed, and what they do to the predictive Q_err bias."""
import numpy as np
import pytest

from flight_sw import vehicle_model as vm
from flight_sw.config import FswConfig, OptionError
from flight_sw.thrust_mass import ThrustMassEstimator


def test_option_default_midpoint_and_checked():
    assert FswConfig().mass_flow == "midpoint"
    assert FswConfig.from_options({"fsw.mass_flow": "thesis"}).mass_flow == "thesis"
    with pytest.raises(OptionError):
        FswConfig.from_options({"fsw.mass_flow": "euler"})


def test_midpoint_mass_flow_is_thrust_over_isp_g():
    """Constant thrust in vacuum at rest-free flight: the midpoint dM is F_est Ts / (Isp g)
    exactly, Eq. 4.9's overstates it by M x^2 / 2."""
    f_lbf, ts = 100_000.0, 0.1
    out = {}
    for mid in (False, True):
        est = ThrustMassEstimator(ts, midpoint_mass_flow=mid)
        m_prev = est.est.mass_slug
        # dVx for one cycle of thrust f from mass m_prev: f/M_mid * Ts, solved exactly
        dm_true = f_lbf * ts / (vm.ISP_S * vm.G_FPS2)
        dvx = vm.ISP_S * vm.G_FPS2 * np.log(m_prev / (m_prev - dm_true))
        e = est.update(dvx, 0.0, 1.0e6, 0.0, 10.0, True)          # 1e6 ft: no air
        out[mid] = (m_prev - e.mass_slug, e.thrust_vac_lbf)
    dm_true = f_lbf * ts / (vm.ISP_S * vm.G_FPS2)
    assert out[True][0] == pytest.approx(dm_true, rel=1e-6)
    assert out[True][0] == pytest.approx(out[True][1] * ts / (vm.ISP_S * vm.G_FPS2), rel=1e-12)
    assert out[False][0] > dm_true * (1.0 + 1e-4)


def _fly(**sets):
    from rt_sim.run.flight import fly_batch
    from rt_sim.scenario import load_scenario
    return fly_batch(load_scenario("nominal", sets))


def test_nominal_bias_small_and_noise_does_not_shift_it():
    """Deterministic nominal Q_err was -5.1 psf (Eq. 4.9 mass flow, Eq. 4.5 back-pressure in
    A_thrust); realistic nav noise tripped the 1-ft altitude liftoff test on the pad and took
    another ~4.5 psf. Both are gone: the noisy flights sit on the deterministic one."""
    det = _fly().summary["q_err_psf"]
    assert abs(det) < 3.0
    noisy = [_fly(**{"sensors.noise": "realistic", "seed": s}).summary["q_err_psf"]
             for s in (1, 2, 3)]
    assert abs(np.mean(noisy) - det) < 1.0
    thesis = _fly(**{"fsw.mass_flow": "thesis"}).summary["q_err_psf"]
    assert thesis < det - 2.0
