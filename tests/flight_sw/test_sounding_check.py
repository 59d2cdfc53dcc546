"""The sounding checked in flight (flight_sw/sounding_check.py, fsw.sounding_check_z): a
sounding the wind measured in flight contradicts is flown times the factor the flight
measured, before the kick ends; a right one is left as loaded."""
import math

import pytest

from rt_sim.run.flight import fly_batch
from rt_sim.scenario import load_scenario

HEAD_SOUNDING = ("fsw.wind_dol=thesis99", "fsw.wind_dol_direction=head")
OFF = "fsw.sounding_check_z=0"


def test_a_head_wind_sounding_on_a_tail_wind_day_is_flown_reversed(flight):
    """thesis99 loaded as a head wind, the day's is the same profile as a tail wind: trusted,
    the flight lands 84 psf low; checked, the factor is -1 before the kick ends and the
    flight lands as if the sounding had been right."""
    checked = flight("tailwind", *HEAD_SOUNDING)
    trusted = flight("tailwind", *HEAD_SOUNDING, OFF)
    right = flight("tailwind", "fsw.wind_dol=thesis99", "fsw.wind_dol_direction=tail")
    assert trusted.summary["q_err_psf"] < -50.0
    assert checked.summary["sounding_factor"] == pytest.approx(-1.0, abs=0.05)
    assert checked.summary["t_sounding_factor_s"] < 12.0
    assert abs(checked.summary["q_err_psf"]) < 3.0
    assert abs(checked.summary["q_err_psf"] - right.summary["q_err_psf"]) < 2.0
    assert checked.summary["max_qalpha_deg_psf"] < 9_000.0
    # the factor is the telemetry's: 1 until the check, the factor from then on
    f, t = checked.fsw["sounding_factor"], checked.fsw["t_s"]
    assert (f[t < checked.summary["t_sounding_factor_s"] - 1e-9] == 1.0).all()
    assert f[-1] == checked.summary["sounding_factor"]
    assert "t_sounding_factor_s" not in trusted.summary
    assert trusted.summary["sounding_factor"] == 1.0


def test_the_correction_from_the_kicks_path_stays_within_the_nozzles_reach(flight):
    """With the 90 % motor the reversed sounding's correction asked 11 deg of alpha at q 700
    psf right after the kick, 35 % of the nozzle's travel to trim, and the vehicle tumbled
    (+650 psf, 108,761 deg psf). Held to a quarter of the travel, it lands within 3 psf, in
    every launch angle."""
    for angle in (62, 90, 118):
        rec = flight("thrust90", *HEAD_SOUNDING, "wind.profile=thesis99",
                     "wind.direction=tail", f"launch.angle_deg={angle}")
        assert rec.summary["sounding_factor"] == pytest.approx(-1.0, abs=0.05)
        assert rec.summary["outcome"] == "ok"
        assert abs(rec.summary["q_err_psf"]) < 3.0
        assert rec.summary["max_qalpha_deg_psf"] < 9_000.0


def test_a_sounding_on_a_calm_day_is_flown_as_none_of_it(flight):
    checked = flight("nominal", *HEAD_SOUNDING)
    trusted = flight("nominal", *HEAD_SOUNDING, OFF)
    assert trusted.summary["q_err_psf"] < -6.0
    assert checked.summary["sounding_factor"] == pytest.approx(0.0, abs=0.05)
    assert abs(checked.summary["q_err_psf"]) < 3.0


def test_a_right_sounding_is_flown_as_loaded(flight):
    """The day's wind is the sounding's (and 20 % over it): the check leaves it alone, and
    the flight is the flight without the check, bit for bit."""
    for sets in ((), ("wind.scale=1.2",)):
        checked = flight("headwind", *sets, *HEAD_SOUNDING)
        trusted = flight("headwind", *sets, *HEAD_SOUNDING, OFF)
        assert checked.summary["sounding_factor"] == 1.0
        assert "t_sounding_factor_s" not in checked.summary
        assert checked.summary["q_err_psf"] == trusted.summary["q_err_psf"]
        assert checked.summary["max_qalpha_deg_psf"] == trusted.summary["max_qalpha_deg_psf"]


def test_without_a_sounding_there_is_nothing_to_check(flight):
    rec = flight("headwind")
    assert "sounding_factor" not in rec.summary and "sounding_factor" not in rec.fsw


def test_a_data_loads_wrong_sounding_is_caught_as_the_kick_flies(tmp_path):
    """A user's data load with a constant 200 ft/s head wind, over a calm day: trusted, its
    kick is targeted 10 deg off and the flight lands 60 psf low; checked, the factor is 0 by
    about 6 s (q 150 psf, where the wind estimate starts) and the flight lands within 5."""
    path = tmp_path / "m.toml"
    path.write_text('format = "rtsim-mission 1"\n[vehicle]\nburnout_weight_lb = 12675.0\n'
                    'propellant_weight_lb = 15225.0\n[motor]\nisp_s = 280.0\n'
                    '[relief]\ndesign_shear_per_kft = 30.0\n[sounding]\n'
                    'alt_ft = [0.0, 100000.0]\nspeed_fps = [200.0, 200.0]\n'
                    'toward_deg = [180.0, 180.0]\n')
    checked = fly_batch(load_scenario("nominal"), str(path))
    trusted = fly_batch(load_scenario("nominal", [OFF]), str(path))
    assert trusted.summary.q_err_psf < -40.0
    assert checked.summary.sounding_factor == pytest.approx(0.0, abs=0.05)
    assert 5.0 < checked.summary.t_sounding_factor_s < 8.0
    assert abs(checked.summary.q_err_psf) < 5.0
    assert checked.summary.max_qalpha_deg_psf < 9_000.0
    assert math.isfinite(checked.summary.q_burnout_psf)
