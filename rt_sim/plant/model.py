"""The truth model of one scenario: parameter vector, tables and initial state for the kernel.

Plain Python, built once before the clock starts. ``TruthModel.frame`` is the thin call into the
pure kernel ``rt_sim.plant.kernel.plant_frame``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from links.messages import FRAME_S
from rt_sim.plant import kernel as plant
from rt_sim.plant import vehicle
from rt_sim.plant.thrust import (burn_rate, burnout_time, disperse_motor, make_profile,
                                 motor_modes, perturb_shape)
from rt_sim.plant.thrust_trace import trace_profile
from rt_sim.plant.wind import (kernel_wind_table, make_wind_table, model_wind_table,
                               wind_direction_unit)
from rt_sim.scenario import PLANT_SCHEMA, Scenario

STEP_OPTION = PLANT_SCHEMA["plant.step_ms"]


@dataclass
class TruthModel:
    params: np.ndarray
    thrust_tab: np.ndarray
    wind_tab: np.ndarray
    ca_tab: np.ndarray
    cn_tab: np.ndarray
    xcp_tab: np.ndarray
    launch_angle_rad: float
    t_burnout_s: float

    def initial_state(self) -> np.ndarray:
        x = np.zeros(plant.N_STATE)
        x[plant.S_QUAT:plant.S_QUAT + 4] = plant.initial_quaternion(self.launch_angle_rad)
        return x

    def kernel_tables(self) -> tuple:
        """The kernel's parameter vector and tables, in its argument order."""
        return (self.params, self.thrust_tab, self.wind_tab, self.ca_tab, self.cn_tab,
                self.xcp_tab)

    def frame(self, state: np.ndarray, k: int, cmd_prev: np.ndarray, cmd_new: np.ndarray):
        """(state at t_k, commands) -> (state, sensor_out, truth_out) at t_{k+1}."""
        return plant.plant_frame(state, k, cmd_prev, cmd_new, self.params, self.thrust_tab,
                                 self.wind_tab, self.ca_tab, self.cn_tab, self.xcp_tab)

    def truth_at(self, state: np.ndarray, t_s: float) -> np.ndarray:
        out = np.empty(plant.N_TRUTH)
        plant.truth_outputs(t_s, state, self.params, self.thrust_tab, self.wind_tab,
                            self.ca_tab, self.cn_tab, self.xcp_tab, out)
        return out

    def frames_to_burnout(self, extra_s: float = 0.0) -> int:
        """Number of frames whose end reaches burnout (plus ``extra_s``)."""
        return int(math.ceil(round((self.t_burnout_s + extra_s) / FRAME_S, 9)))


def build_params(*, gravity: bool = True, vacuum: bool = False, slave: bool = False,
                 wind_vector_unit: np.ndarray | None = None,
                 step_ms: float = STEP_OPTION.default) -> np.ndarray:
    p = np.zeros(plant.N_PARAM)
    p[plant.P_S] = vehicle.REF_AREA_FT2
    p[plant.P_A_EXIT] = vehicle.NOZZLE_EXIT_AREA_FT2
    p[plant.P_LENGTH] = vehicle.LENGTH_FT
    p[plant.P_XCG0] = vehicle.XCG_LIFTOFF_FT
    p[plant.P_XCG1] = vehicle.XCG_BURNOUT_FT
    p[plant.P_XIMU] = vehicle.X_IMU_FT
    p[plant.P_M0] = vehicle.M0_SLUG
    p[plant.P_MF] = vehicle.MF_SLUG
    p[plant.P_G] = vehicle.G_FPS2 if gravity else 0.0
    p[plant.P_WN] = vehicle.ACT_WN_RPS
    p[plant.P_ZETA] = vehicle.ACT_ZETA
    p[plant.P_POS_LIM] = vehicle.ACT_POS_LIMIT_RAD
    p[plant.P_RATE_LIM] = vehicle.ACT_RATE_LIMIT_RPS
    if wind_vector_unit is not None:
        p[plant.P_WIND_X:plant.P_WIND_X + 3] = wind_vector_unit
    p[plant.P_VACUUM] = 1.0 if vacuum else 0.0
    p[plant.P_SLAVE] = 1.0 if slave else 0.0
    p[plant.P_RAIL_FT] = vehicle.RAIL_LENGTH_FT
    p[plant.P_INERTIA_K] = 1.0
    STEP_OPTION.coerce("plant.step_ms", step_ms)      # a step that does not divide 5 ms: refused
    p[plant.P_STEP_S] = step_ms * 1e-3
    return p


def design_thrust_table(scn: Scenario) -> np.ndarray:
    """The scenario's motor before its random residual, Isp and masses: the named profile (or
    your trace: rt_sim/plant/thrust_trace.py), its low-order modes and its burn rate. The
    lot's predicted trace is this at the predicted burn rate (rt_sim/run/mission_load.py)."""
    if scn["propulsion.profile"] == "trace":
        tab = trace_profile(scn["propulsion.trace_file"])
    else:
        tab = make_profile(scn["propulsion.profile"], kburn2=scn["propulsion.kburn2"],
                           gradient_pct=scn["propulsion.gradient_pct"])
    tab = motor_modes(tab, scn["propulsion.progressivity_pct"], scn["propulsion.hump_pct"],
                      scn["propulsion.sliver_pct"])
    return burn_rate(tab, scn["propulsion.burn_rate_scale"])


def truth_thrust_table(scn: Scenario) -> np.ndarray:
    """The scenario's motor: its named profile, modes and burn rate (design_thrust_table), the
    shape perturbation, Isp, propellant and dry mass (rt_sim/plant/thrust.py)."""
    tab = design_thrust_table(scn)
    if scn["propulsion.shape_pct"] > 0.0:
        tab = perturb_shape(tab, scn["propulsion.shape_pct"] / 100.0,
                            scn["propulsion.shape_tau_s"], scn["propulsion.shape_seed"])
    return disperse_motor(tab, isp_scale=scn["propulsion.isp_scale"],
                          propellant_scale=scn["propulsion.propellant_scale"],
                          dry_mass_scale=scn["mass.dry_scale"])


def truth_wind(scn: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """The kernel's wind table and its (x, y, z) factors (rt_sim/plant/wind.py)."""
    if scn["wind.profile"] == "model":
        tab = model_wind_table(scn["wind.seed"], scn["wind.length_ft"], scn["wind.gust_fps"],
                               scn["wind.gust_alt_ft"], scn["wind.gust_depth_ft"],
                               scn["wind.gust_direction_deg"])
        return tab, np.array([scn["wind.scale"], scn["wind.scale"], 0.0])
    tab = kernel_wind_table(make_wind_table(scn["wind.profile"]))
    return tab, wind_direction_unit(scn["wind.direction"]) * scn["wind.scale"]


def disperse_params(p: np.ndarray, scn: Scenario, thrust_tab: np.ndarray) -> None:
    """The dispersed vehicle's masses, CG, inertia and actuator into the parameter vector."""
    p[plant.P_M0] = thrust_tab[0, 2]
    p[plant.P_MF] = thrust_tab[-1, 2]
    p[plant.P_XCG0] += scn["mass.xcg_shift_ft"]
    p[plant.P_XCG1] += scn["mass.xcg_shift_ft"]
    p[plant.P_INERTIA_K] = scn["mass.inertia_scale"]
    p[plant.P_WN] *= scn["actuator.wn_scale"]
    p[plant.P_ZETA] *= scn["actuator.zeta_scale"]
    p[plant.P_BIAS_P] = math.radians(scn["actuator.bias_pitch_deg"])
    p[plant.P_BIAS_Y] = math.radians(scn["actuator.bias_yaw_deg"])


def aero_tables(scn: Scenario) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """CA(M), CN_alpha(M) and the centre of pressure (rt_sim/plant/vehicle.py), dispersed."""
    ca, cn, xcp = (vehicle.CA_TABLE.copy(), vehicle.CN_ALPHA_TABLE.copy(),
                   vehicle.XCP_TABLE.copy())
    ca[:, 1] *= scn["aero.ca_scale"]
    cn[:, 1] *= scn["aero.cn_alpha_scale"]
    xcp[:, 1] += scn["aero.xcp_shift_ft"]
    return ca, cn, xcp


def build_truth_model(scn: Scenario, *, gravity: bool = True, vacuum: bool = False,
                      aero: bool = True, slave: bool = False) -> TruthModel:
    """The truth model of a scenario. ``gravity``/``vacuum``/``aero``/``slave`` are test switches."""
    thrust_tab = truth_thrust_table(scn)
    wind_tab, wind_factors = truth_wind(scn)
    params = build_params(gravity=gravity, vacuum=vacuum, slave=slave,
                          wind_vector_unit=wind_factors, step_ms=scn["plant.step_ms"])
    disperse_params(params, scn, thrust_tab)
    ca, cn, xcp = aero_tables(scn)
    if not aero:
        ca = np.zeros_like(ca)
        cn = np.zeros_like(cn)
    return TruthModel(params=params, thrust_tab=thrust_tab, wind_tab=wind_tab,
                      ca_tab=np.ascontiguousarray(ca), cn_tab=np.ascontiguousarray(cn),
                      xcp_tab=np.ascontiguousarray(xcp),
                      launch_angle_rad=math.radians(scn["launch.angle_deg"]),
                      t_burnout_s=float(burnout_time(thrust_tab)))
