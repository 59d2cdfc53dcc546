"""The mission data load (flight_sw/mission.py, docs/MISSION.md): read, checked, flown."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from flight_sw import state as S
from flight_sw import vehicle_model as vm
from flight_sw.core import FlightSoftware
from flight_sw.mission import (FORMAT, MISSION_ENV, Mission, MissionError, mission_fields,
                               parse_mission, read_mission)
from rt_sim.plant.model import build_truth_model
from rt_sim.plant.thrust import impulse_lbf_s, motor_modes, nominal_profile
from rt_sim.run.flight import fly_batch
from rt_sim.run.fsw_process import fsw_command
from rt_sim.run.mission_load import mission_for
from rt_sim.scenario import load_scenario

GOOD = f"""format = "{FORMAT}"
name = "test vehicle"

[vehicle]
burnout_weight_lb = 12800.0
propellant_weight_lb = 15200.0

[motor]
isp_s = 281.0

[motor.trace]
t_s = [0.0, 1.0, 20.0, 42.0, 43.0]
thrust_lbf = [0.0, 100000.0, 101000.0, 99000.0, 0.0]

[sounding]
alt_ft = [0.0, 10000.0, 30000.0, 60000.0]
speed_fps = [10.0, 80.0, 200.0, 60.0]
toward_deg = [180.0, 170.0, 160.0, 200.0]
"""


def test_a_load_reads_back_equal_from_its_own_file(tmp_path):
    m = parse_mission(GOOD.replace('isp_s = 281.0', 'isp_s = 281.0\nburn_rate_scale = 1.0'))
    path = tmp_path / "m.toml"
    path.write_text(m.to_toml())
    assert read_mission(path) == m
    assert m.has_sounding() and len(m.trace_t_s) == 5


def test_the_motor_of_a_trace_burns_the_weighed_propellant_at_the_lot_isp():
    m = parse_mission(GOOD)
    tab, isp, level = m.motor()
    assert isp == 281.0
    assert tab[0, 2] * vm.G_FPS2 == pytest.approx(12800.0 + 15200.0, rel=1e-12)
    assert tab[-1, 2] * vm.G_FPS2 == pytest.approx(12800.0, rel=1e-12)
    seg_impulse = 0.5 * (tab[1:, 1] + tab[:-1, 1]) * np.diff(tab[:, 0])
    np.testing.assert_allclose(-np.diff(tab[:, 2]) * isp * vm.G_FPS2, seg_impulse, rtol=1e-9)
    assert 0.95 < level < 1.05


def test_a_burn_rate_scales_the_nominal_motor_as_eq_a6_a7():
    m = Mission(burn_rate_scale=1.05)
    tab, isp, level = m.motor()
    nom = vm.NOMINAL_THRUST_TABLE
    np.testing.assert_allclose(tab[:, 0], nom[:, 0] / 1.05)
    np.testing.assert_allclose(tab[:, 1], nom[:, 1] * 1.05)
    np.testing.assert_allclose(tab[:, 2], nom[:, 2], rtol=1e-12)
    assert level == pytest.approx(1.05)


def test_the_nominal_load_is_the_stored_nominal_motor_exactly():
    tab, isp, level = Mission().motor()
    assert tab is vm.NOMINAL_THRUST_TABLE and isp == vm.ISP_S and level == 1.0
    fsw = FlightSoftware(None, Mission())
    assert np.array_equal(vm.motor_table(fsw.fs), vm.NOMINAL_THRUST_TABLE)


def test_a_nominal_data_load_flies_bit_identical_to_none(tmp_path):
    path = tmp_path / "nominal.toml"
    path.write_text(Mission().to_toml())
    scn = load_scenario("nominal", ["run.stop_s=15"])
    a, b = fly_batch(scn), fly_batch(scn, str(path))
    assert np.array_equal(a.truth, b.truth)


def test_the_data_load_takes_out_what_a_weighed_vehicle_knows():
    """Dry mass +1 % (3 sigma): 25 psf unknown, a few psf weighed (docs/MISSION.md)."""
    unknown = fly_batch(load_scenario("nominal", ["mass.dry_scale=1.01"])).summary.q_err_psf
    known = fly_batch(load_scenario("nominal", ["mass.dry_scale=1.01",
                                                "mission.load=vehicle"])).summary.q_err_psf
    assert abs(unknown) > 20.0
    assert abs(known) < 5.0


def test_a_vehicle_load_is_the_truth_off_by_its_knowledge_errors():
    scn = load_scenario("nominal", ["mission.load=vehicle", "mass.dry_scale=1.01",
                                    "propulsion.isp_scale=1.003", "mission.isp_error_pct=0.1",
                                    "mission.burnout_weight_error_pct=-0.1",
                                    "propulsion.sliver_pct=0.1"])
    model = build_truth_model(scn)
    m = mission_for(scn, model)
    assert m.isp_s == pytest.approx(280.0 * 1.003 * 1.001)
    mf_truth = vm.MF_SLUG * 1.01 * vm.G_FPS2      # the sliver is not in the weighed dry mass
    assert m.burnout_weight_lb == pytest.approx(mf_truth * 0.999, rel=1e-9)
    assert not m.has_sounding()


def test_a_measured_sounding_is_the_truth_wind_plus_its_change():
    base = ["mission.load=vehicle", "mission.sounding=measured", "wind.profile=thesis99",
            "wind.direction=head"]
    exact = mission_for(s := load_scenario("nominal", base + ["mission.sounding_change=0"]),
                        build_truth_model(s))
    i = exact.sounding_alt_ft.index(30000.0)
    assert exact.sounding_speed_fps[i] == pytest.approx(265.0)
    assert exact.sounding_toward_deg[i] == pytest.approx(180.0)
    changed = mission_for(s := load_scenario("nominal", base), build_truth_model(s))
    diff = np.array(changed.sounding_speed_fps) - np.array(exact.sounding_speed_fps)
    assert 1.0 < np.abs(diff).max() < 80.0


BAD = [
    ("isp_s = 281.0", "", ":8: motor.isp_s: missing"),  # the line of its table
    ("isp_s = 281.0", "isp_s = \"hot\"", ":9: motor.isp_s: must be a number"),
    ("isp_s = 281.0", "isp_s = 900.0", ":9: motor.isp_s: 900 s is out of range"),
    ("isp_s = 281.0", "isp_s = 281.0\nisp_vac = 3", ":10: motor.isp_vac: unknown field"),
    ("20.0, 42.0", "20.0, 19.0", "motor.trace.t_s: row 4: 19 s is not after 20 s"),
    ("101000.0, 99000.0", "101000.0, -5.0", "motor.trace.thrust_lbf: row 4: -5 lbf is negative"),
    ("100000.0, 101000.0, 99000.0", "50000.0, 50000.0, 50000.0",
     "motor.trace.thrust_lbf: the trace's impulse"),
    ("alt_ft = [0.0, 10000.0, 30000.0", "alt_ft = [0.0, 10000.0, 5000.0",
     "sounding.alt_ft: row 3: 5000 ft is not above 10000 ft"),
    ("toward_deg = [180.0, 170.0, 160.0, 200.0]\n", "", "sounding.toward_deg: missing"),
    (f'format = "{FORMAT}"', 'format = "rtsim-mission 9"', ":1: format: must be"),
    ("toward_deg = [180.0, 170.0, 160.0, 200.0]\n",
     "toward_deg = [180.0, 170.0, 160.0, 200.0]\npressure_psf = [2116.2, 1455.6, 1500.0, 151.0]\n",
     ":19: sounding.pressure_psf: row 3: 1500 psf is not below 1455.6 psf"),
    ("toward_deg = [180.0, 170.0, 160.0, 200.0]\n",
     "toward_deg = [180.0, 170.0, 160.0, 200.0]\npressure_psf = [2116.2, 0.0, -1.0, 151.0]\n",
     ":19: sounding.pressure_psf: row 2: 0 psf is out of range (0, 2500]"),
    ("toward_deg = [180.0, 170.0, 160.0, 200.0]\n",
     "toward_deg = [180.0, 170.0, 160.0, 200.0]\npressure_psf = [2116.2, 1455.6, 629.7]\n",
     ":19: sounding.pressure_psf: 3 rows; sounding.alt_ft has 4"),
    ("alt_ft = [0.0, 10000.0, 30000.0, 60000.0]\nspeed_fps = [10.0, 80.0, 200.0, 60.0]\n"
     "toward_deg = [180.0, 170.0, 160.0, 200.0]\n", "pressure_psf = [2116.2, 1455.6]\n",
     "sounding.alt_ft: missing"),
    ("isp_s = 281.0", "isp_s = 281.0\n\n[relief]\ndesign_shear_per_kft = 300.0",
     ":12: relief.design_shear_per_kft: 300 ft/s per kft is out of range [0, 200]"),
    ("isp_s = 281.0", "isp_s = 281.0\n\n[relief]\ndesign_shear_per_kft = \"high\"",
     ":12: relief.design_shear_per_kft: must be a number"),
]


@pytest.mark.parametrize("old,new,message", BAD)
def test_a_bad_field_is_refused_naming_file_line_and_field(tmp_path, old, new, message):
    assert old in GOOD
    path = tmp_path / "bad.toml"
    path.write_text(GOOD.replace(old, new, 1))
    with pytest.raises(MissionError) as err:
        read_mission(path)
    text = str(err.value)
    assert text.startswith(str(path)) and message in text and "\n" not in text


def test_the_flight_software_process_refuses_a_bad_load_before_it_connects(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(GOOD.replace("isp_s = 281.0", "isp_s = 900.0"))
    out = subprocess.run([sys.executable, "-m", "flight_sw", "--run-id", "r",
                          "--connect", "tcp/127.0.0.1:9", "--mission", str(path)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2
    assert f"{path}:9: motor.isp_s: 900 s is out of range" in out.stderr


def test_rtsim_hands_the_load_to_the_flight_software_it_starts():
    scn = load_scenario("nominal")
    argv = fsw_command("builtin", scn, "r1", "tcp/127.0.0.1:1", "id", mission_file="/x/m.toml")
    assert argv[argv.index("--mission") + 1] == "/x/m.toml"
    own = fsw_command("my_fsw --load {mission_file}", scn, "r1", "tcp/127.0.0.1:1", "id",
                      mission_file="/x/m.toml")
    assert own == ["my_fsw", "--load", "/x/m.toml"]
    assert MISSION_ENV == "RTSIM_MISSION_FILE"


def test_every_field_is_in_the_document():
    from pathlib import Path
    doc = (Path(__file__).resolve().parents[2] / "docs" / "MISSION.md").read_text()
    for key, _unit, _what in mission_fields():
        assert f"`{key}`" in doc, key


def test_motor_modes_keep_the_impulse_and_a_sliver_stays_on_board():
    nom = nominal_profile()
    for kw in ({"progressivity_pct": 2.0}, {"hump_pct": -1.0}):
        tab = motor_modes(nom, **kw)
        assert impulse_lbf_s(tab) == pytest.approx(impulse_lbf_s(nom), rel=1e-12)
        assert tab[-1, 2] == nom[-1, 2]
    sl = motor_modes(nom, sliver_pct=0.2)
    assert impulse_lbf_s(sl) == pytest.approx(0.998 * impulse_lbf_s(nom), rel=1e-12)
    prop = nom[0, 2] - nom[-1, 2]
    assert sl[-1, 2] == pytest.approx(nom[-1, 2] + 0.002 * prop, rel=1e-9)
    assert S.MOTOR_ROWS >= len(sl)


# ------------------------------------------------------------------ load relief (a sounding)
def _relief(wtab, qbar, alt_ft, gamma_deg, lead_s=None):
    import math as _m
    from flight_sw.core import relief_limit
    from flight_sw.core import relief_lag_s
    fs = FlightSoftware().fs
    if lead_s is not None:
        fs[S.AC_FF_LEAD] = lead_s
        fs[S.AC_RELIEF_LAG] = relief_lag_s(wtab, lead_s)   # as a flight with this sounding has it
    return relief_limit(fs, wtab, qbar, alt_ft, _m.radians(gamma_deg))


@pytest.mark.parametrize("lead_s", [0.0, 0.25])
def test_relief_leaves_the_command_what_the_sounding_s_shears_leave_of_the_budget(lead_s):
    from flight_sw.core import RELIEF_LAG_LED_S, RELIEF_LAG_S
    lag_s = RELIEF_LAG_LED_S[-1][1] if lead_s > 0.0 else RELIEF_LAG_S   # levels 1,000 ft+ apart

    from flight_sw.config import FswConfig
    budget = FswConfig().qalpha_budget_deg_psf
    assert budget < FswConfig().qalpha_limit_deg_psf

    def relief(*a):
        return _relief(*a, lead_s=lead_s)
    calm = np.array([[0.0, 0.0, 0.0], [100_000.0, 0.0, 0.0]])
    assert relief(calm, 2000.0, 30_000.0, 60.0) == budget        # the budget, not the limit
    # 50 ft/s of cross wind gained over 1,000 ft just ahead: a 50 / 1000 /s shear
    shear = np.array([[0.0, 0.0, 0.0], [30_500.0, 0.0, 0.0], [31_500.0, 0.0, 50.0],
                      [100_000.0, 0.0, 50.0]])
    transient_deg = np.degrees(lag_s * 0.05 * np.sin(np.radians(60.0)))
    assert relief(shear, 2000.0, 30_000.0, 60.0) == pytest.approx(
        budget - 2000.0 * transient_deg)
    assert relief(shear, 2000.0, 40_000.0, 60.0) == budget       # the shear is behind
    assert relief(shear, 9000.0, 30_000.0, 60.0) == 2_500.0      # never below a quarter


def test_the_led_relief_s_lag_allowance_follows_the_sounding_s_levels():
    """A sounding that resolves the wind model's 250 ft rows leaves the loop less to follow
    than one at 1,000 ft levels: its allowance is the shorter one, and a flight with it flies
    it."""
    from flight_sw.core import RELIEF_LAG_LED_S, RELIEF_LAG_S, relief_lag_s
    from flight_sw.mission import Mission

    def levels(step_ft):
        alt = np.arange(0.0, 100_000.0 + 1.0, step_ft)
        return np.column_stack((alt, np.zeros_like(alt), np.zeros_like(alt)))
    (fine, lag_fine), (coarse, lag_coarse) = RELIEF_LAG_LED_S
    assert relief_lag_s(levels(fine), 0.25) == lag_fine < lag_coarse
    assert relief_lag_s(levels(coarse), 0.25) == relief_lag_s(levels(5000.0), 0.25) == lag_coarse
    assert lag_fine < relief_lag_s(levels(500.0), 0.25) < lag_coarse
    assert relief_lag_s(levels(fine), 0.0) == RELIEF_LAG_S          # no lead: the full lag
    alt = tuple(float(a) for a in np.arange(0.0, 100_001.0, fine))
    m = Mission(sounding_alt_ft=alt, sounding_speed_fps=(10.0,) * len(alt),
                sounding_toward_deg=(0.0,) * len(alt))
    assert FlightSoftware(mission=m).fs[S.AC_RELIEF_LAG] == lag_fine


def test_relief_lowers_the_load_of_a_flight_through_a_measured_wind():
    """Run 403 of the default Monte Carlo, seed 11: without relief it reaches 15,300 deg psf,
    relieved 7,778. (Run 0 was this test's flight until the path of zero air-relative alpha
    took its unrelieved load from 12,416 to 11,057; run 9 before it, with the 1,000 ft
    sounding.)"""
    from rt_sim.studies.dispersions import load_dispersions
    from rt_sim.studies.draws import mc_scenario
    dset = load_dispersions()
    relieved = fly_batch(mc_scenario("nominal", 11, 403, dset)).summary
    off = fly_batch(mc_scenario("nominal", 11, 403, dset,
                                ["fsw.qalpha_budget_deg_psf=1e9"])).summary
    assert off.max_qalpha_deg_psf > 12_000.0 > relieved.max_qalpha_deg_psf
    assert abs(relieved.q_err_psf) < 25.0


def test_with_relief_the_steering_gain_is_raised_and_the_path_held_closer(flight):
    """With a sounding (load relief on) K_st is scaled by fsw.kst_scale_relieved (2) on top of
    fsw.kst_scale; without one it is the thesis's 0.5 /s. In the thesis99 head and tail winds
    with the sounding the doubled gain holds gamma closer to its command over 13-40 s (rms
    0.128 -> 0.097 and 0.105 -> 0.080 deg when written), Q_err within 1 psf; without a
    sounding the option changes nothing."""
    from flight_sw.config import FswConfig

    def kst(**kw):
        return FlightSoftware(FswConfig(**kw)).fs[S.AC_KST_SCALE]
    assert kst() == 1.0
    assert kst(wind_dol="thesis99") == 2.0
    assert kst(wind_dol="thesis99", kst_scale=1.5) == 3.0
    assert kst(wind_dol="thesis99", kst_scale_relieved=1.0) == 1.0
    assert kst(wind_dol="thesis99", steering="logarithmic") == 1.0      # no relief: no raise

    def rms_deg(rec):
        t, e = rec.fsw["t_s"], rec.fsw["gamma_cmd_rad"] - rec.fsw["gamma_rad"]
        m = (t >= 13.0) & (t <= 40.0)
        return float(np.degrees(np.sqrt(np.mean(e[m] ** 2))))
    for scn, wind in (("headwind", "head"), ("tailwind", "tail")):
        dol = ("fsw.wind_dol=thesis99", f"fsw.wind_dol_direction={wind}")
        raised = flight(scn, *dol)
        thesis = flight(scn, *dol, "fsw.kst_scale_relieved=1")
        assert rms_deg(raised) < 0.85 * rms_deg(thesis)
        assert abs(raised.summary["q_err_psf"]) < 1.0
    np.testing.assert_array_equal(flight("headwind").truth,
                                  flight("headwind", "fsw.kst_scale_relieved=1").truth)


def test_with_relief_the_alpha_command_runs_to_2_s_before_burnout(flight):
    """The thesis commands zero alpha for the last 3 s to go (Sec. 6.4: alpha near zero at
    staging); with relief from 2 s (fsw.terminal_s_relieved), which leaves the late updates'
    corrections a second more. In the head wind with the thesis99 sounding the phase turns
    terminal within a steering cycle of 2 s before the estimated burnout (3 s without a
    sounding), the command is zero from then on, and the truth's total alpha at burnout stays
    near zero (200 runs of seed 11: 0.55 deg at most, 0.51 with 3 s)."""
    from flight_sw.state import PHASE_TERMINAL
    from rt_sim.plant import kernel as K
    for sets, t_go in ((("fsw.wind_dol=thesis99", "fsw.wind_dol_direction=head"), 2.0),
                       ((), 3.0)):
        rec = flight("headwind", *sets)
        f = rec.fsw
        i = int(np.argmax(f["phase"] == PHASE_TERMINAL))
        assert t_go - 0.1 - 1e-9 <= f["t_burnout_est_s"][i] - f["t_s"][i] < t_go
        assert np.all(f["alpha_cmd_rad"][f["t_s"] > f["t_s"][i] + 0.105] == 0.0)
        j = np.searchsorted(rec.truth_t_s, rec.summary.t_burnout_s)
        assert abs(np.degrees(rec.truth[j, K.T_ALPHA_TOT])) < 0.1


def test_late_updates_come_more_often_once_q_has_passed_its_maximum_with_relief():
    """With a sounding (load relief on) the predictive updates come every Nsteer cycles until
    q has fallen 20 % below its maximum, every fsw.nsteer_relieved after; without one, every
    Nsteer all along (the thesis's Sec. 7.2)."""
    def gaps(sets):
        rec = fly_batch(load_scenario("headwind", sets))
        t = np.array([u.t_a_s for u in rec.predictive_updates])
        return t, np.round(np.diff(t), 6), rec
    t, d, _ = gaps([])
    assert set(d) == {2.5}
    t, d, rec = gaps(["fsw.wind_dol=thesis99", "fsw.wind_dol_direction=head"])
    q = rec.fsw["qbar_est_psf"]
    j = int(np.argmax(d < 2.5))                 # the first gap that ends at a late update
    assert j > 0 and set(d[:j]) == {2.5} and set(d[j + 1:]) == {0.5}
    assert 0.5 <= d[j] < 2.5 and round(d[j] / 0.5, 6) % 1 == 0   # the next 5th cycle
    k = int(round(t[j + 1] / 0.01))
    assert q[k] < 0.8 * np.nanmax(q[:k]) < q[int(round(t[j] / 0.01))]


def test_the_lots_trace_is_the_design_motor_at_its_predicted_burn_rate():
    """mission.trace: the truth's design motor (KBURN2 and the burn rate in it) with its burn
    rate off by mission.burn_rate_error_pct once: burn time over 1.01, thrust times it."""
    from rt_sim.plant.model import design_thrust_table
    scn = load_scenario("nominal", ["propulsion.profile=scaled", "propulsion.kburn2=1.05",
                                    "propulsion.burn_rate_scale=0.98", "mission.load=vehicle",
                                    "mission.trace=true", "mission.burn_rate_error_pct=1"])
    design = design_thrust_table(scn)
    m = mission_for(scn, build_truth_model(scn))
    np.testing.assert_allclose(m.trace_t_s, design[:, 0] / 1.01, rtol=1e-12)
    np.testing.assert_allclose(m.trace_thrust_lbf, design[:, 1] * 1.01, rtol=1e-12)


def test_the_sounding_leads_the_alpha_loop_by_the_change_its_wind_will_make():
    """wind_feedforward: the change the sounding's wind makes to the air-relative alpha over
    the lead's climb, taken off the command (pitch: -w_x sin(gamma) / V; yaw: -w_y / V)."""
    import math as _m
    from flight_sw.core import wind_feedforward
    fs = FlightSoftware().fs
    fs[S.AC_FF_LEAD] = 0.5
    v, gam = 2_000.0, _m.radians(30.0)                  # climbs 500 ft in the lead's 0.5 s
    ramp = np.array([[0.0, 0.0, 0.0], [30_000.0, 0.0, 0.0], [31_000.0, 100.0, -40.0],
                     [100_000.0, 100.0, -40.0]])
    p, y = wind_feedforward(fs, ramp, 30_000.0, v, gam)
    assert p == pytest.approx(50.0 * _m.sin(gam) / v)  # a tail wind gained: alpha led up
    assert y == pytest.approx(-20.0 / v)
    assert wind_feedforward(fs, ramp, 40_000.0, v, gam) == (0.0, 0.0)   # no shear ahead
    fs[S.AC_FF_LEAD] = 0.0
    assert wind_feedforward(fs, ramp, 30_000.0, v, gam) == (0.0, 0.0)


def test_the_lead_cuts_the_loads_of_a_shear_the_sounding_shows():
    """A flight through the model wind with its own sounding: the lead lowers max q-alpha
    (seed 11's Monte Carlo run 1,346 of the program's set, its sounding every 250 ft: 12,336
    -> 8,078 deg psf. Run 0 was this test's flight with the 1,000 ft sounding: 9,460 -> 8,000
    or less; with the finer one 9,624 -> 8,348.)"""
    from rt_sim.run.flight import fly_batch
    from rt_sim.studies.dispersions import load_dispersions
    from rt_sim.studies.draws import mc_scenario
    dset = load_dispersions(None)
    led, unled = (fly_batch(mc_scenario("nominal", 11, 1346, dset,
                                        [f"fsw.wind_feedforward_s={x}"], None)).summary
                  for x in (0.25, 0.0))
    assert unled.max_qalpha_deg_psf > 9_000.0
    assert led.max_qalpha_deg_psf < 0.85 * unled.max_qalpha_deg_psf


# ------------------------------------------------------- load relief without a sounding
def test_without_a_sounding_relief_leaves_room_for_a_design_shear():
    """relief_room: the budget less q times the design shear's transient over the loop's lag,
    never below a quarter of the limit nor above it."""
    import math as _m
    from flight_sw import state as S
    from flight_sw.core import RELIEF_LAG_S, relief_room
    fs = S.new_state()
    fs[S.AC_QA_LIMIT], fs[S.AC_QA_BUDGET] = 10_000.0, 9_000.0
    shear = 0.015                                     # 15 ft/s per 1,000 ft
    room = relief_room(fs, shear, RELIEF_LAG_S, 3000.0, _m.radians(45.0))
    assert room == pytest.approx(9_000.0 - 3000.0 * _m.degrees(
        RELIEF_LAG_S * shear * _m.sin(_m.radians(45.0))))
    assert relief_room(fs, shear, RELIEF_LAG_S, 100.0, _m.radians(45.0)) == 9_000.0 - 100.0 * \
        _m.degrees(RELIEF_LAG_S * shear * _m.sin(_m.radians(45.0)))
    assert relief_room(fs, 0.0, RELIEF_LAG_S, 3000.0, 0.8) == 9_000.0
    assert relief_room(fs, 1.0, RELIEF_LAG_S, 3000.0, 0.8) == 2_500.0


def test_without_a_sounding_the_design_shear_lowers_the_loads_of_the_model_wind():
    """The stress set's first runs (model winds, no sounding, no data load): with the relief
    for an unseen shear (fsw.design_shear_per_kft=15; off by default) max q-alpha is never
    higher than without it, and the largest loads come down."""
    from rt_sim.run.flight import fly_batch
    from rt_sim.studies.dispersions import load_dispersions
    from rt_sim.studies.draws import mc_scenario
    from rt_sim.studies.dispersions import default_dispersions_path
    dset = load_dispersions(default_dispersions_path().with_name("dispersions_stress.toml"))
    on, off = ([fly_batch(mc_scenario("nominal", 11, i, dset, sets, None)).summary
                .max_qalpha_deg_psf for i in range(8)]
               for sets in (["fsw.design_shear_per_kft=15"], []))
    assert all(a <= b for a, b in zip(on, off)), (on, off)
    assert max(on) < 0.85 * max(off), (on, off)


# ------------------------------------------- the sounding's pressure
WITH_PRESSURE = GOOD.replace("toward_deg = [180.0, 170.0, 160.0, 200.0]\n",
                             "toward_deg = [180.0, 170.0, 160.0, 200.0]\n"
                             "pressure_psf = [2116.2, 1455.6, 629.7, 151.0]\n")


def test_a_sounding_s_pressure_reads_back_and_is_its_table_s_fourth_column():
    m = parse_mission(WITH_PRESSURE)
    assert m.sounding_pressure_psf == (2116.2, 1455.6, 629.7, 151.0)
    assert parse_mission(m.to_toml()) == m
    tab = m.sounding_table()
    assert tab.shape == (4, 4) and tab[2, 3] == 629.7
    assert parse_mission(GOOD).sounding_table().shape == (4, 3)
    assert "pressure_psf" not in parse_mission(GOOD).to_toml()


def test_a_measured_sounding_s_pressure_is_the_truth_s_off_by_its_error():
    from rt_sim.plant.atmosphere import atmosphere
    base = ["mission.load=vehicle", "mission.sounding=measured",
            "mission.sounding_pressure=measured"]
    for err in (0.0, 0.4):
        m = mission_for(s := load_scenario(
            "nominal", base + [f"mission.sounding_pressure_error_pct={err}"]), build_truth_model(s))
        i = m.sounding_alt_ft.index(30000.0)
        assert m.sounding_pressure_psf[i] == pytest.approx(atmosphere(30000.0)[1] * (1 + err / 100))
    wind_only = mission_for(s := load_scenario("nominal", base[:2]), build_truth_model(s))
    assert wind_only.has_sounding() and not wind_only.sounding_pressure_psf


def test_with_the_sounding_s_pressure_the_stored_pressure_s_error_is_not_flown():
    """The stored pressure 5 % high (Table 7-13's case) through the model wind with the
    weighed vehicle and a measured sounding: without the sounding's pressure Q_err moves
    -0.67 -> -10.23 psf; with it both fly -1.12, the stored model unused, and the sounding's
    own 0.5 % error moves Q_err by about 1 psf."""
    def q_err(*sets):
        return fly_batch(load_scenario("nominal", [
            "fsw.steering=predictive", "mission.load=vehicle", "mission.sounding=measured",
            "mission.sounding_step_ft=250", "wind.profile=model", "wind.seed=3", *sets])
        ).summary.q_err_psf
    stored = [q_err(f"fsw.pressure_scale={k}") for k in (1.0, 1.05)]
    assert stored[0] - stored[1] > 6.0
    day = [q_err("mission.sounding_pressure=measured", f"fsw.pressure_scale={k}")
           for k in (1.0, 1.05)]
    assert day[0] == day[1]
    off = q_err("mission.sounding_pressure=measured", "mission.sounding_pressure_error_pct=0.5")
    assert 0.3 < abs(off - day[0]) < 3.0


# ------------------------------------------- the data load's design shear (no sounding)
def test_the_data_load_s_design_shear_reads_back_and_is_flown_only_without_a_sounding():
    """relief.design_shear_per_kft: written only when set, read back equal; the flight
    software flies it without a sounding (1/s in its state), not with one, and refuses it
    beside fsw.design_shear_per_kft."""
    import dataclasses
    from flight_sw.config import FswConfig
    from flight_sw.options import OptionError
    with_snd = parse_mission(GOOD.replace("isp_s = 281.0", "isp_s = 281.0\n\n[relief]\n"
                                          "design_shear_per_kft = 30.0"))
    assert with_snd.design_shear_per_kft == 30.0
    assert parse_mission(with_snd.to_toml()) == with_snd
    assert "[relief]" not in parse_mission(GOOD).to_toml()
    no_snd = dataclasses.replace(with_snd, sounding_alt_ft=(), sounding_speed_fps=(),
                                 sounding_toward_deg=())
    assert FlightSoftware(mission=no_snd).fs[S.AC_DESIGN_SHEAR] == pytest.approx(0.030)
    assert FlightSoftware(mission=with_snd).fs[S.AC_DESIGN_SHEAR] == 0.0
    assert FlightSoftware(mission=dataclasses.replace(no_snd, design_shear_per_kft=0.0)
                          ).fs[S.AC_DESIGN_SHEAR] == 0.0
    with pytest.raises(OptionError, match="two design shears"):
        FlightSoftware(FswConfig(design_shear_per_kft=15.0), no_snd)
    # the design shear is load relief: the steering's relieved settings, as with a sounding,
    # but not the path through a sounding's wind it has not got
    flown = {name: FlightSoftware(mission=m).fs for name, m in (
        ("shear", no_snd), ("sounding", with_snd),
        ("none", dataclasses.replace(no_snd, design_shear_per_kft=0.0)))}
    for slot, relieved, thesis in ((S.AC_KST_SCALE, 2.0, 1.0), (S.AC_T_GO_ZERO, 2.0, 3.0),
                                   (S.PS_NSTEER_LATE, 5.0, 25.0), (S.AE_XOVER_SCALE, 8.0, 1.0)):
        assert (flown["shear"][slot], flown["sounding"][slot], flown["none"][slot]) == (
            relieved, relieved, thesis), slot
    assert (flown["shear"][S.PS_AIR_PATH], flown["sounding"][S.PS_AIR_PATH]) == (0.0, 1.0)


def test_the_program_s_design_shear_lowers_the_model_wind_s_load_without_a_sounding():
    """The weighed vehicle through the model wind (seed 6) without a sounding: with the
    program's design shear in its data load (mission.design_shear_per_kft = 30, rtsim writes
    it) max q-alpha falls from 10,200 to 7,669 deg psf, and with the relieved steering it
    flies Q_err -2.92 -> -0.67 psf. With a sounding the design shear is inert: that flight is
    the same with it and without."""
    def fly(**kw):
        return fly_batch(load_scenario("nominal", {"mission.load": "vehicle",
                                                   "wind.profile": "model", "wind.seed": 6,
                                                   **kw})).summary
    relieved, unrelieved = (fly(**{"mission.design_shear_per_kft": x}) for x in (30.0, 0.0))
    assert relieved.max_qalpha_deg_psf < 0.85 * unrelieved.max_qalpha_deg_psf
    assert abs(relieved.q_err_psf) < abs(unrelieved.q_err_psf) - 1.0
    sounded = [fly(**{"mission.design_shear_per_kft": x, "mission.sounding": "measured"})
               for x in (30.0, 0.0)]
    assert sounded[0].max_qalpha_deg_psf == sounded[1].max_qalpha_deg_psf
    assert sounded[0].q_err_psf == sounded[1].q_err_psf
