"""The flight software's stored CA table is the fit's output (rt_sim/tools/fsw_fit.py, whose
docstring promises a test keeps the two in step): refit it to today's plant and compare."""
import numpy as np

from flight_sw.vehicle_model import CA_VS_VEL
from rt_sim.plant.vehicle import CA_TABLE
from rt_sim.tools.fsw_fit import fit_ca_vs_velocity

# The table is printed with 0.1 ft/s knots and 4-decimal values; since it was pasted, small
# plant changes moved the knots by up to 0.7 ft/s (the last, where the reference crosses
# Mach 5). As a function of velocity the two agree to 1e-4 in CA (0.06 % of its smallest
# value): a refit that changes what the flight software flies fails here.
KNOT_TOL_FPS = 1.0
CA_TOL = 1e-4


def test_stored_ca_table_is_the_fit_of_the_nominal_reference():
    fit = fit_ca_vs_velocity()
    assert fit.shape == CA_VS_VEL.shape
    assert np.all(np.diff(CA_VS_VEL[:, 0]) > 0.0)
    assert np.max(np.abs(fit[:, 0] - CA_VS_VEL[:, 0])) <= KNOT_TOL_FPS
    v = np.linspace(0.0, 1.2 * CA_VS_VEL[-1, 0], 20_001)
    stored = np.interp(v, CA_VS_VEL[:, 0], CA_VS_VEL[:, 1])
    fitted = np.interp(v, fit[:, 0], fit[:, 1])
    assert np.max(np.abs(stored - fitted)) <= CA_TOL


def test_the_check_would_see_a_changed_truth_table(monkeypatch):
    """The comparison is not vacuous: 2 % more supersonic drag in the truth moves the fit
    past the tolerance."""
    import rt_sim.tools.fsw_fit as fsw_fit
    changed = CA_TABLE.copy()
    changed[changed[:, 0] > 1.2, 1] *= 1.02
    monkeypatch.setattr(fsw_fit, "CA_TABLE", changed)
    fit = fsw_fit.fit_ca_vs_velocity()
    v = np.linspace(0.0, CA_VS_VEL[-1, 0], 20_001)
    diff = np.interp(v, fit[:, 0], fit[:, 1]) - np.interp(v, CA_VS_VEL[:, 0], CA_VS_VEL[:, 1])
    assert np.max(np.abs(diff)) > CA_TOL
