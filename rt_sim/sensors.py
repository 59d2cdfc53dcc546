"""Sensor models: the plant's ideal sensor outputs turned into the link's SensorFrame.

SPEC Sec. 5. The IMU increments come out of the kernel ideal; this module adds the scenario's
errors (``sensors.noise = "realistic"``): accelerometer and gyro bias, white noise and
quantization (pulse quantization with the residual carried to the next frame, as a real pulse
counter does), and small navigation errors. All draws come from one generator seeded by the
scenario, drawn in a fixed order every frame, so a run is reproducible. Off by default.
"""
from __future__ import annotations

import math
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
    """Stateful shell (biases, quantization residuals, generator) around the ideal outputs.

    Per-frame work is plain float arithmetic on lists: numpy's per-call overhead on 3-vectors
    costs more than the arithmetic (this runs 4,320 times a flight, 1,000s of flights a
    campaign). Normals are drawn in blocks; the stream is the same as drawing per frame.
    """

    NOISE_PER_FRAME = 14           # dv 3, dtheta 3, velocity 3, position 3, attitude 2
    BLOCK_FRAMES = 512

    def __init__(self, errors: SensorErrors, seed: int):
        self.errors = errors
        self._rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5E5]))
        e = errors
        self._accel_bias = (self._rng.standard_normal(3) * e.accel_bias_fps2).tolist()
        self._gyro_bias = (self._rng.standard_normal(3) * e.gyro_bias_rps).tolist()
        self._dv_resid = [0.0, 0.0, 0.0]
        self._dth_resid = [0.0, 0.0, 0.0]
        self._block: list = []
        self._i = 0

    def _noise(self) -> list:
        if self._i >= len(self._block):
            self._block = self._rng.standard_normal(
                (self.BLOCK_FRAMES, self.NOISE_PER_FRAME)).tolist()
            self._i = 0
        row = self._block[self._i]
        self._i += 1
        return row

    @staticmethod
    def _quantize(values, resid: list, quantum: float) -> list:
        """Pulse quantization: whole quanta out, the remainder carried to the next frame."""
        if quantum <= 0.0:
            return values
        out = []
        for i, v in enumerate(values):
            total = v + resid[i]
            q = round(total / quantum) * quantum
            resid[i] = total - q
            out.append(q)
        return out

    def frame(self, seq: int, t_ns: int, out: np.ndarray) -> SensorFrame:
        """SensorFrame ``seq`` stamped ``t_ns`` from the kernel's sensor vector ``out``."""
        v = out.tolist()
        dv = v[plant.O_DV:plant.O_DV + 3]
        dth = v[plant.O_DTH:plant.O_DTH + 3]
        pos = v[plant.O_POS:plant.O_POS + 3]
        vel = v[plant.O_VEL:plant.O_VEL + 3]
        quat = v[plant.O_QUAT:plant.O_QUAT + 4]
        e = self.errors
        if e.any:
            n = self._noise()
            sq = math.sqrt(FRAME_S)
            ab, gb = self._accel_bias, self._gyro_bias
            dv = self._quantize([dv[i] + ab[i] * FRAME_S + n[i] * e.accel_noise_fps_rtHz * sq
                                 for i in range(3)], self._dv_resid, e.dv_quantum_fps)
            dth = self._quantize([dth[i] + gb[i] * FRAME_S + n[3 + i] * e.gyro_noise_rad_rtHz * sq
                                  for i in range(3)], self._dth_resid, e.dtheta_quantum_rad)
            vel = [vel[i] + n[6 + i] * e.nav_vel_noise_fps for i in range(3)]
            pos = [pos[i] + n[9 + i] * e.nav_pos_noise_ft for i in range(3)]
            if e.nav_att_noise_rad > 0.0:
                # a small rotation error about body y and z (pitch and yaw)
                quat = _perturb(quat, 0.0, n[12] * e.nav_att_noise_rad,
                                n[13] * e.nav_att_noise_rad)
        imu = ImuFrame(t_ns, (dv[0], dv[1], dv[2]), (dth[0], dth[1], dth[2]),
                       v[plant.O_NOZ_P], v[plant.O_NOZ_Y])
        nav = NavFrame(t_ns, (pos[0], pos[1], pos[2]), (vel[0], vel[1], vel[2]), pos[2],
                       (quat[0], quat[1], quat[2], quat[3]))
        return SensorFrame(seq, imu, nav)


def _perturb(q, ax: float, ay: float, az: float) -> list:
    """q * dq for a small body rotation (ax, ay, az), renormalised."""
    w1, x1, y1, z1 = q
    w2, x2, y2, z2 = 1.0, 0.5 * ax, 0.5 * ay, 0.5 * az
    r = [w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
         w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
         w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
         w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2]
    norm = math.sqrt(sum(c * c for c in r))
    return [c / norm for c in r]


def make_sensor_model(noise: str, seed: int) -> SensorModel:
    return SensorModel(ERROR_SETS[noise], seed)
