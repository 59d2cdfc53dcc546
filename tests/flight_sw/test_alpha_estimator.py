"""The angle-of-attack estimator (flight_sw/alpha_estimator.py): its crossover, which rises
with q under load relief, and the lever arm's frame-mean angular acceleration."""
from __future__ import annotations

import math

import pytest

from flight_sw import state as S
from flight_sw.alpha_estimator import CROSSOVER_RPS, XOVER_Q_PSF, alpha_update
from flight_sw.config import FswConfig
from flight_sw.core import FlightSoftware
from flight_sw.mission import Mission
from flight_sw.vehicle_model import REF_AREA_FT2

T = 0.01


def _pull(qbar_psf: float, scale: float) -> float:
    """One update's step of the estimate toward its normal-force input, per rad of gap: the
    body and the path still, the normal force a 1 deg alpha, the estimate at 0."""
    fs, cv = S.new_state(), S.new_cycle_values()
    cv[S.C_THETA] = cv[S.C_GAMMA] = 0.5
    cv[S.V_QBAR], cv[S.V_CNA], cv[S.V_MASS], cv[S.V_F] = qbar_psf, 3.0, 800.0, 1.0e5
    fs[S.HAVE_PATH], fs[S.PATH], fs[S.PATH + 1] = 1.0, 0.5, 0.0
    fs[S.ALPHA], fs[S.ALPHA + 1] = 0.0, 0.0
    fs[S.AE_XOVER_SCALE] = scale
    a_n = -qbar_psf * REF_AREA_FT2 * 3.0 * math.radians(1.0) / 800.0    # 1 deg of alpha
    alpha_update(fs, cv, T, 0.0, 0.0, 0.0, a_n * T, 0.0, 0.0)
    assert fs[S.ALPHA_LF] == pytest.approx(math.radians(1.0))
    return fs[S.ALPHA] / fs[S.ALPHA_LF]


def test_with_relief_the_crossover_rises_with_q_to_its_scale():
    """The thesis's 4 rad/s up to XOVER_Q_PSF, then in proportion to q, at most the scale
    times it; without relief (scale 1) 4 rad/s at every q."""
    base = CROSSOVER_RPS * T
    assert _pull(3000.0, 1.0) == pytest.approx(base)
    assert _pull(XOVER_Q_PSF, 2.0) == pytest.approx(base)
    assert _pull(0.5 * XOVER_Q_PSF, 2.0) == pytest.approx(base)
    assert _pull(1.5 * XOVER_Q_PSF, 2.0) == pytest.approx(1.5 * base)
    assert _pull(3.0 * XOVER_Q_PSF, 2.0) == pytest.approx(2.0 * base)


def test_the_crossover_rises_only_with_relief():
    """A sounding, or the data load's design shear without one: relief, so the scale; the
    thesis's flight software (no sounding, no design shear): 4 rad/s."""
    snd = Mission(sounding_alt_ft=(0.0, 50_000.0), sounding_speed_fps=(10.0, 100.0),
                  sounding_toward_deg=(0.0, 0.0))
    assert FlightSoftware().fs[S.AE_XOVER_SCALE] == 1.0
    assert FlightSoftware(mission=Mission()).fs[S.AE_XOVER_SCALE] == 1.0
    scale = FswConfig().crossover_scale_relieved
    assert scale == 8.0
    assert FlightSoftware(mission=snd).fs[S.AE_XOVER_SCALE] == scale
    assert FlightSoftware(mission=Mission(design_shear_per_kft=30.0)
                          ).fs[S.AE_XOVER_SCALE] == scale
    assert FlightSoftware(FswConfig(crossover_scale_relieved=1.0), snd
                          ).fs[S.AE_XOVER_SCALE] == 1.0


def test_the_rising_crossover_cuts_a_gust_s_load_at_max_q():
    """Run 1,444 of the program's set, seed 14 (its largest load before): a shear at 24.8 s
    that its sounding shows no sign of. With the crossover at 4 rad/s throughout it reaches
    9,329 deg psf; rising with q to 32 rad/s, 7,361, at the same Q_err, and the nozzle at a
    limit for 50 frames against 101 (before the lever arm took the frame's mean angular
    acceleration, 8 rad/s at most: 7,856, 160 frames against 138)."""
    from rt_sim.run.flight import fly_batch
    from rt_sim.studies.dispersions import load_dispersions
    from rt_sim.studies.draws import mc_scenario
    dset = load_dispersions()
    rising, fixed = (fly_batch(mc_scenario("nominal", 14, 1444, dset,
                                           [f"fsw.crossover_scale_relieved={x}"])).summary
                     for x in (FswConfig().crossover_scale_relieved, 1.0))
    assert fixed.max_qalpha_deg_psf > 9_000.0
    assert rising.max_qalpha_deg_psf < 0.85 * fixed.max_qalpha_deg_psf
    assert abs(rising.q_err_psf - fixed.q_err_psf) < 0.5
    assert rising.nozzle_at_limit_frames < fixed.nozzle_at_limit_frames


def test_the_imu_s_reading_is_moved_to_the_cg_with_the_frame_s_mean_angular_acceleration():
    """delta-v is the integral over the frame, so the lever arm's term takes the mean of the
    angular accelerations at the frame's two ends (the rate estimator's ACC_PREV and ACC), not
    the end's alone: the normal-force alpha of a still vehicle whose angular acceleration
    went from 0 to 1 rad/s^2 over the frame is that of 0.5 rad/s^2 times L_imu."""
    qbar, cna, mass, l_imu = 2000.0, 3.0, 800.0, 10.0
    fs, cv = S.new_state(), S.new_cycle_values()
    cv[S.V_QBAR], cv[S.V_CNA], cv[S.V_MASS], cv[S.V_F], cv[S.V_LIMU] = qbar, cna, mass, 1e5, l_imu
    fs[S.HAVE_PATH] = 1.0
    fs[S.ACC_PREV], fs[S.ACC] = 0.0, 1.0
    fs[S.ACC_PREV + 1], fs[S.ACC + 1] = 0.0, 1.0
    alpha_update(fs, cv, T, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    qsc = qbar * REF_AREA_FT2 * cna
    assert fs[S.ALPHA_LF] == pytest.approx(-mass * 0.5 * l_imu / qsc)
    assert fs[S.ALPHA_LF + 1] == pytest.approx(-mass * 0.5 * l_imu / qsc)


def test_the_rate_estimator_keeps_the_cycle_before_s_angular_acceleration():
    from flight_sw.rate_estimator import rate_update
    fs = S.new_state()
    rate_update(fs, T, 0.0, 0.0, 0.01, 0.0, -2.0, 50.0, 1.0)
    first = fs[S.ACC]
    assert first == pytest.approx(50.0 * 0.01)
    fs[S.ALPHA] = 0.02
    rate_update(fs, T, 0.0, 0.0, 0.01, 0.0, -2.0, 50.0, 1.0)
    assert fs[S.ACC_PREV] == first
    assert fs[S.ACC] == pytest.approx(-2.0 * 0.02 + 50.0 * 0.01)


def test_without_a_sounding_the_fast_crossover_cuts_the_model_wind_s_load_without_chatter():
    """The weighed vehicle through the model wind (seed 3) with the program's design shear and
    no sounding: max q-alpha 8,000 deg psf at 4 rad/s, 6,654 rising to 8 rad/s, 5,567 rising
    to 32 (the default), Q_err within 0.2 psf of each other. The nozzle is at a limit for 3
    frames; with the lever arm's end-of-frame angular acceleration the same estimate chatters
    at its rate limit for 627 (docs/gnc.md, "The alpha estimate at the accelerometer's
    speed")."""
    from rt_sim.run.flight import fly_batch
    from rt_sim.scenario import load_scenario
    flown = {x: fly_batch(load_scenario("nominal", {
        "mission.load": "vehicle", "wind.profile": "model", "wind.seed": 3,
        "mission.design_shear_per_kft": 30.0, "fsw.crossover_scale_relieved": x})).summary
        for x in (FswConfig().crossover_scale_relieved, 2.0, 1.0)}
    fast, eight, four = flown.values()
    assert fast.max_qalpha_deg_psf < 0.9 * eight.max_qalpha_deg_psf
    assert eight.max_qalpha_deg_psf < 0.9 * four.max_qalpha_deg_psf
    assert abs(fast.q_err_psf - four.q_err_psf) < 0.5
    assert fast.nozzle_at_limit_frames < 50
