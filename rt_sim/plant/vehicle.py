"""Reference vehicle RV-1: the plant's truth mass properties, geometry and aerodynamics.

docs/REFERENCE.md, "Reference vehicle RV-1", has every value with where it comes from. The
thesis (Sec. 2.1.1) gives the actuator, a constant Isp, the thrust profiles (Appendix A) and
the flight software's drag model (Fig. 4-1), but no masses or geometry: the liftoff weight,
Isp, reference and nozzle exit areas were fitted so that the zero-alpha flight reproduces the
thesis's Table 6-2; the values marked * there (length, CG, IMU station, CN_alpha, CP, CA,
inertia, launch rail) are engineering estimates, which a zero-alpha trajectory cannot
constrain. These are *truth* models: the flight software has its own, separate
functionalizations (flight_sw/vehicle_model.py) and never imports this module.
"""
from __future__ import annotations

import math

import numpy as np

from rt_sim.plant.thrust import G_FPS2, ISP_S, M0_SLUG, MF_SLUG

REF_AREA_FT2 = 16.9          # S, reference area (4.64 ft diameter)
NOZZLE_EXIT_AREA_FT2 = 4.8   # A in F' = F - p A (Eq. B.5)
LENGTH_FT = 47.0             # body stations measured forward from the nozzle hinge
XCG_LIFTOFF_FT = 21.0        # CG moves forward as the aft-loaded propellant burns
XCG_BURNOUT_FT = 25.0
X_IMU_FT = 40.0
RAIL_LENGTH_FT = 30.0        # launcher rail*: a tilted launch leaves it at its launch angle

# Truth aero tables, (Mach, value), linear between points, constant beyond the ends.
CA_TABLE = np.array([
    [0.0, 0.27], [0.6, 0.27], [1.05, 0.42], [1.10, 0.42],
    [1.5, 0.30], [2.7, 0.23], [5.0, 0.17],
])
CN_ALPHA_TABLE = np.array([[0.0, 2.5], [0.8, 2.5], [1.2, 3.0], [3.0, 2.6]])   # per rad, on S
XCP_TABLE = np.array([[0.0, 34.0], [0.8, 34.0], [1.5, 31.0]])                 # ft from hinge

# Nozzle actuator, per axis (Sec. 2.1.1).
ACT_WN_RPS = 62.8
ACT_ZETA = 0.5
ACT_POS_LIMIT_RAD = math.radians(6.0)
ACT_RATE_LIMIT_RPS = math.radians(40.0)

# The airframe's design load, max |q alpha| (Sec. 6.4): a flight over it is a failure
QALPHA_DESIGN_LIMIT_DEG_PSF = 12_000.0

__all__ = [
    "REF_AREA_FT2", "NOZZLE_EXIT_AREA_FT2", "LENGTH_FT", "XCG_LIFTOFF_FT", "XCG_BURNOUT_FT",
    "X_IMU_FT", "RAIL_LENGTH_FT", "CA_TABLE", "CN_ALPHA_TABLE", "XCP_TABLE", "ACT_WN_RPS", "ACT_ZETA",
    "ACT_POS_LIMIT_RAD", "ACT_RATE_LIMIT_RPS", "QALPHA_DESIGN_LIMIT_DEG_PSF", "G_FPS2", "ISP_S",
    "M0_SLUG", "MF_SLUG",
]
