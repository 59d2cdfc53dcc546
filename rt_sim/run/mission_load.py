"""The mission data load rtsim hands the flight software: this truth vehicle as a launch
program knows it before flight (flight_sw/mission.py, docs/MISSION.md).

A program weighs the assembled vehicle, measures the motor lot's Isp and the grain
temperature (from which the ballisticians predict the burn rate, or the whole trace), and
flies a balloon before launch. Each of these is the truth value plus its knowledge error, the
scenario's ``mission.*_error_pct``; a Monte Carlo draws both (rt_sim/studies/dispersions.toml).

* weights: the truth burnout and propellant masses times (1 + error);
* Isp: the truth Isp times (1 + error);
* burn rate: the truth motor's (``propulsion.burn_rate_scale``, times KBURN2 of a "scaled"
  profile) times (1 + error). With ``mission.trace`` the lot's predicted trace is handed over
  instead: the truth profile and its low-order modes at that burn rate, without the trace's
  random residual (``propulsion.shape_pct``), which no prediction has;
* sounding (``mission.sounding = "measured"``): the truth wind profile every
  ``mission.sounding_step_ft``,
  plus its change between the balloon and the flight: an independent wind-model profile
  (rt_sim/plant/wind.py) times ``mission.sounding_change``; with
  ``mission.sounding_pressure = "measured"`` also the truth's pressure at each level (US
  1976) times (1 + ``mission.sounding_pressure_error_pct`` / 100).
"""
from __future__ import annotations

import math
import os
import tempfile

import numpy as np

from flight_sw.mission import Mission, read_mission
from flight_sw.options import OptionError
from rt_sim.plant import kernel as plant
from rt_sim.plant.atmosphere import atmosphere
from rt_sim.plant.model import TruthModel, design_thrust_table
from rt_sim.plant.thrust import G_FPS2, ISP_S, burn_rate
from rt_sim.plant.wind import model_wind_table, wind_vector_fps
from rt_sim.scenario import KNOWLEDGE_ERRORS, Scenario

SOUNDING_TOP_FT = 100_000.0    # the wind model's and thesis99's top
CHANGE_SEED_OFFSET = 7_919     # the change's model profile: another seed than any truth's


def mission_for(scn: Scenario, model: TruthModel, path: str | None = None) -> Mission | None:
    """The data load of ``scn`` (None with ``mission.load = "none"``), or the user's file
    ``path`` (``rtsim fly --mission``; refused beside ``mission.load = "vehicle"``)."""
    if path is not None:
        if scn["mission.load"] != "none":
            raise OptionError(f"--mission {path}: the scenario derives a data load too "
                              f"(mission.load = {scn['mission.load']!r}); choose one")
        return read_mission(path)
    if scn["mission.load"] == "none":
        if scn["mission.sounding"] == "none":
            return None
        return Mission(**measured_sounding(scn, model),     # the nominal vehicle's load
                       name=f"{scn.name}: the day's sounding")
    tab = model.thrust_tab
    m0 = float(tab[0, 2])
    # a sliver (propulsion.sliver_pct) stays on board unburned: weighed as propellant, not
    # as burnout weight, and unknown before flight
    s = 0.01 * scn["propulsion.sliver_pct"]
    m_bo = (float(tab[-1, 2]) - s * m0) / (1.0 - s)
    err = {k: 0.01 * scn[f"mission.{k}_error_pct"] for k in KNOWLEDGE_ERRORS}
    isp_truth = ISP_S * scn["propulsion.isp_scale"]
    burn_rate_truth = scn["propulsion.burn_rate_scale"] * (
        scn["propulsion.kburn2"] if scn["propulsion.profile"] == "scaled" else 1.0)
    fields = dict(burnout_weight_lb=m_bo * G_FPS2 * (1.0 + err["burnout_weight"]),
                  propellant_weight_lb=(m0 - m_bo) * G_FPS2 * (1.0 + err["propellant_weight"]),
                  isp_s=isp_truth * (1.0 + err["isp"]),
                  hump_sigma_pct=scn["mission.hump_sigma_pct"],
                  residual_sigma_pct=scn["mission.residual_sigma_pct"],
                  residual_tau_s=scn["mission.residual_tau_s"],
                  design_shear_per_kft=scn["mission.design_shear_per_kft"],
                  name=f"{scn.name}: the truth vehicle as weighed and measured")
    if scn["mission.trace"]:
        # the truth's design motor (KBURN2 and the burn rate included) at the burn rate
        # predicted for it
        trace = burn_rate(design_thrust_table(scn), 1.0 + err["burn_rate"])
        fields.update(trace_t_s=tuple(trace[:, 0].tolist()),
                      trace_thrust_lbf=tuple(trace[:, 1].tolist()))
    else:
        fields["burn_rate_scale"] = burn_rate_truth * (1.0 + err["burn_rate"])
    if scn["mission.sounding"] == "measured":
        fields.update(measured_sounding(scn, model))
    return Mission(**fields)


def write_mission(mission: Mission | None, run_id: str, folder: str | None = None
                  ) -> str | None:
    """The data load as a file for a flight-software process, in ``folder`` (the run's
    credential folder, which the next rtsim start removes if the run was killed), else a
    temporary file; removed with the run by ``remove_mission``. None without one."""
    if mission is None:
        return None
    fd, path = tempfile.mkstemp(prefix=f"rtsim-{run_id}-mission-", suffix=".toml", dir=folder)
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        f.write(mission.to_toml())
    return path


def remove_mission(path: str | None) -> None:
    if path is not None:
        try:
            os.unlink(path)
        except OSError:
            pass


def measured_sounding(scn: Scenario, model: TruthModel) -> dict[str, tuple]:
    """The sounding's fields of the data load (``Mission.sounding_*``): the truth wind at the
    reporting levels plus the change between the balloon and the flight, and with
    ``mission.sounding_pressure = "measured"`` the truth's pressure there, off by its error."""
    step = scn["mission.sounding_step_ft"]
    alt = np.arange(0.0, SOUNDING_TOP_FT + 0.5 * step, step)
    fx, fy = model.params[plant.P_WIND_X], model.params[plant.P_WIND_X + 1]
    w = np.array([wind_vector_fps(model.wind_tab, a) for a in alt]) * np.array([fx, fy])
    change = scn["mission.sounding_change"]
    if change > 0.0:
        ch = model_wind_table(scn["mission.sounding_seed"] + CHANGE_SEED_OFFSET,
                              scn["wind.length_ft"])
        w = w + change * np.array([wind_vector_fps(ch, a) for a in alt])
    speed = np.hypot(w[:, 0], w[:, 1])
    toward = np.degrees(np.arctan2(w[:, 1], w[:, 0]))
    out = dict(sounding_alt_ft=tuple(alt.tolist()), sounding_speed_fps=tuple(speed.tolist()),
               sounding_toward_deg=tuple(float(math.fmod(d + 360.0, 360.0)) for d in toward))
    if scn["mission.sounding_pressure"] == "measured":
        k = 1.0 + 0.01 * scn["mission.sounding_pressure_error_pct"]
        out["sounding_pressure_psf"] = tuple(k * atmosphere(float(a))[1] for a in alt)
    return out
