"""Sensor models: the plant's ideal sensor outputs turned into the frame the flight software sees
(the sensor vector of links.messages.SENSOR_FIELDS; the linked modes send it as a SensorFrame).

docs/REFERENCE.md, "Sensors and navigation", says what each signal is and which of the
thesis's sections it serves (Sec. 4.2.1, Eq. 4.6 and Appendix C, Sec. 6.1). The IMU increments
come out of the kernel ideal; this module adds the scenario's errors (``sensors.noise =
"realistic"``; the thesis models none): accelerometer and gyro bias, white noise and
quantization (pulse quantization with the residual carried to the next frame, as a real pulse
counter does), and small navigation errors. All draws come from one generator seeded by the
scenario, drawn in a fixed order every frame, so a run is reproducible. Off by default.
``sensor_vector`` is the numba kernel; ``SensorModel`` holds its state.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from numba import njit

from links.jit import KERNEL
from links.messages import (FRAME_S, SV_AID_MASS, SV_AID_THRUST, SV_ALT, SV_DTH, SV_DV, SV_NOZ_P,
                            SV_NOZ_Y, SV_POS, SV_QUAT, SV_VEL)
from rt_sim.plant import kernel as plant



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


# SensorErrors as the kernel's parameter vector
E_ACCEL_BIAS, E_ACCEL_NOISE, E_DV_QUANTUM, E_GYRO_BIAS, E_GYRO_NOISE, E_DTH_QUANTUM, \
    E_NAV_VEL, E_NAV_POS, E_NAV_ATT, E_ANY = range(10)
# sensor-model state: biases drawn once, quantization residuals
M_ACCEL_BIAS, M_GYRO_BIAS, M_DV_RESID, M_DTH_RESID = 0, 3, 6, 9
N_MODEL_STATE = 12
NOISE_PER_FRAME = 14           # dv 3, dtheta 3, velocity 3, position 3, attitude 2

assert (plant.O_DV, plant.O_DTH, plant.O_NOZ_P, plant.O_NOZ_Y, plant.O_POS, plant.O_VEL,
        plant.O_ALT, plant.O_QUAT) == (SV_DV, SV_DTH, SV_NOZ_P, SV_NOZ_Y, SV_POS, SV_VEL, SV_ALT,
                                       SV_QUAT), "the kernel's sensor outputs lead the vector"


@njit(**KERNEL)
def _quantize(out, i0, resid, r0, quantum):
    """Pulse quantization of out[i0:i0+3]: whole quanta out, the remainder carried."""
    if quantum <= 0.0:
        return
    for i in range(3):
        total = out[i0 + i] + resid[r0 + i]
        q = np.rint(total / quantum) * quantum           # half to even, as Python's round
        resid[r0 + i] = total - q
        out[i0 + i] = q


@njit(**KERNEL)
def sensor_vector(ideal, noise, k, err, mstate, out):
    """Sensor vector of frame ``k`` (links.messages.SENSOR_FIELDS order; the aiding fields are
    left NaN) from the kernel's ideal outputs, the errors ``err`` and the frame's normals
    ``noise[k]`` (read only when there are errors: without, ``noise`` may be one row);
    updates the quantization residuals in ``mstate``."""
    for i in range(plant.N_SENSOR):
        out[i] = ideal[i]
    out[SV_AID_THRUST] = math.nan
    out[SV_AID_MASS] = math.nan
    if err[E_ANY] == 0.0:
        return
    n = noise[k]
    sq = math.sqrt(FRAME_S)
    for i in range(3):
        out[SV_DV + i] = (ideal[SV_DV + i] + mstate[M_ACCEL_BIAS + i] * FRAME_S
                          + n[i] * err[E_ACCEL_NOISE] * sq)
        out[SV_DTH + i] = (ideal[SV_DTH + i] + mstate[M_GYRO_BIAS + i] * FRAME_S
                           + n[3 + i] * err[E_GYRO_NOISE] * sq)
        out[SV_VEL + i] = ideal[SV_VEL + i] + n[6 + i] * err[E_NAV_VEL]
        out[SV_POS + i] = ideal[SV_POS + i] + n[9 + i] * err[E_NAV_POS]
    _quantize(out, SV_DV, mstate, M_DV_RESID, err[E_DV_QUANTUM])
    _quantize(out, SV_DTH, mstate, M_DTH_RESID, err[E_DTH_QUANTUM])
    out[SV_ALT] = out[SV_POS + 2]
    if err[E_NAV_ATT] > 0.0:
        # a small rotation error about body y and z (pitch and yaw): q * dq, renormalised
        w1, x1, y1, z1 = ideal[SV_QUAT], ideal[SV_QUAT + 1], ideal[SV_QUAT + 2], ideal[SV_QUAT + 3]
        w2, x2 = 1.0, 0.0
        y2 = 0.5 * (n[12] * err[E_NAV_ATT])
        z2 = 0.5 * (n[13] * err[E_NAV_ATT])
        r0 = w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2
        r1 = w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2
        r2 = w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2
        r3 = w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2
        norm = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2 + r3 * r3)
        out[SV_QUAT] = r0 / norm
        out[SV_QUAT + 1] = r1 / norm
        out[SV_QUAT + 2] = r2 / norm
        out[SV_QUAT + 3] = r3 / norm


class SensorModel:
    """Stateful shell (biases, quantization residuals, the frames' normals) around the kernel.

    All draws come from one generator, in a fixed order: the six biases, then NOISE_PER_FRAME
    normals per frame, drawn for the whole flight before it starts (the stream is the same as
    drawing frame by frame).
    """

    BLOCK_FRAMES = 512

    def __init__(self, errors: SensorErrors, seed: int, n_frames: int):
        self.errors = e = errors
        rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5E5]))
        self.err = np.array([e.accel_bias_fps2, e.accel_noise_fps_rtHz, e.dv_quantum_fps,
                             e.gyro_bias_rps, e.gyro_noise_rad_rtHz, e.dtheta_quantum_rad,
                             e.nav_vel_noise_fps, e.nav_pos_noise_ft, e.nav_att_noise_rad,
                             1.0 if e.any else 0.0])
        self.state = np.zeros(N_MODEL_STATE)
        self.state[M_ACCEL_BIAS:M_ACCEL_BIAS + 3] = rng.standard_normal(3) * e.accel_bias_fps2
        self.state[M_GYRO_BIAS:M_GYRO_BIAS + 3] = rng.standard_normal(3) * e.gyro_bias_rps
        rows = -(-max(n_frames, 1) // self.BLOCK_FRAMES) * self.BLOCK_FRAMES if e.any else 1
        self.noise = (rng.standard_normal((rows, NOISE_PER_FRAME)) if e.any
                      else np.zeros((1, NOISE_PER_FRAME)))

    def vector(self, k: int, ideal: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Frame ``k``'s sensor vector into ``out`` (aiding fields NaN)."""
        sensor_vector(ideal, self.noise, k, self.err, self.state, out)
        return out


def make_sensor_model(noise: str, seed: int, n_frames: int) -> SensorModel:
    return SensorModel(ERROR_SETS[noise], seed, n_frames)
