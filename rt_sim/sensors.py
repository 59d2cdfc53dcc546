"""Sensor models: the plant's ideal sensor outputs turned into the link's SensorFrame.

SPEC Sec. 5. The IMU increments come out of the kernel ideal; this module adds the scenario's
errors (``sensors.noise = "realistic"``): accelerometer and gyro bias, white noise and
quantization (pulse quantization with the residual carried to the next frame, as a real pulse
counter does), and small navigation errors. All draws come from one generator seeded by the
scenario, drawn in a fixed order every frame, so a run is reproducible. Off by default.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from links.messages import ImuFrame, NavFrame, SensorFrame
from rt_sim import plant

FRAME_S = 0.01


@dataclass(frozen=True)
class SensorErrors:
    accel_bias_fps2: float = 0.0        # per axis, drawn once (1 sigma)
    accel_noise_fps_rtHz: float = 0.0   # velocity random walk, ft/s/sqrt(s)
    dv_quantum_fps: float = 0.0
    gyro_bias_rps: float = 0.0
    gyro_noise_rad_rtHz: float = 0.0    # angle random walk, rad/sqrt(s)
    dtheta_quantum_rad: float = 0.0
    nav_vel_noise_fps: float = 0.0
    nav_pos_noise_ft: float = 0.0
    nav_att_noise_rad: float = 0.0

    @property
    def any(self) -> bool:
        return any(v != 0.0 for v in self.__dict__.values())


# A tactical-grade strapdown IMU and an aided navigation solution: 50 micro-g and 1 deg/h
# biases, 0.01 ft/s/sqrt(s) and 0.005 deg/sqrt(s) random walks, 0.001 ft/s and 1 microrad pulses.
REALISTIC = SensorErrors(
    accel_bias_fps2=50e-6 * 32.174,
    accel_noise_fps_rtHz=0.01,
    dv_quantum_fps=0.001,
    gyro_bias_rps=np.radians(1.0) / 3600.0,
    gyro_noise_rad_rtHz=np.radians(0.005),
    dtheta_quantum_rad=1e-6,
    nav_vel_noise_fps=0.05,
    nav_pos_noise_ft=1.0,
    nav_att_noise_rad=2e-5,
)

ERROR_SETS = {"off": SensorErrors(), "realistic": REALISTIC}


class SensorModel:
    """Stateful shell (biases, quantization residuals, generator) around the ideal outputs."""

    def __init__(self, errors: SensorErrors, seed: int):
        self.errors = errors
        self._rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5E5]))
        e = errors
        self._accel_bias = self._rng.standard_normal(3) * e.accel_bias_fps2
        self._gyro_bias = self._rng.standard_normal(3) * e.gyro_bias_rps
        self._dv_resid = np.zeros(3)
        self._dth_resid = np.zeros(3)

    @staticmethod
    def _quantize(value: np.ndarray, resid: np.ndarray, quantum: float) -> np.ndarray:
        if quantum <= 0.0:
            return value
        total = value + resid
        out = np.round(total / quantum) * quantum
        resid[:] = total - out
        return out

    def frame(self, seq: int, t_ns: int, out: np.ndarray) -> SensorFrame:
        """SensorFrame ``seq`` stamped ``t_ns`` from the kernel's sensor vector ``out``."""
        dv = out[plant.O_DV:plant.O_DV + 3]
        dth = out[plant.O_DTH:plant.O_DTH + 3]
        pos = out[plant.O_POS:plant.O_POS + 3]
        vel = out[plant.O_VEL:plant.O_VEL + 3]
        quat = out[plant.O_QUAT:plant.O_QUAT + 4]
        e = self.errors
        if e.any:
            n = self._rng.standard_normal(12)
            sq = np.sqrt(FRAME_S)
            dv = self._quantize(dv + self._accel_bias * FRAME_S + n[0:3] * e.accel_noise_fps_rtHz * sq,
                                self._dv_resid, e.dv_quantum_fps)
            dth = self._quantize(dth + self._gyro_bias * FRAME_S + n[3:6] * e.gyro_noise_rad_rtHz * sq,
                                 self._dth_resid, e.dtheta_quantum_rad)
            vel = vel + n[6:9] * e.nav_vel_noise_fps
            pos = pos + n[9:12] * e.nav_pos_noise_ft
            if e.nav_att_noise_rad > 0.0:
                # a small rotation error about body y and z (pitch and yaw)
                quat = _perturb(quat, 0.0, self._rng.standard_normal() * e.nav_att_noise_rad,
                                self._rng.standard_normal() * e.nav_att_noise_rad)
        imu = ImuFrame(t_ns=t_ns,
                       dv_body_fps=(float(dv[0]), float(dv[1]), float(dv[2])),
                       dtheta_body_rad=(float(dth[0]), float(dth[1]), float(dth[2])),
                       nozzle_pitch_rad=float(out[plant.O_NOZ_P]),
                       nozzle_yaw_rad=float(out[plant.O_NOZ_Y]))
        nav = NavFrame(t_ns=t_ns,
                       pos_ft=(float(pos[0]), float(pos[1]), float(pos[2])),
                       vel_fps=(float(vel[0]), float(vel[1]), float(vel[2])),
                       alt_ft=float(pos[2]),
                       quat_be=(float(quat[0]), float(quat[1]), float(quat[2]), float(quat[3])))
        return SensorFrame(seq=seq, imu=imu, nav=nav)


def _perturb(q: np.ndarray, ax: float, ay: float, az: float) -> np.ndarray:
    """q * dq for a small body rotation (ax, ay, az), renormalised."""
    dq = np.array([1.0, 0.5 * ax, 0.5 * ay, 0.5 * az])
    w1, x1, y1, z1 = q
    w2, x2, y2, z2 = dq
    r = np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                  w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                  w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                  w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])
    return r / np.linalg.norm(r)


def make_sensor_model(noise: str, seed: int) -> SensorModel:
    return SensorModel(ERROR_SETS[noise], seed)
