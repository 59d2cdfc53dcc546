"""The plant's entities in a recording: the truth, link and estimate-error groups (their
entity paths, series, sources and colours) and the reference lines each view is checked
against.

Layout: truth under ``/plant/...`` (PLANT_GROUPS, every column of the truth row), flight
software under ``/fsw/...`` (flight_sw/recorder.py), link timing under ``/link/...``, static
metadata under ``/meta/...`` (rt_sim/record/meta.py), the 3-D view under ``/plant/space``
(rt_sim/record/space.py); timelines ``frame`` and ``sim_time`` (links/rr_log.py).
"""
from __future__ import annotations

import math

from links.messages import COMMAND_DELAY_NS
from links.rr_log import (FSW_COLORS, LINK_COLORS, QALPHA_LINES, RAD2DEG, TRUTH_COLORS,
                          ReferenceLines, colored, group)
from rt_sim.plant import kernel as P
from rt_sim.plant.vehicle import ACT_POS_LIMIT_RAD

D = RAD2DEG
PLANT_GROUPS = colored((
    group("/plant/trajectory", ("alt_ft", P.T_ALT), ("downrange_ft", P.T_DOWNRANGE),
          ("crossrange_ft", P.T_CROSSRANGE)),
    group("/plant/speed", ("vel_fps", P.T_VEL), ("vair_fps", P.T_VAIR)),
    group("/plant/wind", ("wind_fps", P.T_WIND)),
    group("/plant/mach", ("mach", P.T_MACH)),
    group("/plant/gamma", ("gamma_deg", P.T_GAMMA, D), ("gamma_elev_deg", P.T_GAMMA_ELEV, D)),
    group("/plant/attitude", ("theta_deg", P.T_THETA, D), ("psi_deg", P.T_PSI, D)),
    group("/plant/rates", ("rate_q_dps", P.T_RATE_Q, D), ("rate_r_dps", P.T_RATE_R, D)),
    group("/plant/aero/alpha", ("alpha_deg", P.T_ALPHA, D), ("beta_deg", P.T_BETA, D)),
    group("/plant/aero/alpha_total", ("alpha_total_deg", P.T_ALPHA_TOT, D)),
    group("/plant/aero/q", ("qbar_psf", P.T_QBAR)),
    group("/plant/aero/qalpha", ("qalpha_deg_psf", P.T_QALPHA)),
    group("/plant/nozzle", ("pitch_deg", P.T_NOZ_P, D), ("yaw_deg", P.T_NOZ_Y, D)),
    group("/plant/propulsion/thrust", ("thrust_vac_lbf", P.T_FVAC),
          ("thrust_delivered_lbf", P.T_FDEL)),
    group("/plant/propulsion/mass", ("mass_slug", P.T_MASS)),
    group("/plant/propulsion/xcg", ("xcg_ft", P.T_XCG)),
    group("/plant/atmosphere/rho", ("rho_slug_ft3", P.T_RHO)),
    group("/plant/atmosphere/pressure", ("pressure_psf", P.T_PRESS)),
), TRUTH_COLORS)
TRUTH_SOURCES = tuple(range(P.N_TRUTH))

LINK_SOURCES = ("lateness_us", "compute_us", "round_trip_us", "late", "dropped",
                "cmd_pitch_rad", "cmd_yaw_rad")
LINK_GROUPS = colored((
    group("/link/timing", ("lateness_us", "lateness_us"), ("compute_us", "compute_us"),
          ("round_trip_us", "round_trip_us")),
    group("/link/counts", ("late", "late"), ("dropped", "dropped")),
    group("/link/cmd_applied", ("cmd_pitch_deg", "cmd_pitch_rad", D),
          ("cmd_yaw_deg", "cmd_yaw_rad", D)),
), LINK_COLORS)
ERROR_GROUP = group("/fsw/estimate/error_pct", ("thrust_err_pct", 0), ("mass_err_pct", 1),
                    colors=FSW_COLORS)

Q_TARGET_ENTITY = "/plant/aero/q_target"
NOZZLE_LIMITS_ENTITY = "/plant/nozzle_limits"
DEADLINE_ENTITY = "/link/deadline"


def reference_lines(scenario, linked: bool) -> tuple[ReferenceLines, ...]:
    """The lines each view is checked against: q-alpha's limits, the targeted q at burnout
    (the scenario's fsw.q_desired_psf), the nozzle's stops and, linked, the command deadline."""
    stop = math.degrees(ACT_POS_LIMIT_RAD)
    red = (220, 40, 40)
    lines = [QALPHA_LINES,
             ReferenceLines(NOZZLE_LIMITS_ENTITY, (f"stop_+{stop:g}_deg", f"stop_-{stop:g}_deg"),
                            (stop, -stop), (red, red))]
    if scenario is not None:
        lines.append(ReferenceLines(Q_TARGET_ENTITY, ("q_desired_psf",),
                                    (float(scenario["fsw.q_desired_psf"]),), ((150, 150, 150),)))
    if linked:
        lines.append(ReferenceLines(DEADLINE_ENTITY, ("command_deadline_us",),
                                    (COMMAND_DELAY_NS / 1000.0,), (red,)))
    return tuple(lines)
