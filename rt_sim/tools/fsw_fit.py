"""Fit the flight software's CA-vs-velocity functionalization to a nominal reference run.

Sec. 4.2.2: the flight software's CA is a piecewise-linear function of *sensed* (earth-
relative) velocity, fitted to a nominal-thrust, no-wind reference run. Its knots are the
velocities at which the reference passes the truth table's Mach breakpoints, so each segment
spans one segment of the truth's CA(Mach); the knot values are the least-squares fit, weighted
by dynamic pressure (drag matters to the thrust estimate in proportion to q).

The reference run is the nominal flight with logarithmic steering and the launch maneuver the
table was first fitted with (``fsw.launch_maneuver=vertical``): the table is design data fixed
before flight, and the targeted kick's nominal trajectory, a little different in the kick,
would move it by 1.2e-4 in CA and every flight with it.

RV-1's truth CA has one break more than the thesis's vehicle (M 1.5), so the fit has six
segments where Fig. 4-1 has four; with four, the supersonic thrust estimate was 2 % off.

    python -m rt_sim.tools.fsw_fit      # prints the table to store in flight_sw/vehicle_model.py
"""
from __future__ import annotations

import numpy as np

from rt_sim.plant import kernel as plant
from rt_sim.run.flight import fly_batch
from rt_sim.scenario import load_scenario
from rt_sim.plant.vehicle import CA_TABLE

REFERENCE_SETS = ("fsw.steering=logarithmic", "fsw.launch_maneuver=vertical")


def fit_ca_vs_velocity(rec=None) -> np.ndarray:
    rec = rec or fly_batch(load_scenario("nominal", list(REFERENCE_SETS)))
    tr = rec.truth
    t_tail = float(rec.model.thrust_tab[-2, 0])
    keep = (rec.truth_t_s > 1.0) & (rec.truth_t_s < t_tail)
    vel = tr[keep, plant.T_VEL]
    mach = tr[keep, plant.T_MACH]
    q = tr[keep, plant.T_QBAR]
    ca_true = np.interp(mach, CA_TABLE[:, 0], CA_TABLE[:, 1])
    # knots: velocity where the reference crosses each truth Mach breakpoint
    order = np.argsort(mach)
    knots = [0.0] + [float(np.interp(mb, mach[order], vel[order]))
                     for mb in CA_TABLE[1:, 0] if mach.min() < mb < mach.max()]
    knots = np.array(knots)        # held constant beyond the last knot
    basis = np.stack([np.interp(vel, knots, np.eye(len(knots))[i]) for i in range(len(knots))], 1)
    w = np.sqrt(np.maximum(q, 1.0))
    vals, *_ = np.linalg.lstsq(basis * w[:, None], ca_true * w, rcond=None)
    return np.column_stack([knots, vals])


if __name__ == "__main__":
    tab = fit_ca_vs_velocity()
    print("CA_VS_VEL = np.array([")
    for v, c in tab:
        print(f"    [{v:.1f}, {c:.4f}],")
    print("])")
