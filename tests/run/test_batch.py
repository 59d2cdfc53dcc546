"""The fused batch loop (rt_sim/run/fused.py) against the frame-at-a-time loop (rt_sim/run/loop.py) with an
in-process flight software: the same kernels in the same order must give the same flight, to
the bit, whatever the scenario exercises (noise, truth aiding, wind, steering law)."""
import numpy as np
import pytest

from links.messages import N_SENSOR_VECTOR, SV_AID_MASS
from rt_sim.run.flight import fly_batch, fly_batch_stepwise
from rt_sim.scenario import load_scenario

CASES = {
    "nominal predictive": ("nominal", {}),
    "realistic sensor noise": ("nominal", {"sensors.noise": "realistic", "seed": 7}),
    "truth aiding, thesis estimator": ("nominal", {"fsw.true_thrust_mass": True,
                                                   "fsw.estimator_mode": "thesis"}),
    "head wind, 118 deg, logarithmic": ("launch118", {"wind.profile": "thesis99",
                                                      "wind.direction": "head",
                                                      "fsw.steering": "logarithmic"}),
    "exponential, short": ("nominal", {"fsw.steering": "exponential", "run.stop_s": 15.0}),
    # an update every steering cycle: more than the update log holds between two drains
    "Nsteer 1, option 1, altitude compensation": ("nominal", {
        "fsw.nsteer": 1, "fsw.update_option": 1, "fsw.altitude_compensation": True}),
    "sawtooth (the drag filter falls back), sounding": ("nominal", {
        "propulsion.profile": "sawtooth", "fsw.wind_dol": "thesis99"}),
}


@pytest.mark.parametrize("name", list(CASES))
def test_fused_equals_stepwise(name):
    base, over = CASES[name]
    scn = load_scenario(base, over)
    fused, step = fly_batch(scn), fly_batch_stepwise(scn)
    assert fused.truth.shape == step.truth.shape and fused.truth.shape[0] > 1000
    assert np.array_equal(fused.truth, step.truth)
    assert np.array_equal(fused.nozzle_cmd, step.nozzle_cmd)
    assert np.array_equal(fused.sensors, step.sensors, equal_nan=True)
    assert sorted(fused.fsw) == sorted(step.fsw)
    for k in fused.fsw:
        assert np.array_equal(fused.fsw[k], step.fsw[k], equal_nan=True), k
    assert fused.predictive_updates == step.predictive_updates
    drop = {"wall_s", "realtime_factor"}
    assert {k: v for k, v in fused.summary.items() if k not in drop} == \
        {k: v for k, v in step.summary.items() if k not in drop}


def test_the_update_log_is_drained_whole():
    """Nsteer 1: an update every steering cycle, several update logs' worth (state.UPD_CAP),
    each at its own point-A time, one steering period apart, in the fused loop as stepwise."""
    from flight_sw import state as S
    rec = fly_batch(load_scenario("nominal", {"fsw.nsteer": 1}))
    t_a = np.array([u.t_a_s for u in rec.predictive_updates])
    assert len(t_a) > 3 * S.UPD_CAP
    assert t_a[0] == pytest.approx(12.0, abs=0.011)
    assert np.allclose(np.diff(t_a), 0.1)


def test_fused_flight_sends_what_the_scenario_asks():
    """Noise reaches the sensor frames; aiding fills the study-aid fields only when asked."""
    clean = fly_batch(load_scenario("nominal", {"run.stop_s": 5.0}))
    noisy = fly_batch(load_scenario("nominal", {"run.stop_s": 5.0, "sensors.noise": "realistic"}))
    aided = fly_batch(load_scenario("nominal", {"run.stop_s": 5.0, "fsw.true_thrust_mass": True}))
    assert clean.sensors.shape == (500, N_SENSOR_VECTOR)
    assert np.isnan(clean.sensors[:, SV_AID_MASS]).all()
    assert not np.array_equal(clean.sensors[:, :19], noisy.sensors[:, :19])
    assert np.isfinite(aided.sensors[:, SV_AID_MASS]).all()
    assert aided.sensors[0, SV_AID_MASS] > aided.sensors[-1, SV_AID_MASS]   # propellant burns
