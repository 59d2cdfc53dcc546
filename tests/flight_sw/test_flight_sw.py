"""Flight-software units: purity, predictor integrators, stability margins, prelaunch fits."""
import ast
import math
from pathlib import Path

import pytest

from flight_sw import vehicle_model as vm
from flight_sw.core import reference_for
from flight_sw.predictor import EULER, MODIFIED_EULER, RK4, predict_burnout, scaled_table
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
    tab = scaled_table(vm.NOMINAL_THRUST_TABLE, m, 1.0)
    q_ref = predict_burnout(v, g, h, m, tab, 0.1, RK4, 1.0, 1.0)[3]
    err = {name: predict_burnout(v, g, h, m, tab, 1.0, meth, 1.0, 1.0)[3] - q_ref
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


def test_density_functionalization_close_to_us76():
    from rt_sim.plant.atmosphere import atmosphere   # test only: the fsw itself never sees truth
    for h in range(0, 100_001, 2_500):
        assert vm.density_est(float(h), 1.0) == pytest.approx(atmosphere(float(h))[0], rel=0.005)


def test_nominal_thrust_at_mass_inverts_the_table():
    tab = vm.NOMINAL_THRUST_TABLE
    assert vm.nominal_thrust_at_mass(tab, tab[2, 2] + 1.0) == pytest.approx(tab[1, 1])
    # mid-rise: F = 50,510 lbf at 0.5 s
    m_half = tab[0, 2] - 0.5 * 50510.13 * 0.5 / (vm.ISP_S * vm.G_FPS2)
    assert vm.nominal_thrust_at_mass(tab, m_half) == pytest.approx(50510.13, rel=1e-6)


def test_numba_cache_key_covers_the_layouts_kernels_freeze():
    """Kernels freeze imported constants (state-vector slots, the sensor-vector layout) into
    their machine code, so the cache key must cover the modules that define them, not only
    the files that hold kernels; and not the CLI, whose edits should keep the cache."""
    from flight_sw import _numba_cache as nc
    names = {str(p.relative_to(nc._ROOT)) for p in nc.kernel_sources()}
    assert {"flight_sw/state.py", "links/messages.py", "flight_sw/core.py",
            "rt_sim/plant/kernel.py", "rt_sim/run/fused.py"} <= names
    assert "rt_sim/cli/main.py" not in names and "links/transport.py" not in names
