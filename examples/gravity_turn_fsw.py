"""A second flight software, written only against links/: a plain gravity-turn attitude hold.

It imports nothing from flight_sw (and could be written in C from links/PROTOCOL.md alone):
hold the launch attitude for 2 s, pitch over to 80 deg by 5 s, then point the body along the
earth-relative velocity (a zero-alpha gravity turn) with attitude-plus-rate feedback. No
estimators, no steering to an end condition: the dynamic pressure at burnout is whatever the
turn gives. Run it under the simulator with

    rtsim fly nominal --mode lockstep --fsw "python examples/gravity_turn_fsw.py"

rtsim passes the run id and endpoint as RTSIM_RUN_ID and RTSIM_ENDPOINT.
"""
from __future__ import annotations

import math
import os
import sys

from links.messages import NozzleCommand
from links.transport import FswLink, HandshakeError
from links.zenoh_config import make_config

K_ATT = 3.5          # rad nozzle per rad attitude error
K_RATE_S = 0.25      # rate feedback, s
LIMIT = math.radians(6.0)
T = 0.01


def pitch_plane(nav):
    w, a, b, c = nav.quat_be
    theta = math.atan2(2.0 * (a * c - w * b), 1.0 - 2.0 * (b * b + c * c))
    psi = -math.asin(max(-1.0, min(1.0, 2.0 * (a * b + w * c))))
    vx, vy, vz = nav.vel_fps
    speed = math.sqrt(vx * vx + vy * vy + vz * vz)
    gamma = math.atan2(vz, vx) if speed > 1.0 else theta
    return theta, psi, gamma, speed


def theta_command(t, theta0, gamma):
    if t < 2.0:
        return theta0
    if t < 5.0:
        return theta0 + (math.radians(80.0) - theta0) * (t - 2.0) / 3.0
    return gamma


def main() -> int:
    run_id, endpoint = os.environ["RTSIM_RUN_ID"], os.environ["RTSIM_ENDPOINT"]
    # the run's credential: rtsim hands its path over (links/auth.py, PROTOCOL.md section 2)
    conf = make_config("fsw", connect=[endpoint],
                       credential_file=os.environ.get("RTSIM_CREDENTIAL_FILE"))
    link = FswLink(run_id, config=conf, software="gravity-turn 1.0")
    try:
        link.hello(timeout_s=30.0)
    except HandshakeError as exc:
        print(f"gravity_turn_fsw: {exc}", file=sys.stderr)
        return 4
    theta0 = None
    try:
        while True:
            frame = link.recv_sensor(timeout_s=1.0)
            if frame is None:
                return 0 if link.peer_end_of_run is not None else 3
            theta, psi, gamma, _speed = pitch_plane(frame.nav)
            if theta0 is None:
                theta0 = theta
            t = frame.t_ns * 1e-9
            q = frame.imu.dtheta_body_rad[1] / T
            r = frame.imu.dtheta_body_rad[2] / T
            dp = K_ATT * ((theta_command(t, theta0, gamma) - theta) - K_RATE_S * q)
            dy = K_ATT * ((0.0 - psi) - K_RATE_S * r)
            link.send_command(NozzleCommand(frame.seq, frame.t_ns,
                                            max(-LIMIT, min(LIMIT, dp)),
                                            max(-LIMIT, min(LIMIT, dy))))
    finally:
        link.close()


if __name__ == "__main__":
    sys.exit(main())
