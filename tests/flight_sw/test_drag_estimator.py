"""The adaptive drag model (fsw.drag_model = "adaptive", the default; flight_sw/drag_estimator.py)."""
import math

import numpy as np
import pytest

from flight_sw import vehicle_model as vm
from flight_sw.config import FswConfig, OptionError
from flight_sw.drag_estimator import (LLR_SWITCH, T_SWITCH_MIN_S, DragScaleEstimator,
                                      pressure_fine)
from flight_sw.wind_dol import NO_WIND

NOM = vm.NOMINAL_THRUST_TABLE


def _synthetic(est, thrust_factor=lambda t, burned: 1.0, true_kd=1.0, noise=lambda: 0.0):
    """400 steering cycles from 2 s past the thrust rise into ``est``: thrust the nominal
    motor's times ``thrust_factor(t, fraction burned)``, a q-shaped drag hump ``true_kd`` x the
    stored one, plus ``noise()`` lbf; the mass burned by that thrust. Returns the KD flown
    after each cycle."""
    m = float(NOM[1, 2]) - 1.0
    kd = []
    for k in range(400):
        t = 2.0 + 0.1 * k
        burned = (vm.M0_SLUG - m) / (vm.M0_SLUG - vm.MF_SLUG)
        f = vm.thrust_at_mass(NOM, vm.ISP_S, m) * thrust_factor(t, burned)
        drag = 12000.0 * math.exp(-((t - 28.0) / 9.0) ** 2)
        kd.append(est.update(f - true_kd * drag + noise(), m, drag, t))
        m -= f * 0.1 / (vm.ISP_S * vm.G_FPS2)
    return kd


def test_option_default_adaptive_and_checked():
    assert FswConfig().drag_model == "adaptive"
    assert FswConfig.from_options({"fsw.drag_model": "fixed"}).drag_model == "fixed"
    with pytest.raises(OptionError):
        FswConfig.from_options({"fsw.drag_model": "magic"})


def test_pressure_fine_exact_at_30kft_and_close_to_ussa76():
    # the breakpoints are exact (US 1976): 30 kft 629.66 psf, 15 kft 1194.79 psf
    assert pressure_fine(30000.0, 1.0) == pytest.approx(629.66, rel=1e-3)
    assert pressure_fine(15000.0, 1.0) == pytest.approx(1194.79, rel=1e-3)


def test_filter_separates_drag_from_thrust_level_and_gradient():
    """Synthetic: thrust x1.04 with a 6 % gradient, true drag 0.95 x the stored one."""
    est = DragScaleEstimator()
    _synthetic(est, lambda t, burned: 1.04 * (1 + 0.06 * burned), true_kd=0.95)
    assert est.kd == pytest.approx(0.95, abs=0.003)
    assert est.theta[0] == pytest.approx(1.04, abs=0.003)
    assert est.n_misfits == 0 and est.fallback_t_s is None


def test_a_thrust_shape_the_model_cannot_fit_is_gated_then_the_stored_drag_is_flown():
    """Synthetic: the sawtooth's +-4 % thrust triangle (period 20.6 s), which level + gradient
    cannot follow. Once the misfit persists the filter stops with KD = 1 (the stored drag)
    instead of reading the thrust's shape as drag; a level + gradient thrust, 3 sigma off the
    prior, is no misfit at all."""
    def sawtooth(t, burned):
        phase = ((t - 1.0) % 20.6) / 20.6
        tri = 4.0 * phase - 1.0 if phase < 0.5 else 3.0 - 4.0 * phase      # -1 .. 1 .. -1
        return 1.0 + 0.04 * tri

    est = DragScaleEstimator()
    kd = _synthetic(est, sawtooth)
    assert est.fallback_t_s is not None and est.n_misfits > 5
    assert est.kd == 1.0 and kd[-1] == 1.0
    assert 2.0 < est.fallback_t_s < 30.0, est.fallback_t_s


def test_the_drag_factor_has_no_cliff():
    """Synthetic: drag 1.06-1.15 x the stored one, thrust level. The factor flown follows the
    truth through its prior's 3 sigma (11.2 %: the truth's CA dispersion and the stored CA's
    error together) and on to the dispersions' corners (KD_PLAUSIBLE, 4.5 sigma) without a
    fallback to the stored drag (the former fallback at 9 % turned truth CA x1.1 into +34.7
    psf); beyond, it leans back to the stored drag continuously, reaching it at
    KD_IMPLAUSIBLE."""
    from flight_sw.drag_estimator import KD_IMPLAUSIBLE, KD_PLAUSIBLE, SIGMA_KD
    assert SIGMA_KD == pytest.approx(math.hypot(0.0333, 0.0167), abs=2e-4)
    flown = {}
    for true_kd in (1.06, 1.08, 1.10, 1.12, 1.15, 1.25, 1.40):
        est = DragScaleEstimator()
        _synthetic(est, true_kd=true_kd)
        assert est.fallback_t_s is None, (true_kd, est.theta)
        flown[true_kd] = est.kd
    for true_kd in (1.06, 1.08, 1.10, 1.12, 1.15):
        assert flown[true_kd] == pytest.approx(true_kd, abs=0.02), flown
    assert 1.0 + KD_PLAUSIBLE < 1.25 < 1.0 + KD_IMPLAUSIBLE < 1.40
    assert 1.0 < flown[1.25] < flown[1.15] and flown[1.40] == 1.0, flown


def test_a_stated_thrust_residual_is_not_read_as_drag():
    """The program's motor: a 0.3 % / 4 s residual on its trace. A filter that does not model
    it reads stretches of it as drag; told the motor's reproducibility by the mission data
    load (motor.residual_sigma_pct, motor.hump_sigma_pct) it estimates the residual instead,
    and the drag factor (truly 1 here) wanders less."""
    base = {"propulsion.shape_pct": 0.3, "propulsion.shape_tau_s": 4.0,
            "propulsion.shape_seed": 5, "mission.load": "vehicle"}
    plain = _fly(**base, **{"fsw.residual_hypothesis": False})     # the filter as it was
    told = _fly(**base, **{"mission.residual_sigma_pct": 0.3, "mission.hump_sigma_pct": 0.333})
    wander = {name: float(np.max(np.abs(r.fsw["drag_scale_est"] - 1.0)))
              for name, r in (("plain", plain), ("told", told))}
    assert wander["told"] < 0.7 * wander["plain"], wander
    assert abs(told.summary["q_err_psf"]) < abs(plain.summary["q_err_psf"])


@pytest.mark.slow
def test_the_sawtooth_flies_with_the_thesis_estimator_accuracy():
    """The thesis's own variable-thrust profile (Table 4-2 run 9: -0.40 % thrust, 0.034 %
    mass): without the gate the filter read its shape as drag (KD 0.41, thrust -8.6 %, Q at
    burnout +318 psf). With it the flight falls back to the stored drag, and estimates as the
    thesis's estimator does."""
    rec = _fly(**{"propulsion.profile": "sawtooth"})
    kd = rec.fsw["drag_scale_est"]
    assert kd[-1] == 1.0 and np.any(kd != 1.0)          # it estimated, then fell back
    assert abs(rec.summary["thrust_est_max_err_pct"]) < 0.6, rec.summary
    assert abs(rec.summary["mass_est_max_err_pct"]) < 0.1, rec.summary
    # the miss left is the predictor's, holding the thrust ratio of the moment (issue 14):
    # +43 psf (+38 with the thesis's phase changes); +318 without the gate
    assert abs(rec.summary["q_err_psf"]) < 50.0, rec.summary


def _fly(**sets):
    from rt_sim.run.flight import fly_batch
    from rt_sim.scenario import load_scenario
    return fly_batch(load_scenario("nominal", sets))


@pytest.mark.slow
def test_adaptive_drag_recovers_the_ca_error_row_and_is_deterministic():
    fixed = _fly(**{"fsw.ca_scale": 1.05, "fsw.drag_model": "fixed"}).summary["q_err_psf"]
    a = _fly(**{"fsw.ca_scale": 1.05, "fsw.drag_model": "adaptive"})
    b = _fly(**{"fsw.ca_scale": 1.05, "fsw.drag_model": "adaptive"})
    assert abs(a.summary["q_err_psf"]) < 10.0 < abs(fixed)
    assert np.array_equal(a.truth, b.truth)
    # the factor the flight software flew, in its telemetry: the truth is 1 / 1.05 = 0.952
    kd = a.fsw["drag_scale_est"]
    assert kd[0] == 1.0 and kd[-1] == pytest.approx(1.0 / 1.05, abs=0.005)


def test_pressure_table_is_us76_at_every_breakpoint():
    """The flight software's fine back-pressure table against the plant's USSA-76 (the flight
    software never imports the plant; the test holds the two in step)."""
    from flight_sw.drag_estimator import PRESS_SCALE_HEIGHT_VS_ALT
    from rt_sim.plant.atmosphere import atmosphere
    for h in PRESS_SCALE_HEIGHT_VS_ALT[:, 0]:
        assert pressure_fine(h, 1.0) == pytest.approx(atmosphere(h)[1], rel=2e-4), h
    # and between breakpoints it stays far closer than Eq. 4.5's single scale height
    for h in (12_500.0, 47_500.0, 67_500.0):
        p_true = atmosphere(h)[1]
        assert abs(pressure_fine(h, 1.0) - p_true) < 0.01 * p_true


def test_the_mean_thrust_ratio_of_a_level_motor_is_its_level():
    """average_thrust_ratio_on is the burn's time-average KB: the nominal time to burn down to
    the mass over the time taken (the hot motor's shorter rise costs it 0.5 %)."""
    from rt_sim.plant.thrust import scaled_profile, thrust_mass_at    # test only: truth
    for t in (0.5, 1.0, 20.0, 40.0):                 # the nominal table inverts itself
        _f, m = thrust_mass_at(vm.NOMINAL_THRUST_TABLE, t)
        assert vm.time_at_mass(NOM, vm.ISP_S, m) == pytest.approx(t, abs=1e-9)
        assert t < 2.0 or vm.average_thrust_ratio_on(NOM, vm.ISP_S, t, m) == pytest.approx(
            1.0, abs=1e-9)
    for kb in (0.9, 1.1):
        tab = scaled_profile(kb)
        for t in (15.0, 30.0):
            _f, m = thrust_mass_at(tab, t)
            assert vm.average_thrust_ratio_on(NOM, vm.ISP_S, t, m) == pytest.approx(kb, rel=0.01)


ADAPTIVE = {"fsw.thrust_trend": "adaptive"}
HOLD = {"fsw.thrust_trend": "hold"}
GRADIENT10 = {"propulsion.profile": "gradient", "propulsion.gradient_pct": 10.0}
# the trend modes compared on their own: the load relief for an unseen shear pinned off (its
# default), which takes the held ratio's largest loads down too (fsw.design_shear_per_kft)
NO_RELIEF = {"fsw.design_shear_per_kft": 0.0}


def test_the_predictor_flies_the_mean_ratio_once_thrust_is_not_level_plus_gradient():
    """fsw.thrust_trend=adaptive: the sawtooth trips the drag filter's model check, and the
    predictor then flies the burn's mean ratio instead of the ratio of the moment (the thesis's
    hold): a smaller miss and a smaller load. A motor the model fits flies as held."""
    held = _fly(**{"propulsion.profile": "sawtooth"}, **HOLD, **NO_RELIEF)
    mean = _fly(**{"propulsion.profile": "sawtooth"}, **ADAPTIVE, **NO_RELIEF)
    assert abs(mean.summary["q_err_psf"]) < abs(held.summary["q_err_psf"]) - 5.0
    assert mean.summary["max_qalpha_deg_psf"] < 12_000.0 < held.summary["max_qalpha_deg_psf"]
    for sets in ({}, GRADIENT10):
        a, h = _fly(**sets, **ADAPTIVE), _fly(**sets, **HOLD)
        assert a.summary["q_err_psf"] == h.summary["q_err_psf"]
        assert np.array_equal(a.fsw["kb"], h.fsw["kb"], equal_nan=True)


def test_the_trend_flown_is_a_motors_gradient_while_the_model_fits():
    """ThrustMassEstimate.trend: KG faded in above the filter's reading of a level motor and
    out beyond any motor's gradient, and 0 once the model does not fit."""
    from flight_sw.thrust_mass import KG_PLAUSIBLE, KG_RESOLUTION, ThrustMassEstimate

    def trend(kg, misfit=False):
        return ThrustMassEstimate(1e5, 100.0, kg=kg, misfit=misfit).trend

    lo, hi = KG_RESOLUTION
    assert trend(0.5 * lo) == 0.0 and trend(-0.5 * lo) == 0.0
    assert trend(0.5 * (lo + hi)) == pytest.approx(0.25 * (lo + hi))
    for kg in (hi, 0.10, -0.10, KG_PLAUSIBLE[0]):
        assert trend(kg) == kg
    assert trend(0.5 * sum(KG_PLAUSIBLE)) == pytest.approx(0.25 * sum(KG_PLAUSIBLE))
    assert trend(-0.31) == 0.0                        # the sawtooth's early reading
    assert trend(0.10, misfit=True) == 0.0
    assert 0.0 <= trend(0.02) <= 0.02 and trend(0.025) > trend(0.02)


def test_the_kick_is_retargeted_from_the_pitchovers_level_to_the_estimates():
    from flight_sw.launch import T_RETARGET_S, X_RETARGET, retarget_level
    t0, t1 = T_RETARGET_S
    assert retarget_level(t0, 1.0, 1.02, 0.1, 0.2) == 1.0
    full = 1.02 + 0.1 * (X_RETARGET - 0.2)
    assert retarget_level(t1, 1.0, 1.02, 0.1, 0.2) == pytest.approx(full)
    assert retarget_level(11.0, 1.0, 1.02, 0.1, 0.2) == pytest.approx(full)
    assert retarget_level(0.5 * (t0 + t1), 1.0, 1.02, 0.1, 0.2) == pytest.approx(
        0.5 * (1.0 + full))
    assert retarget_level(t1, 1.0, 1.0, 0.0, 0.2) == 1.0      # a level motor: as pitched over


def test_the_estimated_gradient_is_flown_and_the_kick_retargeted_for_it():
    """fsw.thrust_trend=estimated (the default) on the 10 % gradient: the kick ends steeper than
    it was targeted at the pitchover, steering does not bend the path at 13-15 s, and Q lands
    where the held ratio misses by ~13 psf."""
    est, held = _fly(**GRADIENT10, **NO_RELIEF), _fly(**GRADIENT10, **ADAPTIVE, **NO_RELIEF)
    assert abs(est.summary["q_err_psf"]) < 3.0 < held.summary["q_err_psf"] - 8.0
    assert est.summary["max_qalpha_deg_psf"] < 0.7 * held.summary["max_qalpha_deg_psf"]
    t, gamma = est.fsw["t_s"], est.fsw["gamma_rad"]
    at12 = np.searchsorted(t, 12.0)
    assert math.degrees(gamma[at12] - held.fsw["gamma_rad"][at12]) > 2.0
    # the steering's first 3 s ask little more of the path than the kick left it (the
    # gradient flown from 12 s on a kick not re-targeted asked 8.3 deg at 14 s)
    steer = (t >= 12.0) & (t <= 15.0)
    assert np.nanmax(np.abs(est.fsw["alpha_cmd_rad"][steer])) < math.radians(5.0)


def test_the_sawtooths_early_gradient_is_not_flown():
    """The sawtooth's falling thrust reads KG ~ -0.3 through 6-13 s, beyond any motor's: the
    predictor does not fly it (flown, the head wind reached 19,000 deg psf)."""
    saw = {"propulsion.profile": "sawtooth", "wind.profile": "thesis99",
           "wind.direction": "head"}
    est = _fly(**saw)
    assert est.summary["max_qalpha_deg_psf"] < 10_000.0
    assert est.summary["nozzle_at_limit_frames"] == 0


def test_a_forecast_without_thrust_ends():
    """A thrust estimate of zero makes Eq. A.7's times run to 1e13 s; the forecast stops at
    MAX_FORECAST_S instead of integrating them (a warm-up's synthetic frames once hung the
    first compile this way)."""
    from flight_sw.predictor import MAX_FORECAST_S, RK4, predict_burnout, scaled_table
    tab = scaled_table(vm.NOMINAL_THRUST_TABLE, 700.0, 0.0, 0.0, vm.ISP_S)
    assert tab[-1, 0] > 1e9
    v, _g, h, q = predict_burnout(1500.0, 1.2, 20_000.0, 700.0, tab, 0.1, RK4, 1.0, 1.0, NO_WIND,
                              vm.ISP_S)
    assert math.isfinite(v) and math.isfinite(h) and math.isfinite(q)
    assert MAX_FORECAST_S > 2 * vm.NOMINAL_THRUST_TABLE[-1, 0]


def _residual_flight(seed, residual_hypothesis, sigma=0.01, true_kd=1.05):
    """Synthetic: thrust with a Gauss-Markov residual of ``sigma`` over 10 s (the stress set's
    shape), drag ``true_kd`` x the stored one, 100 lbf of noise; the filter told nothing of the
    residual (no data load)."""
    rng = np.random.default_rng(seed)
    phi = math.exp(-0.1 / 10.0)
    e = rng.normal(0.0, sigma)

    def residual(t, burned):
        nonlocal e
        e = phi * e + rng.normal(0.0, sigma * math.sqrt(1.0 - phi * phi))
        return 1.0 + e

    est = DragScaleEstimator(residual_hypothesis=residual_hypothesis)
    _synthetic(est, residual, true_kd, noise=lambda: rng.normal(0.0, 100.0))
    return est


def test_a_residual_nobody_stated_is_found_and_not_read_as_drag():
    """Without a data load the filter is level + gradient + drag. A motor with a 1 % / 10 s
    residual makes the second hypothesis (a filter that models one) far likelier within
    seconds; it is taken once it may be (the kick's end and the model check's window after it:
    six seeds of seven at that first cycle, one 1.3 s later), and flown, it reads less of the
    residual as drag than the first does."""
    off = [abs(_residual_flight(s, False).kd - 1.05) for s in range(7)]
    on = [_residual_flight(s, True) for s in range(7)]
    taken = [e.switch_t_s for e in on]
    assert all(T_SWITCH_MIN_S <= t < T_SWITCH_MIN_S + 2.0 for t in taken), taken
    assert sum(t < T_SWITCH_MIN_S + 0.05 for t in taken) >= 5, taken
    err_on = [abs(e.kd - 1.05) for e in on]
    assert np.sqrt(np.mean(np.square(err_on))) < 0.6 * np.sqrt(np.mean(np.square(off))), \
        (err_on, off)


def test_without_a_residual_the_second_hypothesis_is_never_taken():
    """The thesis's motors (level + gradient, no residual) keep the first filter: the same
    drag factor as with the second hypothesis off, to the bit."""
    for seed in range(4):
        on, off = _residual_flight(seed, True, sigma=0.0), _residual_flight(seed, False, sigma=0.0)
        assert on.switch_t_s is None
        assert on.kd == off.kd and on.kd == pytest.approx(1.05, abs=0.005)


def _fly_keeping_state(scn):
    """A batch flight, and the flight software's state at its end."""
    from rt_sim.run.flight import fly_batch_with_fsw
    rec, fsw = fly_batch_with_fsw(scn)
    return rec, fsw.fs


def test_the_sawtooth_meets_the_model_check_before_the_second_hypothesis():
    """The sawtooth is neither model's, but the second fits it better: 100 times likelier at
    3.5 s. Taken then (no T_SWITCH_MIN_S), it was flown until the first filter's check fell
    back at 13.4 s and its forecast of a longer burn cost the thesis's sawtooth rows up to
    3,600 deg psf. Now the check comes first, and the flight is the one flown without the
    second hypothesis, to the bit."""
    from flight_sw import state as S
    from rt_sim.scenario import load_scenario
    wind = ["wind.profile=thesis99", "wind.direction=head"]
    on, fs = _fly_keeping_state(load_scenario("sawtooth", wind))
    off, _ = _fly_keeping_state(load_scenario("sawtooth", wind + ["fsw.residual_hypothesis=false"]))
    assert fs[S.DE_ALT_ON] == 1.0 and fs[S.DE_LLR] > LLR_SWITCH    # the evidence was in ...
    assert fs[S.DE_FALLBACK_T] < T_SWITCH_MIN_S                      # ... before the check fell back
    assert math.isnan(fs[S.DE_SWITCH_T])
    assert np.array_equal(on.truth, off.truth)


def test_the_stress_sets_run_139_takes_the_second_hypothesis_after_the_kick():
    """The stress set's run 139 (no data load, a 1 % / 10 s thrust shape) found the second
    hypothesis likelier at 11.7 s, just before the kick ends. Taken at once, its KD and KG
    stepped the kick's target and control was lost (Q_err +1,095 psf, 186,000 deg psf). Now it
    is taken at 14 s, faded in over SWITCH_FADE_S, and lands 18 psf closer than the first
    filter alone (+35.4 against +53.9)."""
    from flight_sw import state as S
    from rt_sim.studies.dispersions import default_dispersions_path, load_dispersions
    from rt_sim.studies.draws import mc_scenario
    dset = load_dispersions(default_dispersions_path().with_name("dispersions_stress.toml"))
    on, fs = _fly_keeping_state(mc_scenario("nominal", 11, 139, dset, [], None))
    off, _ = _fly_keeping_state(mc_scenario("nominal", 11, 139, dset,
                                            ["fsw.residual_hypothesis=false"], None))
    assert T_SWITCH_MIN_S <= fs[S.DE_SWITCH_T] < T_SWITCH_MIN_S + 0.15
    assert on.summary.max_qalpha_deg_psf < 15_000.0, on.summary
    assert abs(on.summary.q_err_psf) < abs(off.summary.q_err_psf) - 10.0, (on.summary,
                                                                         off.summary)
