"""Day-of-launch winds (issue 14, fsw.wind_dol): the flight software's sounding, its predictor
flying it, and flights with it against the thesis's earth-relative predictor."""
import math

import numpy as np
import pytest

from flight_sw import vehicle_model as vm
from flight_sw.predictor import RK4, predict_burnout, scaled_table
from flight_sw.wind_dol import DIRECTIONS, NO_WIND, SOUNDINGS, sounding_table, wind_at


def test_the_thesis99_sounding_is_the_plants_profile_as_measured():
    from rt_sim.plant import wind                       # test only: the truth
    np.testing.assert_array_equal(np.array(SOUNDINGS["thesis99"]) * [1000.0, 1.0],
                                  wind.THESIS99_TABLE)
    for name, (dx, dy) in DIRECTIONS.items():
        assert tuple(wind.wind_direction_unit(name)[:2]) == (dx, dy)
    tab = sounding_table("thesis99", "head", 0.5)
    for alt in (0.0, 12_345.0, 30_000.0, 99_000.0, 100_001.0):
        assert wind_at(tab, alt) == pytest.approx(
            (-0.5 * wind.wind_speed_fps(wind.THESIS99_TABLE, alt), 0.0))
    assert sounding_table("none") is NO_WIND


def _state_at_30s():
    from flight_sw.core import reference_for
    ref = reference_for(1200.0)
    i = int(np.argmin(np.abs(ref.times_s - 30.0)))
    tab = vm.NOMINAL_THRUST_TABLE
    m = tab[1, 2] - tab[1, 1] * (ref.times_s[i] - tab[1, 0]) / (vm.ISP_S * vm.G_FPS2)
    return ref.vel_fps[i], ref.gamma_rad[i], ref.alt_ft[i], m


def test_the_predictor_targets_the_air_relative_q():
    """From one state: calm air (NO_WIND) is the thesis's prediction; a tail wind lowers the
    air-relative Q at burnout, a head wind raises it, and by about the air speed's square."""
    v, g, h, m = _state_at_30s()
    tab = scaled_table(vm.NOMINAL_THRUST_TABLE, m, 1.0, 0.0, vm.ISP_S)
    calm = predict_burnout(v, g, h, m, tab, 0.1, RK4, 1.0, 1.0, NO_WIND, vm.ISP_S)
    q = {}
    for d in ("tail", "head"):
        wtab = sounding_table("thesis99", d)
        vb, gb, hb, q[d] = predict_burnout(v, g, h, m, tab, 0.1, RK4, 1.0, 1.0, wtab, vm.ISP_S)
        wx, _wy = wind_at(wtab, hb)
        v_air2 = (vb - wx * math.cos(gb)) ** 2 + (wx * math.sin(gb)) ** 2
        assert q[d] == pytest.approx(0.5 * vm.density_est(hb, 1.0) * v_air2, rel=1e-12)
    assert q["tail"] < calm[3] - 5.0 and q["head"] > calm[3] + 5.0


def test_a_sounding_brings_the_tail_wind_in_and_the_head_wind_load_down(flight):
    """The thesis's predictor targets the earth-relative Q: the tail wind misses by -8 psf.
    With the sounding it targets the Q that is scored; the head wind's max q-alpha falls by
    ~1/4, and no flight touches a nozzle limit. A truth wind 20 % over the sounding still
    flies better than none."""
    def pair(scn, wind, *truth):
        return (flight(scn, *truth),
                flight(scn, *truth, "fsw.wind_dol=thesis99", f"fsw.wind_dol_direction={wind}"))
    tail, tail_dol = pair("tailwind", "tail")
    head, head_dol = pair("headwind", "head")
    assert abs(tail.summary["q_err_psf"]) > 6.0
    assert abs(tail_dol.summary["q_err_psf"]) < 2.0
    assert abs(head_dol.summary["q_err_psf"]) < 6.0
    assert head_dol.summary["max_qalpha_deg_psf"] < 0.8 * head.summary["max_qalpha_deg_psf"]
    over, over_dol = pair("headwind", "head", "wind.scale=1.2")
    assert over_dol.summary["max_qalpha_deg_psf"] < 0.85 * over.summary["max_qalpha_deg_psf"]
    for rec in (tail_dol, head_dol, over_dol):
        assert rec.summary["nozzle_at_limit_frames"] == 0


def test_the_path_of_zero_air_relative_alpha_turns_with_the_wind():
    """fsw.wind_path = "air": the body, thrust and drag along the air-relative velocity. A
    tail wind turns that velocity up from the earth-relative one, so the path lofts; a head
    wind bends it down, by the same amount for the same speed to first order; a wind across
    the path, or none, does not turn it in the pitch plane."""
    from flight_sw.predictor import wind_turn
    v, g, h, m = _state_at_30s()
    f = vm.thrust_at_mass(vm.NOMINAL_THRUST_TABLE, vm.ISP_S, m)
    turn = {d: wind_turn(v, g, h, m, f, 1.0, 1.0, sounding_table("thesis99", d))
            for d in ("tail", "head", "cross")}
    assert turn["tail"] > 1e-3 and turn["head"] < -1e-3      # rad/s: 0.06 deg/s and more
    assert turn["tail"] == pytest.approx(-turn["head"], rel=0.15)
    assert turn["cross"] == 0.0
    assert wind_turn(v, g, h, m, f, 1.0, 1.0, NO_WIND) == 0.0
    # it is the small-angle thrust-minus-drag turn: (F' - D) eps / (m V), eps ~ w sin(g) / V
    wx, _ = wind_at(sounding_table("thesis99", "tail"), h)
    eps = wx * math.sin(g) / (v - wx * math.cos(g))
    assert 0.5 * eps * f / (m * v) < turn["tail"] < eps * f / (m * v)


def test_the_kick_ends_where_the_winds_path_reaches_q_desired():
    """The kick targeted for the sounding (prelaunch.wind_kick_offset): a tail wind lofts the
    path of zero air-relative alpha, so the kick ends lower; a head wind, higher. The offset
    table moves each row's end and its reference by the same angle at 12 s, none before the
    pitchover."""
    from flight_sw.core import prelaunch_for, reference_for
    from flight_sw.launch import KT_GAMMA, KT_GAMMA_KICKF, KT_T_PITCH
    from flight_sw.prelaunch import offset_kick_table, wind_kick_offset
    ref = reference_for(1200.0)
    off = {d: wind_kick_offset(ref, sounding_table("thesis99", d), 1200.0)
           for d in ("tail", "head")}
    assert math.radians(-10.0) < off["tail"] < math.radians(-1.0)
    assert math.radians(1.0) < off["head"] < math.radians(10.0)
    _ref, (times, table) = prelaunch_for(1200.0, "targeted")
    kept = table.copy()
    moved = offset_kick_table(times, table, off["tail"])
    np.testing.assert_allclose(moved[..., KT_GAMMA_KICKF] - table[..., KT_GAMMA_KICKF],
                               off["tail"], rtol=0, atol=1e-15)
    before = times <= table[0, 0, KT_T_PITCH]
    np.testing.assert_array_equal(moved[..., KT_GAMMA:][..., before],
                                  table[..., KT_GAMMA:][..., before])
    np.testing.assert_allclose(moved[..., -1] - table[..., -1], off["tail"], rtol=0, atol=1e-15)
    # the stored table, which every flight in the process shares, is left as it was
    np.testing.assert_array_equal(table, kept)


def test_with_the_sounding_the_steady_winds_load_goes_with_the_path(flight):
    """Flying the path of zero air-relative alpha (the default) against the thesis's path of
    zero earth-relative alpha, with the thesis99 sounding: the tail and head winds' max q-alpha
    falls below 0.8 of the earth path's and of the thesis's own (6,305 and 4,992 deg psf,
    flown without a sounding), Q_err stays within 3 psf; without a sounding the option
    changes nothing."""
    for scn, wind, thesis in (("tailwind", "tail", 6_305.0), ("headwind", "head", 4_992.0)):
        dol = ("fsw.wind_dol=thesis99", f"fsw.wind_dol_direction={wind}")
        air = flight(scn, *dol)
        earth = flight(scn, *dol, "fsw.wind_path=earth")
        qa = air.summary["max_qalpha_deg_psf"]
        assert qa < 0.8 * earth.summary["max_qalpha_deg_psf"] and qa < 0.8 * thesis
        assert abs(air.summary["q_err_psf"]) < 3.0
    calm_air = flight("headwind")
    calm_earth = flight("headwind", "fsw.wind_path=earth")
    np.testing.assert_array_equal(calm_air.truth, calm_earth.truth)


def test_the_heading_is_the_velocitys_in_the_horizontal_plane():
    """navigation.heading_of recovers chi from V (cos g cos chi, cos g sin chi, sin g), below
    and beyond the vertical (a 118 deg launch's gamma counts past 90 deg)."""
    from flight_sw.navigation import angles, heading_of
    for g_deg in (30.0, 70.0, 89.0, 100.0, 150.0):
        for chi_deg in (-20.0, -3.0, 0.0, 5.0):
            g, chi = math.radians(g_deg), math.radians(chi_deg)
            vel = 2000.0 * np.array([math.cos(g) * math.cos(chi), math.cos(g) * math.sin(chi),
                                     math.sin(g)])
            _th, _ps, _ga, g_elev, ch, _sp = angles(1.0, 0.0, 0.0, 0.0, *vel)
            assert g_elev == pytest.approx(g, abs=1e-12)
            assert heading_of(ch, g_elev) == pytest.approx(chi, abs=1e-9)
    assert heading_of(0.3, math.pi / 2) == 0.0


def test_a_cross_winds_path_turns_upwind_and_its_elevation_falls():
    """On the path of zero air-relative alpha and sideslip, thrust along the air-relative
    velocity pushes the earth velocity upwind: the heading turns away from the wind's
    direction, the wind then meets the path partly as a head wind, and the elevation falls
    faster than the plane's gravity turn. In the plane (heading 0, no cross wind) it is the
    along-path model's turn, wind_turn."""
    from flight_sw.predictor import _air_deriv, _deriv, integrate, wind_turn
    from flight_sw.wind_dol import heading_wind
    v, g, h, m = _state_at_30s()
    tab = scaled_table(vm.NOMINAL_THRUST_TABLE, m, 1.0, 0.0, vm.ISP_S)
    cross = sounding_table("thesis99", "cross")               # toward +y
    w_par, w_perp = heading_wind(cross, h, math.radians(-10.0))
    assert w_par < 0.0 < w_perp                                # part head wind, the rest across
    assert math.hypot(w_par, w_perp) == pytest.approx(wind_at(cross, h)[1], rel=1e-12)
    _dv, dg0, _dh, _dm, dchi0 = _air_deriv(0.0, v, g, h, m, 0.0, tab, 1.0, 1.0, cross, vm.ISP_S)
    _dv, dg10, _dh, _dm, _c = _air_deriv(0.0, v, g, h, m, math.radians(-10.0), tab, 1.0, 1.0,
                                         cross, vm.ISP_S)
    gravity = _deriv(0.0, v, g, h, m, tab, 1.0, 1.0, NO_WIND, vm.ISP_S)[1]
    assert dchi0 < -1e-3                                       # upwind, rad/s
    assert dg0 == pytest.approx(gravity, rel=1e-12)            # across the path: no pitch turn
    assert dg10 < gravity - 1e-4
    to_bo = tab[-1, 0]
    _v, g_bo, _h, _m, chi_bo = integrate(v, g, h, m, tab, to_bo, 0.1, RK4, 1.0, 1.0, cross,
                                         vm.ISP_S, True, 0.0)
    g_plane = integrate(v, g, h, m, tab, to_bo, 0.1, RK4, 1.0, 1.0, cross, vm.ISP_S)[1]
    assert chi_bo < math.radians(-2.0) and g_bo < g_plane
    tail = sounding_table("thesis99", "tail")
    f = vm.thrust_at_mass(vm.NOMINAL_THRUST_TABLE, vm.ISP_S, m)
    dg_tail = _air_deriv(0.0, v, g, h, m, 0.0, tab, 1.0, 1.0, tail, vm.ISP_S)[1]
    assert dg_tail - gravity == pytest.approx(wind_turn(v, g, h, m, f, 1.0, 1.0, tail),
                                              rel=1e-9)


def test_the_air_path_forecasts_the_cross_wind_flights_drift(flight):
    """From the truth's state at 30 s of the cross-wind flight with the sounding, the air
    path's integration forecasts the truth's heading at 40 s within 0.5 deg; the plane model
    holds it, 2.7 deg off. (The elevation is the steering's: the flight flies alpha.)"""
    from links.messages import SV_VEL
    from flight_sw.navigation import angles, heading_of
    from flight_sw.predictor import integrate
    from rt_sim.plant import kernel as P
    rec = flight("crosswind", "fsw.wind_dol=thesis99", "fsw.wind_dol_direction=cross")

    def state(t):
        j = int(round(t / 0.01))
        _th, _ps, _g, g_elev, chi, speed = angles(1.0, 0.0, 0.0, 0.0,
                                                  *rec.sensors[j, SV_VEL:SV_VEL + 3])
        return speed, g_elev, heading_of(chi, g_elev), rec.truth[j, P.T_ALT], \
            rec.truth[j, P.T_MASS]
    v, g, chi, h, m = state(30.0)
    chi40 = state(40.0)[2]
    tab = scaled_table(vm.NOMINAL_THRUST_TABLE, m, 1.0, 0.0, vm.ISP_S)
    wtab = sounding_table("thesis99", "cross")
    chi_air = integrate(v, g, h, m, tab, 10.0, 0.1, RK4, 1.0, 1.0, wtab, vm.ISP_S, True,
                        chi)[4]
    assert chi40 < chi < 0.0                                   # the drift is upwind
    assert abs(chi_air - chi40) < math.radians(0.5) < math.radians(2.0) < abs(chi - chi40)


def test_with_the_sounding_the_cross_winds_load_goes_too(flight):
    """The cross wind's rows with the sounding: the drift's head-wind part taken into the
    path and the drag, max q-alpha is below 0.8 of the thesis's (4,632 deg psf at 90 deg,
    flown without a sounding) and of the plane model's, and Q_err within 3 psf."""
    dol = ("fsw.wind_dol=thesis99", "fsw.wind_dol_direction=cross")
    air = flight("crosswind", *dol)
    earth = flight("crosswind", *dol, "fsw.wind_path=earth")
    qa = air.summary["max_qalpha_deg_psf"]
    assert qa < 0.8 * 4_632.0 and qa < 0.8 * earth.summary["max_qalpha_deg_psf"]
    assert abs(air.summary["q_err_psf"]) < 3.0


def test_a_sounding_s_pressure_is_log_linear_between_levels_and_the_stored_without_one():
    """wind_dol.pressure_at: the sounding's fourth column where it has one (exact at its
    levels, ln p linear between, extrapolated by its end levels' scale heights), the stored
    model's value where it has none."""
    from rt_sim.plant.atmosphere import atmosphere      # test only: the truth
    from flight_sw.wind_dol import pressure_at
    alt = np.arange(0.0, 100_001.0, 1000.0)
    p = np.array([atmosphere(a)[1] for a in alt])
    tab = np.column_stack((alt, np.zeros_like(alt), np.zeros_like(alt), p))
    assert pressure_at(tab, 30_000.0, -1.0) == p[30]
    # between levels within 1e-4 of the truth (its scale height changes slowly)
    for h in (250.0, 12_345.0, 36_500.0, 61_700.0):
        assert pressure_at(tab, h, -1.0) == pytest.approx(atmosphere(h)[1], rel=1e-4)
    # two levels 10 kft apart: the geometric mean halfway, and beyond the ends by the scale
    # height of those two
    two = np.array([[10_000.0, 0.0, 0.0, 1000.0], [20_000.0, 0.0, 0.0, 500.0]])
    assert pressure_at(two, 15_000.0, -1.0) == pytest.approx(math.sqrt(1000.0 * 500.0))
    assert pressure_at(two, 30_000.0, -1.0) == pytest.approx(250.0)
    assert pressure_at(two, 0.0, -1.0) == pytest.approx(2000.0)
    assert pressure_at(sounding_table("thesis99"), 30_000.0, 629.0) == 629.0
    assert pressure_at(NO_WIND, 30_000.0, 629.0) == 629.0


def test_a_soundings_wind_is_linear_between_its_levels_found_by_bisection():
    """wind_dol.wind_at through 400 uneven levels (a Jimsphere's, as the program's set flies):
    numpy's linear interpolation at and between every level, the first row's wind below it,
    calm above the last; NO_WIND's two rows calm everywhere."""
    rng = np.random.default_rng(5)
    alt = np.concatenate(([0.0], np.cumsum(rng.uniform(50.0, 450.0, 399))))
    wx, wy = rng.normal(0.0, 80.0, 400), rng.normal(0.0, 40.0, 400)
    tab = np.ascontiguousarray(np.column_stack((alt, wx, wy)))
    mids = 0.5 * (alt[1:] + alt[:-1])
    for h in np.concatenate((alt, mids, alt[1:] - 1e-6)):
        assert wind_at(tab, h) == pytest.approx((np.interp(h, alt, wx), np.interp(h, alt, wy)),
                                                abs=1e-9)
    assert wind_at(tab, -100.0) == (wx[0], wy[0])
    assert wind_at(tab, alt[-1] + 1.0) == (0.0, 0.0)
    assert wind_at(NO_WIND, 12_345.0) == (0.0, 0.0)
