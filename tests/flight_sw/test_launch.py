"""The launch maneuver (flight_sw/launch.py, prelaunch.kick_table): targeted for the launch
angle flown, and what that buys against the kick targeted for a vertical launch."""
import math

import numpy as np
import pytest

from flight_sw import vehicle_model as vm
from flight_sw.launch import (KT_GAMMA_KICKF, KT_LAUNCH, KT_T_HOLD, KT_T_PITCH, KT_THETA_0,
                              PROGRAMS, T_KICK_S, kick_row, kick_value)
from flight_sw.prelaunch import _zero_alpha_q, kick_flight, kick_table
from rt_sim.plant.kernel import TRUTH_NAMES

Q_DESIRED = 1200.0


@pytest.fixture(scope="module")
def targeted_table():
    return kick_table(Q_DESIRED, PROGRAMS["targeted"])[1]


@pytest.mark.parametrize("launch_deg", [20.0, 62.0, 90.0, 118.0, 160.0])
def test_each_row_is_the_kick_targeted_for_its_launch(targeted_table, launch_deg):
    """Re-fly the flight software's own kick model from the row's launch angle with the
    row's targets: alpha 0 at 12 s (velocity meets attitude) and Q_desired at burnout."""
    i = int(np.argmin(np.abs(targeted_table[:, KT_LAUNCH] - math.radians(launch_deg))))
    row = targeted_table[i]
    assert math.degrees(row[KT_LAUNCH]) == pytest.approx(launch_deg)
    v, gam, alt, m = kick_flight(row[KT_LAUNCH], row[KT_THETA_0], row[KT_GAMMA_KICKF],
                                 vm.NOMINAL_THRUST_TABLE, T_KICK_S, row[KT_T_HOLD],
                                 row[KT_T_PITCH])
    assert abs(gam - row[KT_GAMMA_KICKF]) < 1e-6
    q_bo = _zero_alpha_q(v, gam, alt, m, vm.NOMINAL_THRUST_TABLE)
    assert q_bo == pytest.approx(Q_DESIRED, abs=0.05)


def test_the_measured_attitude_picks_the_rows_about_it():
    tab = np.zeros((3, 8))
    tab[:, KT_LAUNCH] = [1.0, 2.0, 4.0]
    tab[:, KT_THETA_0] = [10.0, 20.0, 40.0]
    assert kick_row(tab, 1.5) == pytest.approx(0.5)
    assert kick_row(tab, 3.0) == pytest.approx(1.5)
    assert kick_value(tab, kick_row(tab, 3.0), KT_THETA_0) == pytest.approx(30.0)
    assert kick_row(tab, 0.2) == 0.0 and kick_row(tab, 9.0) == 2.0     # clamped at the ends
    assert kick_row(tab[:1], 3.0) == 0.0                                 # one row: always it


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
