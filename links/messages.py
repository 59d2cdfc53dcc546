"""The messages plant and flight software exchange: the only types both sides share.

Frames and sign conventions (documented again, byte by byte, in PROTOCOL.md):

* Earth frame E: flat, non-rotating; x downrange (the nominal pitch plane), y crossrange,
  z up (so y = z cross x). Origin at the launch point; altitude = z.
* Body frame B: the aerospace FRD convention: x along the roll axis (nose), y to the right,
  z down, with B's x-z plane the pitch plane when the vehicle flies in E's x-z plane.
  Pitch rate q (about +y) positive nose up; yaw rate r (about +z) positive nose right.
  Angle of attack alpha = atan2(w, u), sideslip beta = asin(v / V) for body velocity (u, v, w).
* Attitude quaternion ``quat_be`` = (w, x, y, z), rotating body vectors into E:
  v_E = q * v_B * conj(q).  A vertical launch (theta = 90 deg) has the nose along +E z.
* Nozzle deflections (command and pickoff), radians: positive pitch deflection produces a
  positive (nose-up) pitching moment, positive yaw deflection a positive (nose-right) yawing
  moment. The thrust unit vector in B is (cos dp cos dy, -sin dy, sin dp cos dy).
* Time: integer nanoseconds since ignition (t = 0). Sensor frame k is stamped t_k = k * 10 ms;
  its IMU increments cover (t_{k-1}, t_k]. The command answering frame k takes effect at
  t_k + 5 ms and is held until the next command takes effect.

Units are US customary: ft, ft/s, rad, s.
"""
from __future__ import annotations

from dataclasses import dataclass

FRAME_PERIOD_NS = 10_000_000      # control cycle T = 10 ms (SPEC Sec. 1)
COMMAND_DELAY_NS = 5_000_000      # computational delay: command effective at t_k + 5 ms (Sec. 6.1)
STEERING_DIVIDER = 10             # steering cycle Ts = 10 T = 100 ms

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


@dataclass(frozen=True, slots=True)
class ImuFrame:
    """IMU output for one control cycle, body axes, at the IMU station.

    ``dv_body_fps``: integral of specific force (gravity excluded, lever arm included) over the
    cycle. ``dtheta_body_rad``: integral of body rate over the cycle. Nozzle pickoffs are the
    measured actuator positions at ``t_ns``.
    """

    t_ns: int
    dv_body_fps: Vec3
    dtheta_body_rad: Vec3
    nozzle_pitch_rad: float
    nozzle_yaw_rad: float


@dataclass(frozen=True, slots=True)
class NavFrame:
    """Navigation solution at ``t_ns``: earth-frame position, earth-relative velocity, attitude."""

    t_ns: int
    pos_ft: Vec3
    vel_fps: Vec3
    alt_ft: float
    quat_be: Quat


@dataclass(frozen=True, slots=True)
class SensorFrame:
    """What the plant publishes every control cycle."""

    seq: int
    imu: ImuFrame
    nav: NavFrame

    @property
    def t_ns(self) -> int:
        return self.imu.t_ns


@dataclass(frozen=True, slots=True)
class NozzleCommand:
    """The flight software's answer to sensor frame ``seq``: commanded deflections, radians.

    ``t_ns`` repeats the stamp of the sensor frame it answers; the plant applies it at
    ``t_ns + COMMAND_DELAY_NS``.
    """

    seq: int
    t_ns: int
    pitch_rad: float
    yaw_rad: float


NEUTRAL_COMMAND = NozzleCommand(seq=-1, t_ns=0, pitch_rad=0.0, yaw_rad=0.0)
