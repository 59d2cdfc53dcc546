"""The flight software core: one 10 ms control cycle per ``step(imu, nav)``.

Pure: no clocks, no I/O, no knowledge of the plant. The same object runs in-process (batch
campaigns) and behind the zenoh link (flight_sw/__main__.py). Per call, in data-flow order:

  sensors -> vehicle estimate -> rate and alpha estimators -> [every 10th call: thrust-mass
  estimator -> steering (kick program | predictive | logarithmic | exponential) -> alpha
  command] -> flare-in -> attitude or alpha control -> nozzle command

Time is the sensor frame's stamp; the launch maneuver runs for t < 12 s, steering after it.
"""
from __future__ import annotations

import math

from flight_sw import vehicle_model as vm
from flight_sw.alpha_command import AlphaCommand, RAMP_S
from flight_sw.alpha_estimator import AlphaEstimator
from flight_sw.config import FswConfig
from flight_sw.control import Controller
from flight_sw.fixed_steering import ExponentialSteering, LogarithmicSteering
from flight_sw.launch import T_KICK_S, KickProgram
from flight_sw.navigation import nav_angles, wrap_pi
from flight_sw.predictive import PredictiveSteering
from flight_sw.predictor import scaled_table
from flight_sw.prelaunch import build_reference
from flight_sw.rate_estimator import RateEstimator
from flight_sw.thrust_mass import ThrustMassEstimator
from flight_sw.vehicle_estimate import estimate_vehicle
from flight_sw.wind_estimator import WindEstimator
from links.messages import STEERING_DIVIDER, ImuFrame, NavFrame, NozzleCommand

T_CONTROL_S = 0.01
T_STEER_S = 0.1
FLARE_CYCLES = 10           # a steering command change is parcelled over 10 control cycles

PHASE_PAD, PHASE_KICK, PHASE_STEER, PHASE_TERMINAL = 0, 1, 2, 3
PHASE_NAMES = ("pad", "kick", "steering", "terminal")

_REFERENCES: dict[float, object] = {}


def reference_for(q_desired_psf: float):
    """Prelaunch reference for a Q_desired, computed once per process."""
    ref = _REFERENCES.get(q_desired_psf)
    if ref is None:
        ref = _REFERENCES[q_desired_psf] = build_reference(q_desired_psf)
    return ref


class FlightSoftware:
    """One instance per flight. ``step`` is the only entry point during flight."""

    def __init__(self, cfg: FswConfig | None = None):
        self.cfg = cfg = cfg or FswConfig()
        self.ref = reference_for(cfg.q_desired_psf)
        self.rate_est = RateEstimator(T_CONTROL_S)
        self.alpha_est = AlphaEstimator(T_CONTROL_S)
        self.tm_est = ThrustMassEstimator(T_STEER_S, cfg.ca_scale, cfg.pressure_scale)
        self.ctrl = Controller(T_CONTROL_S)
        self.wind_est = WindEstimator(T_CONTROL_S) if cfg.estimator_mode == "wind" else None
        self.alpha_cmd = AlphaCommand(kst_scale=cfg.kst_scale,
                                      qalpha_limit_deg_psf=cfg.qalpha_limit_deg_psf,
                                      t_start_s=T_KICK_S)
        if cfg.steering == "predictive":
            self.steering = PredictiveSteering(cfg)
        elif cfg.steering == "logarithmic":
            self.steering = LogarithmicSteering(self.ref.gamma_kickf, self.ref.log_slope)
        else:
            self.steering = ExponentialSteering(self.ref.gamma_kickf, self.ref.exp_gamma_cmdf,
                                                self.ref.exp_ks)
        self.kick: KickProgram | None = None
        self.cycle = 0
        self.dvx_sum = 0.0
        self.lifted_off = False
        self.phase = PHASE_PAD
        self.mass_est = vm.M0_SLUG
        self.thrust_est = 0.0
        self.gamma_c = math.nan
        self.alpha_c_target = (0.0, 0.0)     # latest steering output
        self.alpha_c_prev = (0.0, 0.0)       # the one before, for the flare-in
        self.flare_k = FLARE_CYCLES
        self.e_bias0 = (0.0, 0.0)
        self.t_burnout_est = self.ref.t_burnout_s
        self.speed_prev = 0.0
        self.tlm: dict[str, float] = {}

    def warm_up(self) -> None:
        """Before the clock starts, run every code path a flight takes once, on a throwaway
        instance: numba kernels compile (or load), Python's first calls are paid. A first
        predictive update costs seconds cold, 50 us warm; a cold first step, milliseconds."""
        spare = FlightSoftware(self.cfg)
        r = self.ref
        g = vm.G_FPS2
        for k in range(12):                                  # on the pad: kick code paths
            imu = ImuFrame(k * 10_000_000, (g * 0.01, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0, 0.0)
            nav = NavFrame(k * 10_000_000, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0,
                           (0.0, math.sqrt(0.5), 0.0, math.sqrt(0.5)))
            spare.step(imu, nav, k)
        c, s_ = math.cos(0.5 * r.gamma_kickf), math.sin(0.5 * r.gamma_kickf)
        vel = (r.v_kick_fps * math.cos(r.gamma_kickf), 0.0, r.v_kick_fps * math.sin(r.gamma_kickf))
        for k in range(1200, 1212):                          # steering, a predictive update
            imu = ImuFrame(k * 10_000_000, (1.2, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0, 0.0)
            nav = NavFrame(k * 10_000_000, (0.0, 0.0, r.alt_kick_ft), vel, r.alt_kick_ft,
                           (0.0, c, 0.0, s_))
            spare.lifted_off = True
            spare.step(imu, nav, k)

    # ---- the control cycle ---------------------------------------------------------------
    def step(self, imu: ImuFrame, nav: NavFrame, seq: int = -1) -> NozzleCommand:
        t = imu.t_ns * 1e-9
        ang = nav_angles(nav)
        if self.kick is None:
            self.kick = KickProgram(ang.theta, self.ref.theta_0, self.ref.gamma_kickf,
                                    self.ref.kick_t_s, self.ref.kick_gamma)
        if not self.lifted_off and (ang.speed_fps > 1.0 or nav.alt_ft > 1.0):
            self.lifted_off = True
        aided = self.cfg.true_thrust_mass and math.isfinite(imu.aid_mass_slug)
        mass = imu.aid_mass_slug if aided else self.mass_est
        thrust = imu.aid_thrust_lbf if aided else self.thrust_est
        speed_air = self._air_speed(ang)
        veh = estimate_vehicle(mass, thrust, speed_air, ang.alt_ft, self.cfg.ca_scale,
                               self.cfg.pressure_scale)

        nozzle = (imu.nozzle_pitch_rad, imu.nozzle_yaw_rad)
        dth = (imu.dtheta_body_rad[1], imu.dtheta_body_rad[2])
        rates = self.rate_est.update(dth[0], dth[1], tuple(self.alpha_est.alpha), nozzle,
                                     veh.m_alpha, veh.m_delta, veh.inertia_slug_ft2)
        alpha = self.alpha_est.update(dth, imu.dv_body_fps, tuple(self.rate_est.accel), nozzle,
                                      ang.theta, ang.psi, ang.gamma, ang.chi, veh)
        self.dvx_sum += imu.dv_body_fps[0]
        if self.wind_est is not None:
            self.wind_est.update(alpha, (wrap_pi(ang.theta - ang.gamma), wrap_pi(ang.psi - ang.chi)),
                                 ang.gamma, ang.speed_fps, veh.qbar_psf)

        if self.cycle > 0 and self.cycle % STEERING_DIVIDER == 0:
            self._steering_cycle(t, ang, veh, rates, aided, imu)
        self.cycle += 1

        if t < T_KICK_S:
            self.phase = PHASE_KICK if self.lifted_off else PHASE_PAD
            theta_c = self.kick.theta_cmd(t, ang.gamma)
            err = (wrap_pi(theta_c - ang.theta), wrap_pi(0.0 - ang.psi))
            self.e_bias0 = err
            cmd = self.ctrl.attitude(err, rates, mass)
            alpha_c = (0.0, 0.0)
        else:
            # flare-in: parcel the latest steering change over the following control cycles
            self.flare_k = min(self.flare_k + 1, FLARE_CYCLES)
            alpha_c = self._current_alpha_c()
            bias_f = max(0.0, 1.0 - (t - T_KICK_S) / RAMP_S)        # E_bias ramps out (Sec. 3.6)
            err = tuple(alpha_c[i] - alpha[i] + bias_f * self.e_bias0[i] for i in range(2))
            cmd = self.ctrl.alpha(err, rates, mass)
        self._telemetry(t, ang, veh, rates, alpha, alpha_c, cmd, mass, thrust)
        return NozzleCommand(seq=seq, t_ns=imu.t_ns, pitch_rad=cmd[0], yaw_rad=cmd[1])

    def _air_speed(self, ang) -> float:
        """The speed the drag terms use: earth-relative as in the thesis, or air-relative."""
        if self.wind_est is None:
            return ang.speed_fps
        return self.wind_est.air_speed(ang.speed_fps, ang.gamma)

    # ---- the steering cycle (10 Hz) --------------------------------------------------------
    def _steering_cycle(self, t, ang, veh, rates, aided, imu) -> None:
        w = math.hypot(rates[0], rates[1])
        est = self.tm_est.update(self.dvx_sum, self._air_speed(ang), ang.alt_ft, w, t,
                                 self.lifted_off)
        self.dvx_sum = 0.0
        self.mass_est, self.thrust_est = est.mass_slug, est.thrust_vac_lbf
        mass = imu.aid_mass_slug if aided else self.mass_est
        thrust = imu.aid_thrust_lbf if aided else self.thrust_est
        # time to go and tailoff from the estimates (the nominal table scaled by KB)
        f_nom = vm.nominal_thrust_at_mass(vm.NOMINAL_THRUST_TABLE, mass)
        kb = thrust / f_nom if f_nom > 1.0 else 1.0
        in_tailoff = mass < vm.NOMINAL_THRUST_TABLE[-2, 2]
        if not in_tailoff and kb > 0.2:
            self.t_burnout_est = t + float(scaled_table(vm.NOMINAL_THRUST_TABLE, mass, kb)[-1, 0])
        t_go = self.t_burnout_est - t
        if t >= T_KICK_S - 1e-9:
            if isinstance(self.steering, PredictiveSteering):
                self.gamma_c = self.steering.step(t, ang.gamma_elev, ang.alt_ft, ang.speed_fps,
                                                  self.speed_prev, mass, thrust)
            else:
                self.gamma_c = self.steering.step(t)
            a_c = self.alpha_cmd.step(t, self.gamma_c, ang.gamma_elev, veh, ang.speed_fps, t_go,
                                      in_tailoff, T_STEER_S)
            self.alpha_c_prev = self._current_alpha_c()
            self.alpha_c_target = (a_c, 0.0)
            self.flare_k = 0
            self.phase = PHASE_TERMINAL if (in_tailoff or t_go < 3.0) else PHASE_STEER
        self.speed_prev = ang.speed_fps

    def _current_alpha_c(self) -> tuple[float, float]:
        """The flared-in alpha command: the latest steering change, flare_k tenths of the way."""
        f = self.flare_k / FLARE_CYCLES
        return tuple(self.alpha_c_prev[i] + f * (self.alpha_c_target[i] - self.alpha_c_prev[i])
                     for i in range(2))

    def _telemetry(self, t, ang, veh, rates, alpha, alpha_c, cmd, mass, thrust) -> None:
        tl = self.tlm
        tl["t_s"] = t
        tl["phase"] = float(self.phase)
        tl["gamma_rad"] = ang.gamma
        tl["theta_rad"] = ang.theta
        tl["gamma_cmd_rad"] = self.gamma_c
        tl["alpha_est_rad"] = alpha[0]
        tl["alpha_y_est_rad"] = alpha[1]
        tl["alpha_cmd_rad"] = alpha_c[0]
        tl["rate_q_est_rps"] = rates[0]
        tl["rate_r_est_rps"] = rates[1]
        tl["nozzle_cmd_pitch_rad"] = cmd[0]
        tl["nozzle_cmd_yaw_rad"] = cmd[1]
        tl["thrust_est_lbf"] = self.thrust_est
        tl["mass_est_slug"] = self.mass_est
        tl["qbar_est_psf"] = veh.qbar_psf
        tl["kc"] = self.ctrl.kc
        tl["t_burnout_est_s"] = self.t_burnout_est
        if self.wind_est is not None:
            tl["wind_x_est_fps"] = self.wind_est.w_x
            tl["wind_y_est_fps"] = self.wind_est.w_y
        if isinstance(self.steering, PredictiveSteering):
            tl["gamma_p_rad"] = self.steering.gamma_p
            upd = self.steering.last_update
            if upd is not None:
                tl["gamma_sim1_rad"] = upd.gamma_sim1
                tl["gamma_sim2_rad"] = upd.gamma_sim2
                tl["q1_psf"] = upd.q1_psf
                tl["q2_psf"] = upd.q2_psf
                tl["gamma_sim_a_rad"] = upd.gamma_sim_a
                tl["gamma_sim_b_rad"] = upd.gamma_sim_b
                tl["kb"] = upd.kb
