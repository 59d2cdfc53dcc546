"""Truth plant: rocket equation, actuator, IMU, reference trajectory (issue 2)."""
import math

import numpy as np
import pytest

from links.messages import FRAME_S
from rt_sim.plant import kernel as plant
from rt_sim.plant.model import build_truth_model
from rt_sim.scenario import load_scenario
from rt_sim.plant.thrust import G_FPS2, ISP_S, thrust_mass_at
from rt_sim.plant.vehicle import ACT_POS_LIMIT_RAD, ACT_RATE_LIMIT_RPS, ACT_WN_RPS, ACT_ZETA, X_IMU_FT

ZERO = np.zeros(2)


def _fly(model, x, k0, k1, cmd=ZERO):
    rows = []
    for k in range(k0, k1):
        x, sens, truth = model.frame(x, k, cmd, cmd)
        rows.append((sens, truth))
    return x, rows


def test_rocket_equation_in_vacuum_without_gravity():
    model = build_truth_model(load_scenario("nominal"), gravity=False, vacuum=True, aero=False)
    x0 = model.initial_state()
    n = model.frames_to_burnout()
    x, _ = _fly(model, x0, 0, n)
    _f, m_end = thrust_mass_at(model.thrust_tab, n * FRAME_S)
    dv_expected = ISP_S * G_FPS2 * math.log(x0_mass(model) / m_end)
    dv = float(np.linalg.norm(x[plant.S_VEL:plant.S_VEL + 3]))
    assert dv == pytest.approx(dv_expected, rel=1e-6)
    # and it flew straight up the body axis
    assert abs(x[plant.S_VEL]) < 1e-6 * dv and abs(x[plant.S_VEL + 1]) < 1e-6 * dv


def x0_mass(model):
    return thrust_mass_at(model.thrust_tab, 0.0)[1]


DEFAULT_STEP_S = 2.5e-3                  # the product's default (plant.step_ms)
STEPS_S = (1e-3, DEFAULT_STEP_S)


def _actuator_response(step_rad, h, n_frames=30):
    """Nozzle pitch response to a step command, sampled every integration step h, vehicle on
    the pad."""
    model = build_truth_model(load_scenario("nominal"))
    assert model.params[plant.P_STEP_S] == DEFAULT_STEP_S
    model.thrust_tab = np.array([[0.0, 0.0, 867.0], [100.0, 0.0, 867.0]])   # stays on the pad
    x = model.initial_state()
    cmd = np.array([step_rad, 0.0])
    out = []
    from rt_sim.plant.kernel import _rk4_step
    k = [np.empty(plant.N_STATE) for _ in range(5)]
    for i in range(int(round(n_frames * FRAME_S / h))):
        _rk4_step(i * h, x, h, cmd[0], cmd[1], model.params, model.thrust_tab,
                  model.wind_tab, model.ca_tab, model.cn_tab, model.xcp_tab, *k)
        out.append((x[plant.S_DP], x[plant.S_DP + 1]))
    return np.array(out)


@pytest.mark.parametrize("h", STEPS_S)
def test_actuator_step_overshoot_and_peak_time(h):
    step = math.radians(0.5)          # small enough to stay off the rate limit
    resp = _actuator_response(step, h)
    i_peak = int(np.argmax(resp[:, 0]))
    overshoot = resp[i_peak, 0] / step - 1.0
    expected_os = math.exp(-ACT_ZETA * math.pi / math.sqrt(1 - ACT_ZETA ** 2))   # 16.3 %
    expected_tp = math.pi / (ACT_WN_RPS * math.sqrt(1 - ACT_ZETA ** 2))           # 57.8 ms
    assert overshoot == pytest.approx(expected_os, abs=0.005)
    assert (i_peak + 1) * h == pytest.approx(expected_tp, abs=0.5 * h + 1e-3)
    assert resp[-1, 0] == pytest.approx(step, rel=1e-3)


@pytest.mark.parametrize("h", STEPS_S)
def test_actuator_rate_and_position_limits_hold(h):
    resp = _actuator_response(math.radians(20.0), h)   # commands past the 6 deg stop
    assert np.max(np.abs(resp[:, 1])) <= ACT_RATE_LIMIT_RPS + 1e-12
    assert np.max(np.abs(resp[:, 0])) <= ACT_POS_LIMIT_RAD + 1e-12
    # it got there at the rate limit: 6 deg at 40 deg/s takes 150 ms
    assert resp[-1, 0] == pytest.approx(ACT_POS_LIMIT_RAD)
    t_reach = (np.argmax(resp[:, 0] >= ACT_POS_LIMIT_RAD - 1e-9) + 1) * h
    assert 0.150 <= t_reach <= 0.175


@pytest.mark.parametrize("case", [("nominal", {}),
                                  ("launch118", {"wind.profile": "thesis99",
                                                 "wind.direction": "head"})])
def test_the_default_step_flies_as_a_fine_one(case):
    """Integration error at the default 2.5 ms step, closed loop: the same flight at 0.5 ms
    (docs/REFERENCE.md, "Integration step": over the whole campaign the largest change was 0.0004 psf
    in Q_err and 0.44 deg psf in max q-alpha)."""
    from rt_sim.run.flight import fly_batch
    base, over = case
    coarse = fly_batch(load_scenario(base, over))
    fine = fly_batch(load_scenario(base, {**over, "plant.step_ms": 0.5}))
    assert coarse.truth.shape == fine.truth.shape
    assert abs(coarse.summary["q_err_psf"] - fine.summary["q_err_psf"]) < 0.005
    assert abs(coarse.summary["max_qalpha_deg_psf"] - fine.summary["max_qalpha_deg_psf"]) < 2.0
    alt = plant.T_ALT
    assert np.max(np.abs(coarse.truth[:, alt] - fine.truth[:, alt])) < 1.0      # ft
    # and the step is flown, not ignored: the two flights differ
    assert not np.array_equal(coarse.truth, fine.truth)


def test_imu_on_the_pad_reads_plus_g_along_the_body_axis():
    model = build_truth_model(load_scenario("nominal"))
    x, rows = _fly(model, model.initial_state(), 0, 5)
    sens, _ = rows[0]
    dv = sens[plant.O_DV:plant.O_DV + 3] / FRAME_S
    assert dv[0] == pytest.approx(G_FPS2, rel=1e-12)
    assert abs(dv[1]) < 1e-12 and abs(dv[2]) < 1e-9
    assert np.all(sens[plant.O_DTH:plant.O_DTH + 3] == 0.0)


def test_imu_off_the_cg_reads_the_centripetal_term():
    """A body spinning at 0.5 rad/s in pitch, in vacuum without gravity or thrust: the IMU,
    x_imu - x_cg ahead of the CG, senses -omega^2 l along the body axis."""
    model = build_truth_model(load_scenario("nominal"), gravity=False, vacuum=True, aero=False)
    model.thrust_tab = np.array([[0.0, 0.0, model.params[plant.P_M0]],
                                 [100.0, 0.0, model.params[plant.P_M0]]])
    x = model.initial_state()
    x[plant.S_RELEASED] = 2.0   # free flight
    w = 0.5
    x[plant.S_OMEGA + 1] = w
    x, rows = _fly(model, x, 0, 3)
    sens, truth = rows[-1]
    lever = X_IMU_FT - truth[plant.T_XCG]
    dv = sens[plant.O_DV:plant.O_DV + 3] / FRAME_S
    assert dv[0] == pytest.approx(-w * w * lever, rel=1e-9)
    assert abs(dv[2]) < 1e-9
    assert sens[plant.O_DTH + 1] == pytest.approx(w * FRAME_S, rel=1e-12)


# Table 6-2: nominal predictive trajectory, (time s, velocity ft/s, flight path angle deg)
TABLE_6_2 = [(22.1, 1836.7, 62.57), (32.1, 3091.3, 58.74), (37.1, 3888.9, 57.33),
             (39.6, 4348.6, 56.69)]
# RV-1 (rt_sim/plant/vehicle.py) was fitted to it: the velocity within 3 % during the
# transonic rise to 22.1 s and 1 % after, the flight path angle within 0.8 deg. Tighter than
# the fit's own residuals (2.85 %, then under 0.9 %; 0.73 deg) by a margin only, so a change
# of the plant's physics shows.
V_TOL = {22.1: 0.03, 32.1: 0.01, 37.1: 0.01, 39.6: 0.01}
GAMMA_TOL_DEG = 0.8


def test_reference_trajectory_matches_table_6_2():
    """Zero alpha, no wind, from the thesis's state at 12.1 s (V 936.6 ft/s, gamma 67.68 deg,
    altitude 4,900 ft, nominal mass at 12.1 s)."""
    model = build_truth_model(load_scenario("nominal"), slave=True)
    x = model.initial_state()
    x[plant.S_RELEASED] = 2.0   # free flight
    gam = math.radians(67.68)
    x[plant.S_VEL] = 936.6 * math.cos(gam)
    x[plant.S_VEL + 2] = 936.6 * math.sin(gam)
    x[plant.S_POS + 2] = 4900.0
    x[plant.S_QUAT:plant.S_QUAT + 4] = plant.initial_quaternion(gam)
    at = {round(t * 100): (t, v, g) for t, v, g in TABLE_6_2}
    seen = {}
    for k in range(1210, model.frames_to_burnout()):
        x, _s, truth = model.frame(x, k, ZERO, ZERO)
        if k + 1 in at:
            seen[k + 1] = (truth[plant.T_VEL], math.degrees(truth[plant.T_GAMMA]))
        assert abs(truth[plant.T_ALPHA]) < 1e-6
    assert k + 1 == model.frames_to_burnout()
    for key, (t, v_ref, g_ref) in at.items():
        v, g = seen[key]
        assert v == pytest.approx(v_ref, rel=V_TOL[t]), f"t={t}"
        assert g == pytest.approx(g_ref, abs=GAMMA_TOL_DEG), f"t={t}"
    # burnout dynamic pressure is 1/2 rho V^2 with fluids' independent US 1976 density
    fluids = pytest.importorskip("fluids")
    ft_m, slug_kg = 0.3048, 14.5939029
    rho = fluids.ATMOSPHERE_1976(truth[plant.T_ALT] * ft_m).rho * ft_m ** 3 / slug_kg
    assert truth[plant.T_QBAR] == pytest.approx(0.5 * rho * truth[plant.T_VAIR] ** 2, rel=1e-6)


def test_the_in_place_frame_is_plant_frame_bit_for_bit():
    """``advance_frame`` (the fused batch loop's, buffers kept) and ``plant_frame`` (every other
    loop's) fly the same frames: pad, rail and free flight, a wind, a moving command, the
    sensor outputs too; ``plant_frame`` leaves its input state alone."""
    m = build_truth_model(load_scenario("nominal", ["wind.profile=model", "wind.seed=3"]))
    tabs = m.kernel_tables()
    x_a = m.initial_state()
    x_b = x_a.copy()
    work = np.full((5, plant.N_STATE), np.nan)          # scratch: what it held must not matter
    truth_b = np.empty(plant.N_TRUTH)
    ideal_b = np.empty(plant.N_SENSOR)
    released = set()
    cmd_prev = np.zeros(2)
    for k in range(1500):
        cmd = np.array([0.02 * math.sin(0.01 * k), -0.01 * math.cos(0.013 * k)])
        given, saved = x_a, x_a.copy()
        x_a, ideal_a, truth_a = plant.plant_frame(given, k, cmd_prev, cmd, *tabs)
        assert np.array_equal(given, saved)                 # its input is left alone
        plant.advance_frame(x_b, k, cmd_prev, cmd, *tabs, work, truth_b)
        plant.sensor_outputs_into(x_b, ideal_b)
        assert np.array_equal(x_a, x_b) and np.array_equal(truth_a, truth_b), k
        assert np.array_equal(ideal_a, ideal_b), k
        released.add(x_a[plant.S_RELEASED])
        cmd_prev = cmd
    assert released == {0.0, 1.0, 2.0}


def test_the_truth_gives_the_elevation_the_steering_holds(flight):
    """T_GAMMA_ELEV is the velocity's elevation, the angle the steering commands
    (flight_sw/navigation.py gamma_elev). In the launch plane it is the pitch-plane gamma;
    a cross wind's upwind drift puts it below, and the command follows it, not the
    pitch-plane angle."""
    calm = flight("nominal")
    np.testing.assert_allclose(calm.truth[:, plant.T_GAMMA_ELEV], calm.truth[:, plant.T_GAMMA],
                               rtol=0, atol=1e-12)
    rec = flight("crosswind", "fsw.wind_dol=thesis99", "fsw.wind_dol_direction=cross")
    t = rec.truth_t_s
    steer = (t > 20.0) & (t < 40.0)
    below = rec.truth[steer, plant.T_GAMMA] - rec.truth[steer, plant.T_GAMMA_ELEV]
    assert below.min() > 0.0 and math.degrees(below.max()) > 0.5
    cmd = rec.fsw["gamma_cmd_rad"][steer]          # the command for the frame that starts then
    off_elev = np.abs(cmd - rec.truth[steer, plant.T_GAMMA_ELEV])
    off_plane = np.abs(cmd - rec.truth[steer, plant.T_GAMMA])
    assert math.degrees(off_elev.max()) < 0.3 < math.degrees(off_plane.max())
