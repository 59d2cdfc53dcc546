"""The truth vehicle dispersed (issue 15): motor, masses, aerodynamics and actuator keys, each
settable on one flight with --set, and what each does to the truth model."""
import math

import numpy as np
import pytest

from rt_sim.plant import kernel as plant
from rt_sim.plant import vehicle
from rt_sim.plant.model import build_truth_model
from rt_sim.plant.thrust import (G_FPS2, ISP_S, MF_SLUG, impulse_lbf_s, make_profile,
                                 perturb_shape, shape_perturbation, thrust_mass_at)
from rt_sim.scenario import load_scenario


def _model(**sets):
    return build_truth_model(load_scenario("nominal", sets))


def test_undispersed_keys_leave_the_truth_model_as_it_was():
    m = _model()
    assert np.array_equal(m.thrust_tab, make_profile("nominal"))
    assert np.array_equal(m.ca_tab, vehicle.CA_TABLE)
    assert m.params[plant.P_INERTIA_K] == 1.0
    assert m.params[plant.P_BIAS_P] == m.params[plant.P_BIAS_Y] == 0.0


def test_isp_gives_more_thrust_from_the_same_mass_flow():
    nom, hot = _model().thrust_tab, _model(**{"propulsion.isp_scale": 1.01}).thrust_tab
    assert np.array_equal(hot[:, 0], nom[:, 0]) and np.array_equal(hot[:, 2], nom[:, 2])
    assert hot[:, 1] == pytest.approx(1.01 * nom[:, 1])
    # the kernel's mass flow is the table's: dm/dt = -F / (1.01 Isp g) inside a segment
    t, h = 20.0, 1e-3
    f, m1 = thrust_mass_at(hot, t)
    _f, m2 = thrust_mass_at(hot, t + h)
    assert (m1 - m2) / h == pytest.approx(f / (1.01 * ISP_S * G_FPS2), rel=1e-6)


def test_propellant_and_dry_mass_move_the_mass_column_and_the_cg_law():
    sets = {"propulsion.propellant_scale": 1.005, "mass.dry_scale": 0.98}
    m = _model(**sets)
    nom = make_profile("nominal")
    assert m.thrust_tab[-1, 2] == pytest.approx(0.98 * MF_SLUG)
    assert m.thrust_tab[0, 2] - m.thrust_tab[-1, 2] == pytest.approx(
        1.005 * (nom[0, 2] - nom[-1, 2]))
    assert m.params[plant.P_M0] == m.thrust_tab[0, 2]
    assert m.params[plant.P_MF] == m.thrust_tab[-1, 2]
    # the propellant burns in the same time: mass flow and thrust x 1.005
    assert np.array_equal(m.thrust_tab[:, 0], nom[:, 0])
    assert impulse_lbf_s(m.thrust_tab) == pytest.approx(1.005 * impulse_lbf_s(nom))


def test_aero_cg_inertia_and_actuator_keys_reach_the_kernel():
    m = _model(**{"aero.ca_scale": 1.1, "aero.cn_alpha_scale": 0.9, "aero.xcp_shift_ft": 1.0,
                  "mass.xcg_shift_ft": -0.5, "mass.inertia_scale": 1.1,
                  "actuator.wn_scale": 0.8, "actuator.zeta_scale": 1.2,
                  "actuator.bias_pitch_deg": 0.25, "actuator.bias_yaw_deg": -0.1})
    assert m.ca_tab[:, 1] == pytest.approx(1.1 * vehicle.CA_TABLE[:, 1])
    assert m.cn_tab[:, 1] == pytest.approx(0.9 * vehicle.CN_ALPHA_TABLE[:, 1])
    assert m.xcp_tab[:, 1] == pytest.approx(vehicle.XCP_TABLE[:, 1] + 1.0)
    p = m.params
    assert p[plant.P_XCG0] == vehicle.XCG_LIFTOFF_FT - 0.5
    assert p[plant.P_XCG1] == vehicle.XCG_BURNOUT_FT - 0.5
    assert p[plant.P_INERTIA_K] == 1.1
    assert p[plant.P_WN] == pytest.approx(0.8 * vehicle.ACT_WN_RPS)
    assert p[plant.P_ZETA] == pytest.approx(1.2 * vehicle.ACT_ZETA)
    assert p[plant.P_BIAS_P] == pytest.approx(math.radians(0.25))
    assert p[plant.P_BIAS_Y] == pytest.approx(math.radians(-0.1))


def test_a_nozzle_misalignment_turns_the_vehicle_with_the_nozzle_centred():
    """With the nozzle held at 0 a pitch misalignment pitches the vehicle (the thrust off its
    axis), and the truth's nozzle channel still reads the actuator's 0."""
    out = {}
    for bias in (0.0, 0.25):
        m = _model(**{"actuator.bias_pitch_deg": bias})
        state, cmd = m.initial_state(), np.zeros(2)
        for k in range(300):                                  # 3 s
            state, _sensors, truth = m.frame(state, k, cmd, cmd)
        out[bias] = (truth[plant.T_THETA], truth[plant.T_NOZ_P])
    assert out[0.25][1] == 0.0
    assert abs(out[0.25][0] - out[0.0][0]) > math.radians(0.5)


def test_the_thrust_shape_perturbation_is_smooth_seeded_and_keeps_the_impulse():
    nom = make_profile("nominal")
    a = perturb_shape(nom, 0.02, 5.0, seed=7)
    assert np.array_equal(a, perturb_shape(nom, 0.02, 5.0, seed=7))
    assert not np.array_equal(a, perturb_shape(nom, 0.02, 5.0, seed=8))
    assert impulse_lbf_s(a) == pytest.approx(impulse_lbf_s(nom), rel=1e-12)
    assert a[-1, 2] == nom[-1, 2] and a[0, 2] == nom[0, 2]
    assert a[-1, 0] == nom[-1, 0]                       # rise and tailoff times kept
    body = (a[:, 0] > 1.0) & (a[:, 0] < 42.2)
    ratio = a[body, 1] / nom[1, 1]
    assert 0.003 < np.std(ratio) < 0.05 and np.max(np.abs(np.diff(ratio))) < 0.02
    # the process: at its knots (tau / 2 apart) stationary sigma and correlation exp(-1/2) ...
    t = np.arange(0.0, 20_000.0, 0.5)
    e = shape_perturbation(t, 0.02, 5.0, seed=1) - 1.0
    knots = e[::5]                                      # every 2.5 s = tau / 2
    assert np.std(knots) == pytest.approx(0.02, rel=0.05)
    assert np.corrcoef(knots[:-1], knots[1:])[0, 1] == pytest.approx(math.exp(-0.5), abs=0.02)
    # ... and smooth between them: finely sampled, its slope barely changes from one sample to
    # the next (a Markov value per sample, with independent steps, gives |d2| ~ 1.4 |d1|)
    fine = shape_perturbation(np.arange(0.0, 2_000.0, 0.1), 0.02, 5.0, seed=1)
    d1, d2 = np.abs(np.diff(fine)), np.abs(np.diff(fine, 2))
    assert np.mean(d2) < 0.2 * np.mean(d1)
    # through the scenario keys
    m = _model(**{"propulsion.shape_pct": 2.0, "propulsion.shape_seed": 7})
    assert np.array_equal(m.thrust_tab, a)


def test_every_truth_key_is_a_flight_away():
    """Each key flies (batch) and moves the flight: the truth vehicle is no longer the same in
    every run."""
    from rt_sim.run.flight import fly_batch
    base = fly_batch(load_scenario("nominal")).summary
    for key, value in (("propulsion.isp_scale", 1.005), ("mass.dry_scale", 1.01),
                       ("aero.ca_scale", 1.1), ("actuator.bias_pitch_deg", 0.25),
                       ("propulsion.shape_pct", 1.0)):
        s = fly_batch(load_scenario("nominal", {key: value})).summary
        assert s.outcome == "ok"
        assert s.q_err_psf != base.q_err_psf, key
