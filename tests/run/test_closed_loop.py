"""Closed loop, batch mode: the thesis's Chapter 7 shape (issue 3 acceptance)."""
import math

import pytest

TIMING_KEYS = {"wall_s", "realtime_factor"}

PREDICTIVE_CASES = [("nominal", 15.0), ("thrust90", 20.0), ("thrust110", 20.0),
                    ("gradient10", 20.0), ("launch62", 20.0), ("launch118", 20.0)]


@pytest.mark.parametrize("name,bound", PREDICTIVE_CASES)
def test_predictive_holds_q_at_burnout(flight, name, bound):
    s = flight(name, "fsw.steering=predictive").summary
    assert abs(s["q_err_psf"]) <= bound, s
    assert s["max_qalpha_deg_psf"] < 12_000.0, s


def test_logarithmic_nominal_is_on_target(flight):
    s = flight("nominal", "fsw.steering=logarithmic").summary
    assert abs(s["q_err_psf"]) <= 15.0


@pytest.mark.parametrize("name,sign", [("thrust90", -1), ("thrust110", +1), ("gradient10", +1)])
def test_logarithmic_misses_off_nominal_thrust_with_the_thesis_sign(flight, name, sign):
    """Tables 7-9, 7-10: -272 / +317 / +278 psf in the thesis."""
    s = flight(name, "fsw.steering=logarithmic").summary
    assert sign * s["q_err_psf"] > 80.0, s


def test_estimator_errors_nominal_predictive(flight):
    """Table 4-2 run 1: -0.41 % thrust, 0.035 % mass in the thesis (t > 16 s)."""
    s = flight("nominal", "fsw.steering=predictive").summary
    assert abs(s["thrust_est_max_err_pct"]) <= 0.5
    assert abs(s["mass_est_max_err_pct"]) <= 0.1


def test_same_scenario_twice_is_bit_identical():
    from rt_sim.run.flight import fly_batch
    from rt_sim.scenario import load_scenario
    a = fly_batch(load_scenario("headwind", ["sensors.noise=realistic", "seed=7"]))
    b = fly_batch(load_scenario("headwind", ["sensors.noise=realistic", "seed=7"]))
    strip = lambda s: {k: v for k, v in s.items() if k not in TIMING_KEYS}
    assert strip(a.summary) == strip(b.summary)
    assert (a.truth == b.truth).all()


def test_noise_seed_changes_the_flight_but_not_the_outcome(flight):
    a = flight("nominal", "sensors.noise=realistic", "seed=1").summary
    b = flight("nominal", "sensors.noise=realistic", "seed=2").summary
    assert a["q_burnout_psf"] != b["q_burnout_psf"]
    assert abs(a["q_err_psf"]) <= 20.0 and abs(b["q_err_psf"]) <= 20.0


def test_predictive_update_sees_the_thrust_scale(flight):
    """KB (Eq. 3.17) follows the off-nominal thrust: about 1.1 on the 110 % profile."""
    rec = flight("thrust110", "fsw.steering=predictive")
    kbs = [u.kb for u in rec.predictive_updates if u.t_a_s > 16.0]
    assert kbs and all(abs(kb - 1.1) < 0.01 for kb in kbs)


def test_true_thrust_mass_option_feeds_truth(flight):
    s = flight("nominal", "fsw.true_thrust_mass=true").summary
    assert abs(s["q_err_psf"]) <= 15.0


def test_exponential_steering_flies(flight):
    s = flight("nominal", "fsw.steering=exponential").summary
    assert abs(s["q_err_psf"]) < 60.0 and s["max_qalpha_deg_psf"] < 12_000.0


def test_zero_alpha_for_the_last_three_seconds(flight):
    rec = flight("nominal", "fsw.steering=predictive")
    t = rec.fsw_t_s
    # t_go is the flight software's estimate (ms off the truth either way); the cut lands on
    # the first 10 Hz steering cycle with t_go < 3 s and flares in over the next 0.1 s
    last = (t > rec.model.t_burnout_s - 2.8) & (t < rec.model.t_burnout_s)
    assert (rec.fsw["alpha_cmd_rad"][last] == 0.0).all()
    assert math.degrees(abs(rec.truth[-1, 9])) < 0.5   # alpha at burnout small


def test_cross_wind_drift_does_not_bias_the_gravity_turn(flight):
    """The steering's gamma is the velocity's elevation, not its pitch-plane projection."""
    s = flight("crosswind", "fsw.steering=predictive").summary
    assert abs(s["q_err_psf"]) <= 10.0, s


@pytest.mark.parametrize("name", ["headwind", "tailwind"])
def test_wind_aware_estimator_beats_the_thesis_estimator(flight, name):
    """Chapter 8's recommendation: air-relative drag from the two angles of attack."""
    base = flight(name, "fsw.estimator_mode=thesis").summary
    wind = flight(name, "fsw.estimator_mode=wind").summary
    assert abs(wind["thrust_est_max_err_pct"]) < 0.5 * abs(base["thrust_est_max_err_pct"])
    assert abs(wind["mass_est_max_err_pct"]) < 0.5 * abs(base["mass_est_max_err_pct"])
    # What is left of Q_err in a head or tail wind is mostly common to both estimators: the
    # predictor targets earth-relative q, the plant's is air-relative (about -+12 psf at
    # burnout in the 99 % wind); the two misses may sit within a fraction of a psf either way
    assert abs(wind["q_err_psf"]) < abs(base["q_err_psf"]) + 0.5


def test_wind_estimate_tracks_the_head_wind(flight):
    import numpy as np
    from rt_sim.plant import kernel as plant
    rec = flight("headwind", "fsw.estimator_mode=wind")
    k = [int(t * 100) for t in (20.0, 25.0, 30.0)]
    est = -rec.fsw["wind_x_est_fps"][k]           # a head wind blows toward -x
    true = rec.truth[k, plant.T_WIND]
    assert np.all(np.abs(est - true) < 0.15 * true + 10.0), (est, true)
