"""Flight-software units: purity, predictor integrators, stability margins, prelaunch fits."""
import ast
import cmath
import math
from pathlib import Path

import numpy as np
import pytest

from flight_sw import vehicle_model as vm
from flight_sw.core import reference_for
from flight_sw.predictor import EULER, MODIFIED_EULER, RK4, predict_burnout, scaled_table
from flight_sw.wind_dol import NO_WIND
from flight_sw import stability as st
from flight_sw.control import NOZZLE_LIMIT_RAD
from flight_sw.stability import schedule_margins

ROOT = Path(__file__).resolve().parents[2]


def test_flight_software_never_imports_the_plant():
    for path in (ROOT / "flight_sw").rglob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            for n in names:
                assert not n.startswith("rt_sim"), f"{path.name} imports {n}"


def _state_at(t_s: float):
    ref = reference_for(1200.0)
    i = int(round((t_s - ref.times_s[0]) / 0.1))
    assert abs(ref.times_s[i] - t_s) < 1e-9
    tab = vm.NOMINAL_THRUST_TABLE
    # nominal mass at t_s: constant-thrust segment
    m = tab[1, 2] - tab[1, 1] * (t_s - tab[1, 0]) / (vm.ISP_S * vm.G_FPS2)
    return ref.vel_fps[i], ref.gamma_rad[i], ref.alt_ft[i], m


def test_integrator_ordering_from_32_s():
    """Table 7-2: with a 1 s step, RK4 -0.81, modified Euler -1.29, Euler -193 psf."""
    v, g, h, m = _state_at(32.0)
    tab = scaled_table(vm.NOMINAL_THRUST_TABLE, m, 1.0, 0.0, vm.ISP_S)
    q_ref = predict_burnout(v, g, h, m, tab, 0.1, RK4, 1.0, 1.0, NO_WIND, vm.ISP_S)[3]
    err = {name: predict_burnout(v, g, h, m, tab, 1.0, meth, 1.0, 1.0, NO_WIND, vm.ISP_S)[3] - q_ref
           for name, meth in (("rk4", RK4), ("me", MODIFIED_EULER), ("euler", EULER))}
    assert abs(err["rk4"]) < abs(err["me"]) < abs(err["euler"])
    assert abs(err["euler"]) > 5.0 * abs(err["me"])     # here: 80 vs 10 psf
    assert abs(err["rk4"]) < 5.0


def test_prelaunch_reference_hits_q_desired():
    ref = reference_for(1200.0)
    assert ref.q_burnout_psf == pytest.approx(1200.0, abs=0.05)
    assert 60.0 < math.degrees(ref.gamma_kickf) < 75.0
    # exponential fit reproduces the reference gamma rate at its two fit points (Eq. 5.3-5.6)
    assert ref.exp_ks > 0.0 and ref.log_slope > 0.0


@pytest.mark.parametrize("steering", [False, True])
def test_stability_margins_at_the_four_design_points(steering):
    """Sec. 6.2 objectives: GM >= 6 dB at both -180 deg crossings, PM >= 30 deg."""
    for without, with_ in schedule_margins():
        m = with_ if steering else without
        assert m.gm_low_db >= 6.0, m
        assert m.gm_high_db >= 6.0, m
        assert m.pm_deg >= 30.0, m


def test_the_designers_actuator_is_the_plants():
    """The stability analysis models the nozzle the plant flies: its rate, stop and dynamics."""
    from rt_sim.plant import vehicle                  # test only, as below
    assert (st.WN, st.ZETA) == (vehicle.ACT_WN_RPS, vehicle.ACT_ZETA)
    assert st.RATE_LIMIT_RPS == pytest.approx(vehicle.ACT_RATE_LIMIT_RPS)
    assert NOZZLE_LIMIT_RAD == pytest.approx(vehicle.ACT_POS_LIMIT_RAD)


def _plant_actuator_harmonic(amp_rad, w, steps_per_period=800, periods=(4, 2)):
    """The first harmonic of the plant's own limited actuator (rt_sim/plant/actuator.py),
    driven as actuator_harmonic drives the flight software's model of it."""
    from rt_sim.plant.actuator import actuator_accel, clamp_actuator
    from rt_sim.plant import vehicle
    dt = 2 * math.pi / w / steps_per_period
    d = dd = a = b = 0.0
    settle, measured = periods
    for k in range((settle + measured) * steps_per_period):
        t = k * dt
        acc = actuator_accel(d, dd, amp_rad * math.sin(w * (t + 0.5 * dt)), vehicle.ACT_WN_RPS,
                             vehicle.ACT_ZETA, vehicle.ACT_POS_LIMIT_RAD,
                             vehicle.ACT_RATE_LIMIT_RPS)
        dd += acc * dt
        d, dd = clamp_actuator(d + dd * dt, dd, vehicle.ACT_POS_LIMIT_RAD,
                               vehicle.ACT_RATE_LIMIT_RPS)
        if k >= settle * steps_per_period:
            b += d * math.sin(w * (t + dt)) * dt
            a += d * math.cos(w * (t + dt)) * dt
    span = measured * 2 * math.pi / w
    return complex(2 * b / span, 2 * a / span) / amp_rad


@pytest.mark.parametrize("amp_deg, w", [(0.05, 5.0), (0.05, 21.0), (0.05, 60.0),
                                        (3.0, 21.0), (6.0, 21.0), (6.0, 100.0)])
def test_the_actuator_describing_function(amp_deg, w):
    """Small commands see the linear actuator; large fast ones a rate limiter, whose output is a
    triangle of slope R (first harmonic 4 R / (pi w)), losing gain and, below the actuator's
    natural frequency, phase (above it the linear actuator lags more than a rate limiter's
    90 deg); every one matches the plant's own actuator rules, driven the same way."""
    amp = math.radians(amp_deg)
    n = st.actuator_harmonic(amp, w, st.WN, st.ZETA, NOZZLE_LIMIT_RAD, st.RATE_LIMIT_RPS)
    plant = _plant_actuator_harmonic(amp, w)
    assert abs(n - plant) < 0.01 * abs(plant)
    lin = complex(st.linear_actuator(np.array([w]))[0])
    if amp * w * abs(lin) < st.RATE_LIMIT_RPS:          # the limits are never reached
        assert abs(n - lin) < 0.01 * abs(lin)
    else:
        assert abs(n) < 0.9 * abs(lin)
        if w < st.WN:
            assert math.degrees(cmath.phase(n / lin)) < -5.0
    if amp * w > 10 * st.RATE_LIMIT_RPS:
        assert abs(n) * amp == pytest.approx(4 * st.RATE_LIMIT_RPS / (math.pi * w), rel=0.1)


def test_the_limited_loop_margins():
    """Below the rate limit's onset the limited loop is the linear one; the rate limit then
    costs phase margin as the amplitude grows, though no amplitude up to the 6 deg command stop
    comes near closing the loop; a saturated command (8-12 deg) brings it within a few degrees
    of harmonic balance at ~10 rad/s, the nozzle running stop to stop (a flight of
    tests/run/test_transitions.py sets that cycle off). The largest amplitude meeting the
    objectives is a real boundary."""
    rows = st.limited_margins()
    for (lin, lin_s), point in zip(schedule_margins(), rows):
        small = point[0]
        assert small.amplitude_deg == st.DF_AMPLITUDES_DEG[0]
        assert small.alone.pm_deg == pytest.approx(lin.pm_deg, abs=0.05)
        assert small.steering.gm_high_db == pytest.approx(lin_s.gm_high_db, abs=0.05)
        upto10 = [lm.alone.pm_deg for lm in point if lm.amplitude_deg <= 10.0]
        assert upto10[-1] < upto10[0] - 30.0
        assert all(b <= a + 0.05 for a, b in zip(upto10, upto10[1:]))
        for lm in point:
            for m in (lm.alone, lm.steering):
                assert m.pm_deg > 0 and m.gm_high_db > 0 and m.gm_low_db > 0, lm
                if lm.amplitude_deg <= 6.0:
                    assert m.pm_deg > 10.0 and m.gm_high_db > 4.0, lm
    lm, m = st.closest_to_a_limit_cycle(rows)
    assert 8.0 <= lm.amplitude_deg <= 12.0 and m.pm_deg < 5.0 and 9.0 < m.w_gc < 11.5
    t = st.DESIGN_TIMES_S[0]
    a = st.largest_amplitude_deg(t)
    kc = st.kc_for_mass(st._nominal_mass(t))

    def ok(a_deg):
        df = st.actuator_df(math.radians(a_deg))
        return st.holds(st.LimitedMargins(a_deg, st.analyse(t, kc, False, df),
                                          st.analyse(t, kc, True, df)))
    assert 1.0 < a < 6.0 and ok(a) and not ok(a + 0.1)


def test_density_functionalization_close_to_us76():
    from rt_sim.plant.atmosphere import atmosphere   # test only: the fsw itself never sees truth
    for h in range(0, 100_001, 2_500):
        assert vm.density_est(float(h), 1.0) == pytest.approx(atmosphere(float(h))[0], rel=0.005)


def test_nominal_thrust_at_mass_inverts_the_table():
    tab = vm.NOMINAL_THRUST_TABLE
    assert vm.thrust_at_mass(tab, vm.ISP_S, tab[2, 2] + 1.0) == pytest.approx(tab[1, 1])
    # mid-rise: F = 50,510 lbf at 0.5 s
    m_half = tab[0, 2] - 0.5 * 50510.13 * 0.5 / (vm.ISP_S * vm.G_FPS2)
    assert vm.thrust_at_mass(tab, vm.ISP_S, m_half) == pytest.approx(50510.13, rel=1e-6)


def test_numba_cache_key_covers_the_layouts_kernels_freeze():
    """Kernels freeze imported constants (state-vector slots, the sensor-vector layout) into
    their machine code, so the cache key must cover the modules that define them, not only
    the files that hold kernels; and not the CLI, whose edits should keep the cache."""
    from flight_sw import _numba_cache as nc
    names = {str(p.relative_to(nc._ROOT)) for p in nc.kernel_sources()}
    assert {"flight_sw/state.py", "links/messages.py", "flight_sw/core.py",
            "rt_sim/plant/kernel.py", "rt_sim/run/fused.py"} <= names
    assert "rt_sim/cli/main.py" not in names and "links/transport.py" not in names
