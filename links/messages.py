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

import math
from dataclasses import dataclass
from enum import IntEnum

FRAME_PERIOD_NS = 10_000_000      # control cycle T = 10 ms: one frame (docs/ARCHITECTURE.md)
COMMAND_DELAY_NS = 5_000_000      # computational delay: command effective at t_k + 5 ms (Sec. 6.1)
STEERING_DIVIDER = 10             # steering cycle Ts = 10 T = 100 ms
FRAME_S = FRAME_PERIOD_NS / 1e9   # the frame period in seconds, for sim-time arithmetic
STEER_PERIOD_S = STEERING_DIVIDER * FRAME_S   # the steering cycle, s (0.1)


def frame_time_s(k: int) -> float:
    """t_k in seconds, from integer nanoseconds (1.9, not 1.9000000000000001, for k = 190)."""
    return k * FRAME_PERIOD_NS / 1e9

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


@dataclass(frozen=True, slots=True)
class ImuFrame:
    """IMU output for one control cycle, body axes, at the IMU station.

    ``dv_body_fps``: integral of specific force (gravity excluded, lever arm included) over the
    cycle. ``dtheta_body_rad``: integral of body rate over the cycle. Nozzle pickoffs are the
    measured actuator positions at ``t_ns``.

    ``aid_thrust_lbf`` / ``aid_mass_slug``: truth vacuum thrust and mass, NaN unless the
    scenario asks to feed the flight software truth (``fsw.true_thrust_mass``, thesis Sec. 7.6);
    a study aid, not something a real IMU has.
    """

    t_ns: int
    dv_body_fps: Vec3
    dtheta_body_rad: Vec3
    nozzle_pitch_rad: float
    nozzle_yaw_rad: float
    aid_thrust_lbf: float = math.nan
    aid_mass_slug: float = math.nan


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


# The sensor frame flattened to one float64 vector, in the order of the wire layout
# (links/PROTOCOL.md, SENSOR): what numba kernels on either side take instead of the objects.
# THE sensor layout, defined once: per field of the SENSOR payload (its name on the wire,
# links/layouts.py derives the wire layout from this), the names of its float64 slots here.
SENSOR_LAYOUT: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("dv_body_fps", ("dv_x_fps", "dv_y_fps", "dv_z_fps")),
    ("dtheta_body_rad", ("dtheta_x_rad", "dtheta_y_rad", "dtheta_z_rad")),
    ("nozzle_pitch_rad", ("nozzle_pitch_rad",)),
    ("nozzle_yaw_rad", ("nozzle_yaw_rad",)),
    ("pos_ft", ("pos_x_ft", "pos_y_ft", "pos_z_ft")),
    ("vel_fps", ("vel_x_fps", "vel_y_fps", "vel_z_fps")),
    ("alt_ft", ("alt_ft",)),
    ("quat_be", ("quat_w", "quat_x", "quat_y", "quat_z")),
    ("aid_thrust_lbf", ("aid_thrust_lbf",)),
    ("aid_mass_slug", ("aid_mass_slug",)),
)
# The flat names of the vector's slots, and the slot where each field starts.
SENSOR_FIELDS: tuple[str, ...] = tuple(slot for _, slots in SENSOR_LAYOUT for slot in slots)
_SLOT = {name: SENSOR_FIELDS.index(slots[0]) for name, slots in SENSOR_LAYOUT}
SV_DV, SV_DTH = _SLOT["dv_body_fps"], _SLOT["dtheta_body_rad"]                      # 0, 3
SV_NOZ_P, SV_NOZ_Y = _SLOT["nozzle_pitch_rad"], _SLOT["nozzle_yaw_rad"]             # 6, 7
SV_POS, SV_VEL, SV_ALT = _SLOT["pos_ft"], _SLOT["vel_fps"], _SLOT["alt_ft"]         # 8, 11, 14
SV_QUAT = _SLOT["quat_be"]                                                          # 15
SV_AID_THRUST, SV_AID_MASS = _SLOT["aid_thrust_lbf"], _SLOT["aid_mass_slug"]        # 19, 20
N_SENSOR_VECTOR = len(SENSOR_FIELDS)


def flatten_sensor(imu: ImuFrame, nav: NavFrame) -> tuple[float, ...]:
    """The frame's values in SENSOR_FIELDS order."""
    return (*imu.dv_body_fps, *imu.dtheta_body_rad, imu.nozzle_pitch_rad, imu.nozzle_yaw_rad,
            *nav.pos_ft, *nav.vel_fps, nav.alt_ft, *nav.quat_be, imu.aid_thrust_lbf,
            imu.aid_mass_slug)


def unflatten_sensor(seq: int, t_ns: int, v) -> SensorFrame:
    """SensorFrame ``seq`` stamped ``t_ns`` from a vector in SENSOR_FIELDS order."""
    v = [float(x) for x in v]
    return SensorFrame(seq, ImuFrame(t_ns, (v[0], v[1], v[2]), (v[3], v[4], v[5]), v[6], v[7],
                                     v[19], v[20]),
                       NavFrame(t_ns, (v[8], v[9], v[10]), (v[11], v[12], v[13]), v[14],
                                (v[15], v[16], v[17], v[18])))


# --------------------------------------------------------------------------------------------
# Link-control messages (appended with links/wire.py; byte layouts in links/PROTOCOL.md).
# The integer codes below are wire values: never renumber them, only add.
# --------------------------------------------------------------------------------------------


class Role(IntEnum):
    """Who sent a message."""

    PLANT = 1
    FSW = 2


class HelloStatus(IntEnum):
    """``Hello.status``: a request (fsw -> plant) or the plant's answer."""

    REQUEST = 0
    ACCEPTED = 1
    REFUSED = 2


class RefuseReason(IntEnum):
    """``Hello.reason`` when ``status == REFUSED`` (``NONE`` otherwise)."""

    NONE = 0
    VERSION = 1        # protocol version mismatch
    RUN_ID = 2         # the hello names another run
    ROLE = 3           # the sender is not a flight computer
    TIMING = 4         # frame period / command delay expected by the fsw differ from the plant's
    BUSY = 5           # the plant already has a flight computer and refuses a second one


class LinkState(IntEnum):
    """``Heartbeat.state``: what the sender is doing."""

    IDLE = 0           # up, waiting for the handshake or the start of the run
    RUNNING = 1        # flying: sensor frames / commands are flowing
    ENDING = 2         # the run is over, shutting down


class EndReason(IntEnum):
    """``EndOfRun.reason``."""

    UNSPECIFIED = 0
    BURNOUT = 1        # the boost phase ended normally (motor burnout)
    COMPLETED = 2      # the scenario's end time was reached
    ABORT = 3          # the flight software (or the plant's limits) aborted the flight
    INTERRUPTED = 4    # operator interrupt (Ctrl-C / SIGTERM)
    PEER_LOST = 5      # the other side disappeared (liveliness lost / deadline missed too often)
    ERROR = 6          # an internal error ended the run
    GROUND_IMPACT = 7  # the vehicle hit the ground


@dataclass(frozen=True, slots=True)
class Hello:
    """Handshake: the flight software sends one (``status == REQUEST``), the plant answers.

    ``software`` (<= 32 bytes UTF-8), ``run_id`` (<= 32 bytes) and ``recording_id`` (<= 64 bytes)
    travel NUL-padded. ``frame_period_ns`` / ``command_delay_ns``: in a request, what the flight
    software expects (0 = no expectation); in the plant's answer, what the plant runs.
    ``seq``/``t_ns`` are the frame header's: a per-sender hello counter and the sender's sim time.
    """

    role: int
    software: str
    run_id: str
    recording_id: str = ""
    status: int = HelloStatus.REQUEST
    reason: int = RefuseReason.NONE
    proto_version: int = 3          # links.wire.PROTOCOL_VERSION
    capabilities: int = 0
    frame_period_ns: int = 0
    command_delay_ns: int = 0
    seq: int = 0
    t_ns: int = 0


@dataclass(frozen=True, slots=True)
class Heartbeat:
    """Sent by either side on its control key (about 1 Hz is plenty; liveliness does the rest).

    ``t_ns``: the sender's sim time (0 before ignition); ``mono_ns``: the sender's monotonic
    clock (``time.monotonic_ns()``), only meaningful to the sender (echo / drift checks).
    """

    seq: int
    t_ns: int
    role: int
    state: int = LinkState.IDLE
    mono_ns: int = 0


@dataclass(frozen=True, slots=True)
class EndOfRun:
    """The sender ends the run. ``last_seq``: the last sensor seq published (plant) or answered
    (fsw); ``detail``: free text, <= 48 bytes UTF-8."""

    seq: int
    t_ns: int
    role: int
    reason: int
    last_seq: int = 0
    detail: str = ""


# --------------------------------------------------------------------------------------------
# Flight-software telemetry (optional, fsw -> plant): the flight software's internal signals
# for the bench's recording and summary. THE vocabulary of the flight software's signals: the
# wire layout (links/wire.py), the flight software's telemetry row (flight_sw/state.py) and
# every recording derive from this list. One f64 per name, in this order on the wire; the
# order is part of the protocol (PROTOCOL.md, TELEMETRY): never reorder, only append (and an
# append changes the payload size, so it needs a new protocol version).
# NaN means "not available" (e.g. gamma_cmd_rad before steering starts).
# --------------------------------------------------------------------------------------------

TELEMETRY_NAMES: tuple[str, ...] = (
    "phase",                  # 0 pad, 1 kick, 2 steering, 3 terminal (as a float)
    "gamma_rad",              # flight path angle (navigation)
    "theta_rad",              # pitch attitude (navigation)
    "gamma_cmd_rad",          # commanded flight path angle (steering output)
    "gamma_p_rad",            # predictive steering: propagated flight path angle gamma_p
    "alpha_est_rad",          # estimated angle of attack (pitch plane)
    "alpha_y_est_rad",        # estimated yaw-plane angle of attack (-beta)
    "alpha_cmd_rad",          # commanded angle of attack (after the flare-in)
    "rate_q_est_rps",         # estimated pitch rate
    "rate_r_est_rps",         # estimated yaw rate
    "nozzle_cmd_pitch_rad",   # nozzle pitch command sent for this frame
    "nozzle_cmd_yaw_rad",     # nozzle yaw command sent for this frame
    "thrust_est_lbf",         # estimated vacuum thrust
    "mass_est_slug",          # estimated mass
    "qbar_est_psf",           # estimated dynamic pressure
    "kc",                     # control gain K_c (rad of nozzle per rad of error)
    "t_burnout_est_s",        # estimated burnout time since ignition
    "kb",                     # thrust scale factor KB (estimated / nominal thrust)
    "gamma_sim1_rad",         # predictor: start flight path angle of trial trajectory 1
    "gamma_sim2_rad",         # predictor: start flight path angle of trial trajectory 2
    "q1_psf",                 # predictor: dynamic pressure at burnout of trial 1
    "q2_psf",                 # predictor: dynamic pressure at burnout of trial 2
    "gamma_sim_a_rad",        # predictor: flight path angle giving Q_desired at point A
    "gamma_sim_b_rad",        # predictor: gamma_sim_a propagated to point B (after the delay)
    # protocol version 2
    "drag_scale_est",         # adaptive drag model: the factor KD on the stored drag (1: fixed)
    "wind_x_est_fps",         # wind estimate, earth x (downrange); NaN without the wind estimator
    "wind_y_est_fps",         # wind estimate, earth y (crossrange); NaN without the wind estimator
    # protocol version 3
    "sounding_factor",        # the factor the sounding's winds are flown times, as the in-flight
                              # check set it (1: as loaded); NaN without a sounding
)

_TELEMETRY_INDEX = {name: i for i, name in enumerate(TELEMETRY_NAMES)}


@dataclass(frozen=True, slots=True)
class FswTelemetry:
    """The flight software's internal signals for sensor frame ``seq`` (stamped ``t_ns``, the
    frame's t_k). ``values[i]`` is the value of ``TELEMETRY_NAMES[i]``; NaN = not available."""

    seq: int
    t_ns: int
    values: tuple[float, ...]

    @classmethod
    def from_dict(cls, seq: int, t_ns: int, d: dict) -> "FswTelemetry":
        """Values by name; names missing from ``d`` are NaN, names not in TELEMETRY_NAMES are
        ignored."""
        nan = math.nan
        return cls(seq, t_ns, tuple(float(d.get(name, nan)) for name in TELEMETRY_NAMES))

    def as_dict(self) -> dict[str, float]:
        """``{name: value}`` in TELEMETRY_NAMES order (NaN included)."""
        return dict(zip(TELEMETRY_NAMES, self.values))

    def __getitem__(self, name: str) -> float:
        return self.values[_TELEMETRY_INDEX[name]]
