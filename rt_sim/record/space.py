"""The 3-D view of a flight (``/plant/space``): the path flown, the body axis as an arrow,
the ghost axes every GHOST_EVERY_S and the scale arrows."""
from __future__ import annotations

import numpy as np
import rerun as rr

from links.messages import FRAME_S
from links.rr_log import frames_of, ns_of, time_columns
from rt_sim.plant import kernel as P

SPACE = "/plant/space"
ARROW_FT = 6000.0                 # body-axis arrow length: visible at the path's 80 kft scale
GHOST_EVERY_S = 5.0
PATH_COLOR = (80, 160, 255)
ARROW_COLOR = (255, 120, 40)
PATH_EVERY = round(0.05 / FRAME_S)   # frames per 3D path point (20 Hz is smooth at this scale)
ARROW_EVERY = round(0.1 / FRAME_S)  # frames per body-axis arrow (10 Hz)
SCALE_FT = 20_000.0


def log_scale_axes(rec: rr.RecordingStream) -> None:
    """The 3-D view's scale: 20,000 ft arrows downrange, crossrange and up from the pad."""
    rec.log(f"{SPACE}/scale", rr.Arrows3D(
        origins=np.zeros((3, 3)), vectors=np.eye(3) * SCALE_FT,
        labels=[f"downrange {SCALE_FT:,.0f} ft", f"crossrange {SCALE_FT:,.0f} ft",
                f"up {SCALE_FT:,.0f} ft"],
        colors=[[200, 60, 60], [60, 160, 60], [60, 90, 220]]), static=True)



def positions(truth: np.ndarray) -> np.ndarray:
    """Earth-frame points (x downrange, y crossrange, z up), ft."""
    return np.stack([truth[:, P.T_DOWNRANGE], truth[:, P.T_CROSSRANGE], truth[:, P.T_ALT]], 1)


def body_axes(truth: np.ndarray) -> np.ndarray:
    """Unit body x axis in the earth frame from theta (pitch plane) and psi (out of it)."""
    th, ps = truth[:, P.T_THETA], truth[:, P.T_PSI]
    return np.stack([np.cos(ps) * np.cos(th), np.sin(ps), np.cos(ps) * np.sin(th)], 1)


def log_path(rec: rr.RecordingStream, t_s: float, pts: np.ndarray) -> None:
    """The path flown up to ``t_s``, as one strip stamped ``t_s``: the 3D view's latest-at
    query then shows the path up to the time cursor, and the arrow the pose at it."""
    rec.send_columns(f"{SPACE}/path", indexes=time_columns(frames_of([t_s]), ns_of([t_s])),
                     columns=rr.LineStrips3D.columns(strips=[pts]))


def log_vehicle(rec: rr.RecordingStream, t_s: np.ndarray, pts: np.ndarray, axes: np.ndarray) -> None:
    """The body axis as an arrow at each given time (one arrow per row)."""
    rec.send_columns(f"{SPACE}/vehicle", indexes=time_columns(frames_of(t_s), ns_of(t_s)),
                     columns=rr.Arrows3D.columns(origins=pts, vectors=axes * ARROW_FT))


def declare_space(rec: rr.RecordingStream) -> None:
    rec.log(SPACE, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log(f"{SPACE}/path", rr.LineStrips3D.from_fields(radii=[-1.5], colors=[PATH_COLOR]),
            static=True)
    rec.log(f"{SPACE}/vehicle", rr.Arrows3D.from_fields(radii=[-2.5], colors=[ARROW_COLOR]),
            static=True)


def log_path_batch(rec: rr.RecordingStream, t_s: np.ndarray, truth: np.ndarray) -> None:
    pts, axes = positions(truth), body_axes(truth)
    sub = np.arange(0, len(t_s), PATH_EVERY)                   # 20 points a second
    per_s = round(1.0 / FRAME_S)
    ends = list(range(per_s - 1, len(t_s), per_s))
    if not ends or ends[-1] != len(t_s) - 1:
        ends.append(len(t_s) - 1)
    for i in ends:                                              # the path so far, each second
        log_path(rec, float(t_s[i]), np.vstack([pts[sub[sub < i]], pts[i]]))
    every = ARROW_EVERY                                         # the arrow each 0.1 s
    log_vehicle(rec, t_s[::every], pts[::every], axes[::every])
    log_ghost_axes(rec, t_s, truth)


def log_ghost_axes(rec: rr.RecordingStream, t_s: np.ndarray, truth: np.ndarray) -> None:
    """The body axis every GHOST_EVERY_S along the whole path (static: needs the flight)."""
    if len(t_s) == 0:
        return
    pts, axes = positions(truth), body_axes(truth)
    ghost = np.unique(np.searchsorted(t_s, np.arange(0.0, t_s[-1] + 1e-9, GHOST_EVERY_S)))
    ghost = ghost[ghost < len(t_s)]
    rec.log(f"{SPACE}/axes_every_5s", rr.Arrows3D(origins=pts[ghost], vectors=axes[ghost] * ARROW_FT,
                                                  colors=[[170, 170, 170]], radii=[-1.5]),
            static=True)
