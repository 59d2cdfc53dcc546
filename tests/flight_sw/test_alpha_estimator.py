"""The angle-of-attack estimator (flight_sw/alpha_estimator.py): its crossover, which rises
with q under load relief."""
from __future__ import annotations

import math

import pytest

from flight_sw import state as S
from flight_sw.alpha_estimator import CROSSOVER_RPS, XOVER_Q_PSF, alpha_update
from flight_sw.config import FswConfig
from flight_sw.core import FlightSoftware
from flight_sw.mission import Mission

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
    from flight_sw.vehicle_model import REF_AREA_FT2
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
    assert _pull(800.0, 2.0) == pytest.approx(base)
    assert _pull(1.5 * XOVER_Q_PSF, 2.0) == pytest.approx(1.5 * base)
    assert _pull(3.0 * XOVER_Q_PSF, 2.0) == pytest.approx(2.0 * base)


def test_the_crossover_rises_only_with_relief():
    """A sounding, or the data load's design shear without one: relief, so the scale; the
    thesis's flight software (no sounding, no design shear): 4 rad/s."""
    snd = Mission(sounding_alt_ft=(0.0, 50_000.0), sounding_speed_fps=(10.0, 100.0),
                  sounding_toward_deg=(0.0, 0.0))
    assert FlightSoftware().fs[S.AE_XOVER_SCALE] == 1.0
    assert FlightSoftware(mission=Mission()).fs[S.AE_XOVER_SCALE] == 1.0
    assert FlightSoftware(mission=snd).fs[S.AE_XOVER_SCALE] == 2.0
    assert FlightSoftware(mission=Mission(design_shear_per_kft=30.0)
                          ).fs[S.AE_XOVER_SCALE] == 2.0
    assert FlightSoftware(FswConfig(crossover_scale_relieved=1.0), snd
                          ).fs[S.AE_XOVER_SCALE] == 1.0


def test_the_rising_crossover_cuts_a_gust_s_load_at_max_q():
    """Run 1,444 of the program's set, seed 14 (its largest load before): a shear at 24.8 s
    that its sounding shows no sign of. With the crossover at 4 rad/s throughout it reaches
    9,611 deg psf; rising with q, 7,856, at the same Q_err, and the nozzle at a limit for
    160 frames against 138 (the normal-force route's cycling at low q is what the rise with q
    keeps out: 8 rad/s from the kick's end had it at its stops at 12-16 s). Before the
    sounding carried the day's pressure: 10,435 and 7,991."""
    from rt_sim.run.flight import fly_batch
    from rt_sim.studies.dispersions import load_dispersions
    from rt_sim.studies.draws import mc_scenario
    dset = load_dispersions()
    rising, fixed = (fly_batch(mc_scenario("nominal", 14, 1444, dset,
                                           [f"fsw.crossover_scale_relieved={x}"])).summary
                     for x in (2.0, 1.0))
    assert fixed.max_qalpha_deg_psf > 9_500.0
    assert rising.max_qalpha_deg_psf < 0.85 * fixed.max_qalpha_deg_psf
    assert abs(rising.q_err_psf - fixed.q_err_psf) < 0.5
    assert rising.nozzle_at_limit_frames < 1.25 * fixed.nozzle_at_limit_frames
