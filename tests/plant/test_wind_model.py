"""The dispersion wind model (issue 15, wind.profile = "model"): seeded vector profiles with the
thesis's 99th-percentile profile as their 99 % envelope, and a discrete 1-cosine gust."""
import math

import numpy as np
import pytest

from links.messages import FRAME_S
from rt_sim.plant import kernel as plant
from rt_sim.plant.model import build_truth_model, truth_wind
from rt_sim.plant.wind import (ENVELOPE_K, MODEL_STEP_FT, THESIS99_TABLE, kernel_wind_table,
                               model_wind_table, wind_direction_unit, wind_speed_fps,
                               wind_vector_fps)
from rt_sim.scenario import load_scenario


def _speed(tab):
    return np.hypot(tab[:, 2], tab[:, 3])


def test_seeded_reproducible_and_different_per_seed():
    a, b = model_wind_table(3, 3000.0), model_wind_table(3, 3000.0)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, model_wind_table(4, 3000.0))
    assert np.all(a[:, 1] == 1.0) and np.all(np.diff(a[:, 0]) > 0.0)


def test_thesis99_is_the_models_99_percent_envelope():
    """1 profile in 100 exceeds thesis99 somewhere (2,000 profiles: 20 expected, sd 4.4)."""
    env = np.interp(model_wind_table(0, 3000.0)[:, 0], THESIS99_TABLE[:, 0], THESIS99_TABLE[:, 1])
    over = sum(bool(np.any(_speed(model_wind_table(s, 3000.0)) > env)) for s in range(2000))
    assert 8 <= over <= 40, over
    # and each altitude's sigma is thesis99 / ENVELOPE_K: the components' spread at 30 kft
    k = int(30_000.0 / 250.0)
    wx = np.array([model_wind_table(s, 3000.0)[k, 2] for s in range(2000)])
    assert np.std(wx) == pytest.approx(265.0 / ENVELOPE_K, rel=0.08)


def test_shears_follow_the_correlation_length():
    """Adjacent rows correlate as exp(-250 / L): shorter L, rougher profiles."""
    def lag1(length_ft):
        x = np.concatenate([model_wind_table(s, length_ft)[:, 2] /
                            np.maximum(_sigma(), 1e-9) for s in range(200)])
        return np.corrcoef(x[:-1], x[1:])[0, 1]
    assert lag1(3000.0) == pytest.approx(math.exp(-250.0 / 3000.0), abs=0.03)
    assert lag1(1000.0) == pytest.approx(math.exp(-250.0 / 1000.0), abs=0.03)


def _sigma():
    h = model_wind_table(0, 3000.0)[:, 0]
    return np.interp(h, THESIS99_TABLE[:, 0], THESIS99_TABLE[:, 1]) / ENVELOPE_K


def test_the_gust_is_a_one_minus_cosine_in_its_direction():
    calm = model_wind_table(5, 3000.0)
    gust = model_wind_table(5, 3000.0, gust_fps=30.0, gust_alt_ft=20_000.0, gust_depth_ft=2000.0,
                            gust_direction_deg=180.0)
    d = gust[:, 2:] - calm[:, 2:]
    h = calm[:, 0]
    peak = np.argmax(np.abs(d[:, 0]))
    assert h[peak] == 20_000.0 and d[peak, 0] == pytest.approx(-30.0)    # uprange: a head gust
    assert np.all(np.abs(d[:, 1]) < 1e-9)
    assert np.all(d[(h < 19_000.0) | (h > 21_000.0)] == 0.0)
    assert d[np.searchsorted(h, 19_500.0), 0] == pytest.approx(-15.0)


def test_the_kernel_reads_the_vector_and_thesis99_as_before():
    tab = kernel_wind_table(THESIS99_TABLE)
    for alt in (0.0, 7_500.0, 29_250.0, 95_000.0, 120_000.0):
        s = wind_speed_fps(THESIS99_TABLE, alt)
        assert wind_vector_fps(tab, alt) == (s * 1.0, s * 1.0)
    m = model_wind_table(2, 3000.0)
    row = m[40]
    assert wind_vector_fps(m, row[0]) == pytest.approx((row[2], row[3]))
    mid = 0.5 * (m[40] + m[41])
    assert wind_vector_fps(m, mid[0]) == pytest.approx((mid[2], mid[3]))


def test_a_scenario_flies_through_the_model_and_the_truth_reports_its_speed():
    from rt_sim.run.flight import fly_batch
    sets = {"wind.profile": "model", "wind.seed": 11, "wind.scale": 0.8}
    scn = load_scenario("nominal", sets)
    tab, factors = truth_wind(scn)
    assert factors.tolist() == [0.8, 0.8, 0.0]
    rec = fly_batch(scn)
    assert rec.summary.outcome == "ok"
    k = round(25.0 / FRAME_S)
    alt = rec.truth[k, plant.T_ALT]
    wx, wy = wind_vector_fps(tab, alt)
    assert rec.truth[k, plant.T_WIND] == pytest.approx(0.8 * math.hypot(wx, wy), rel=1e-9)
    # thesis99 keeps its direction and scale factors
    t99 = load_scenario("nominal", {"wind.profile": "thesis99", "wind.direction": "cross",
                                    "wind.scale": 0.5})
    assert np.array_equal(truth_wind(t99)[1], 0.5 * wind_direction_unit("cross"))
    assert build_truth_model(t99).wind_tab.shape[1] == 4


def test_the_profile_is_the_row_at_a_time_gauss_markov_recursion_bit_for_bit():
    """model_wind_table draws its normals at once and runs the recursion on floats: the same
    numbers, bit for bit, as drawing a row at a time and stepping numpy rows (as it did), so
    a seed's dispersed flight stays the flight it was."""
    for seed, length_ft in ((0, 3000.0), (7, 800.0), (123, 12000.0)):
        tab = model_wind_table(seed, length_ft)
        h = tab[:, 0]
        sigma = np.interp(h, THESIS99_TABLE[:, 0], THESIS99_TABLE[:, 1]) / ENVELOPE_K
        rng = np.random.default_rng(seed)
        phi = math.exp(-MODEL_STEP_FT / length_ft)
        e = np.empty((len(h), 2))
        e[0] = rng.standard_normal(2)
        for k in range(1, len(h)):
            e[k] = phi * e[k - 1] + math.sqrt(1.0 - phi * phi) * rng.standard_normal(2)
        assert np.array_equal(tab[:, 2:], e * sigma[:, None]), seed
