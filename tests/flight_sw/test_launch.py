"""The launch maneuver (flight_sw/launch.py, prelaunch.kick_table): targeted for the launch
angle flown and the thrust level estimated at the pitchover, and what that buys against the
kick targeted for a vertical launch and the nominal motor."""
import math

import numpy as np
import pytest

from flight_sw import vehicle_model as vm
from flight_sw.launch import (KB_GRID, KT_GAMMA_KICKF, KT_KB, KT_LAUNCH, KT_T_HOLD,
                              KT_T_PITCH, KT_THETA_0, PROGRAMS, T_KICK_S, kb_row, kick_row,
                              kick_value)
from flight_sw.predictor import scaled_table
from flight_sw.prelaunch import _zero_alpha_q, kick_flight, kick_table, stored_kick_table
from rt_sim.plant.kernel import TRUTH_NAMES

Q_DESIRED = 1200.0


@pytest.fixture(scope="module")
def targeted_table():
    return kick_table(Q_DESIRED, PROGRAMS["targeted"])[1]


@pytest.mark.parametrize("kb", [0.85, 1.0, 1.10])
@pytest.mark.parametrize("launch_deg", [20.0, 62.0, 90.0, 118.0, 160.0])
def test_each_row_is_the_kick_targeted_for_its_launch_and_motor(targeted_table, launch_deg, kb):
    """Re-fly the flight software's own kick model from the row's launch angle with the
    row's targets and the nominal motor scaled by the row's KB: alpha 0 at 12 s (velocity
    meets attitude) and Q_desired at burnout."""
    k = KB_GRID.index(kb)
    level = targeted_table[k]
    i = int(np.argmin(np.abs(level[:, KT_LAUNCH] - math.radians(launch_deg))))
    row = level[i]
    assert math.degrees(row[KT_LAUNCH]) == pytest.approx(launch_deg)
    assert row[KT_KB] == kb
    tab = scaled_table(vm.NOMINAL_THRUST_TABLE, vm.M0_SLUG, kb, 0.0, vm.ISP_S)
    v, gam, alt, m = kick_flight(row[KT_LAUNCH], row[KT_THETA_0], row[KT_GAMMA_KICKF], tab,
                                 T_KICK_S, row[KT_T_HOLD], row[KT_T_PITCH])
    assert abs(gam - row[KT_GAMMA_KICKF]) < 1e-6
    assert _zero_alpha_q(v, gam, alt, m, tab) == pytest.approx(Q_DESIRED, abs=0.05)


def test_a_hotter_motor_is_targeted_steeper(targeted_table):
    """More impulse early reaches burnout faster and lower unless the kick ends steeper: at
    every launch angle gamma_kickf rises with the thrust level."""
    gk = targeted_table[:, :, KT_GAMMA_KICKF]
    assert np.all(np.diff(gk, axis=0) > 0.0)


def test_the_measured_attitude_and_thrust_pick_the_rows_about_them():
    tab = np.zeros((2, 3, 8))
    tab[:, :, KT_LAUNCH] = [1.0, 2.0, 4.0]
    tab[:, :, KT_KB] = [[0.9], [1.1]]
    tab[0, :, KT_THETA_0] = [10.0, 20.0, 40.0]
    tab[1, :, KT_THETA_0] = [12.0, 22.0, 42.0]
    assert kick_row(tab, 1.5) == pytest.approx(0.5)
    assert kick_row(tab, 3.0) == pytest.approx(1.5)
    assert kb_row(tab, 1.05) == pytest.approx(0.75)
    assert kick_value(tab, 0.0, kick_row(tab, 3.0), KT_THETA_0) == pytest.approx(30.0)
    assert kick_value(tab, 0.75, 1.5, KT_THETA_0) == pytest.approx(31.5)      # bilinear
    assert kick_row(tab, 0.2) == 0.0 and kick_row(tab, 9.0) == 2.0     # clamped at the ends
    assert kb_row(tab, 0.5) == 0.0 and kb_row(tab, 2.0) == 1.0
    assert kick_row(tab[:, :1], 3.0) == 0.0                             # one row: always it
    assert kb_row(tab[:1], 1.05) == 0.0


def test_the_stored_kick_table_is_the_computed_one(tmp_path, monkeypatch):
    """Written on first use, read back bit-identical; a damaged file is computed again."""
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    prog = PROGRAMS["vertical"]
    times, table = kick_table(Q_DESIRED, prog)
    for _ in range(2):                        # computed and written, then read
        t2, tab2 = stored_kick_table(Q_DESIRED, prog)
        assert np.array_equal(t2, times) and np.array_equal(tab2, table)
    (stored,) = tmp_path.glob("kick-vertical-*.npz")
    stored.write_bytes(b"not a table")
    assert np.array_equal(stored_kick_table(Q_DESIRED, prog)[1], table)


def _kick_qalpha_max(rec) -> float:
    """Largest q-alpha of the truth between the pitchover's start and the kick's end."""
    t = rec.truth_t_s
    win = (t > 1.5) & (t < T_KICK_S)
    return float(np.max(rec.truth[win, TRUTH_NAMES.index("qalpha_deg_psf")]))


def test_a_tilted_launch_no_longer_makes_its_largest_load_in_the_kick(flight):
    """Launched at 62, 75 (between two rows) or 118 deg, the targeted kick flies less q-alpha
    than the nominal flight's maximum (at max q); the kick targeted for a vertical launch
    pulled them toward its gamma history and made their largest loads there (5,845 and 6,533
    deg psf at 62 and 118 deg)."""
    nominal_max = flight("nominal").summary.max_qalpha_deg_psf
    for angle in ("62", "75", "118"):
        targeted = flight("nominal", f"launch.angle_deg={angle}")
        vertical = flight("nominal", f"launch.angle_deg={angle}", "fsw.launch_maneuver=vertical")
        qa_t, qa_v = _kick_qalpha_max(targeted), _kick_qalpha_max(vertical)
        assert qa_t < nominal_max, (angle, qa_t, nominal_max)
        assert qa_v > 2.0 * qa_t, (angle, qa_v, qa_t)
        assert targeted.summary.max_qalpha_deg_psf < vertical.summary.max_qalpha_deg_psf
        assert abs(targeted.summary.q_err_psf) <= 3.0


@pytest.mark.parametrize("scenario", ["thrust90", "thrust110"])
def test_a_motor_off_its_nominal_level_no_longer_loads_the_first_seconds_of_steering(
        flight, scenario):
    """The kick targeted for the thrust level estimated at the pitchover hands predictive
    steering a trajectory it need not bend at 12-15 s: the kick targeted for the nominal motor
    made these flights' largest loads there (6,528 and 11,420 deg psf at 15.0 and 14.3 s)."""
    adapted = flight(scenario)
    nominal_motor = flight(scenario, "fsw.launch_maneuver=launch_angle")
    assert adapted.summary.max_qalpha_deg_psf < 0.6 * nominal_motor.summary.max_qalpha_deg_psf
    assert abs(adapted.summary.q_err_psf) <= 3.0
