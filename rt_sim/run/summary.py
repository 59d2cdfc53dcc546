"""Flight summaries: the numbers the thesis tabulates, from the recorded histories, and the
typed summary of a flight that holds them (``FlightSummary``).

Q_err = q at burnout - Q_desired; max q-alpha and its time; burnout state; thrust and mass
estimation errors for t > 16 s (Table 4-2), up to the start of tailoff, where a percentage of
a vanishing thrust stops meaning anything.

``FlightSummary`` is built once per flight: ``rt_sim.run.flight.finish_record`` fills the
flight's own fields (and, past burnout, the thesis's numbers, ``add_burnout_numbers``), the
linked modes (rt_sim/run/linked.py) their link fields. It reads as a read-only mapping over
its present fields (a field that is None is absent), as the dict it replaced did, and
``as_dict()`` is the JSON ``rtsim fly --summary`` writes (rt_sim/strict_json.py).
"""
from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from links.messages import FRAME_S, STEERING_DIVIDER
from rt_sim.plant import kernel as plant
from rt_sim.plant.vehicle import ACT_POS_LIMIT_RAD, ACT_RATE_LIMIT_RPS
from rt_sim.run.outcome import exit_status, flight_outcome


EST_WINDOW_START_S = 16.0


@dataclass(frozen=True)
class Fault:
    """Why a flight stopped being trustworthy: the first fault declared."""

    reason: str         # e.g. "flight software lost (liveliness)", "plant state not finite"
    frame: int          # the frame it was declared at
    t_s: float          # that frame's time, s
    policy: str         # fault.fsw_loss policy applied: "hold", "center", "abort"; or "none"

    @classmethod
    def of(cls, fault: Fault | Mapping) -> Fault:
        """A ``Fault`` from itself or from the {reason, frame, t_s, policy} dict the frame loop
        and the link port declare (rt_sim/run/loop.py, rt_sim/run/ports.py)."""
        if isinstance(fault, Fault):
            return fault
        return cls(fault["reason"], fault["frame"], fault["t_s"], fault["policy"])

    def as_dict(self) -> dict:
        return {"reason": self.reason, "frame": self.frame, "t_s": self.t_s,
                "policy": self.policy}


@dataclass(eq=False)
class FlightSummary(Mapping):
    """One flight's summary. Fields that are None are absent from the mapping and the JSON.

    The mapping is read-only (``s["key"] = v`` raises TypeError); the producers set
    attributes. ``s["fault"]`` is the fault as a dict, as in the JSON. Equality is the
    mapping's: a summary equals a dict with the same present keys and values."""

    # -- the flight
    scenario: str                                   # scenario name
    steering: str                                   # fsw.steering; "external" for --fsw CMD
    mode: str                                       # "batch", "lockstep" or "realtime"
    # -- the thesis's numbers: present only when the flight reached burnout
    q_burnout_psf: float | None = None              # dynamic pressure at burnout
    q_err_psf: float | None = None                  # q at burnout - fsw.q_desired_psf
    max_qalpha_deg_psf: float | None = None         # max q-alpha up to burnout
    t_max_qalpha_s: float | None = None             # its time
    t_burnout_s: float | None = None                # burnout time
    alt_burnout_ft: float | None = None             # altitude at burnout
    v_burnout_fps: float | None = None              # velocity at burnout
    gamma_burnout_deg: float | None = None          # flight-path angle at burnout
    downrange_burnout_ft: float | None = None       # downrange at burnout
    max_qbar_psf: float | None = None               # max dynamic pressure up to burnout
    nozzle_at_limit_frames: int | None = None       # frames 12 s-burnout at a nozzle limit
    thrust_est_max_err_pct: float | None = None     # signed max thrust estimate error, t>16 s
    mass_est_max_err_pct: float | None = None       # signed max mass estimate error, t>16 s
    # -- how it flew (every flight)
    wall_s: float = math.nan                        # wall time of the frame loop
    realtime_factor: float = math.nan               # flown time / wall_s (inf for wall_s 0)
    frames: int = 0                                 # frames flown
    late_commands: int = 0                          # frames whose command came too late
    # -- how it ended: present only when it applies
    interrupted: bool | None = None                 # True: Ctrl-C or SIGTERM ended it early
    aborted: bool | None = None                     # True: the abort policy ended it at a fault
    fault: Fault | None = None                      # the fault, if any
    t_reached_s: float | None = None                # flown time, when it ended before burnout
    t_impact_s: float | None = None                 # ground impact: the end of the first
    downrange_impact_ft: float | None = None        # frame below ground, and its downrange
    outcome: str = ""                               # rt_sim/run/outcome.py, from the above
    # -- linked modes only (rt_sim/run/linked.py)
    run_id: str | None = None                       # the run id both processes log under
    fsw: str | None = None                          # --fsw command, when not the built-in
    startup_s: float | None = None                  # start to the clock's start
    scheduling: str | None = None                   # realtime.elevate(): what was granted
    # realtime, a flight software rtsim started: what the plant gave it (links/realtime.py
    # elevate_process), "normal (why)" where it could not
    fsw_scheduling: str | None = None
    recording_id: str | None = None                 # the Rerun recording id
    # frames dropped by reason (nonzero only), while the flight software was connected
    dropped_frames: dict[str, int] | None = None
    late_arrivals: int | None = None                # commands that came after their deadline
    frame_lateness_us: dict[str, float] | None = None   # {p50, p99, max} (NaN unpaced)
    rtt_us: dict[str, float] | None = None          # round trip {p50, p99, max}
    fsw_exit_status: int | None = None              # the flight-software process's exit status
    # evidence of a second writer on the link, by kind (nonzero only; any is a fault)
    second_writer: dict[str, int] | None = None
    # the guarantees of PROTOCOL.md section 2 that this run's flags turn off, one line each
    door: list[str] | None = None
    recording: str | None = None                    # the .rrd written (recorded linked flights)

    # ---- the read-only mapping over the present fields
    def __getitem__(self, key: str) -> Any:
        if key not in _FIELD_NAMES:
            raise KeyError(key)
        value = getattr(self, key)
        if value is None:
            raise KeyError(key)
        return value.as_dict() if isinstance(value, Fault) else value

    def __iter__(self) -> Iterator[str]:
        return (name for name in _FIELD_NAMES if getattr(self, name) is not None)

    def __len__(self) -> int:
        return sum(1 for _ in self)

    def __repr__(self) -> str:
        present = ", ".join(f"{k}={getattr(self, k)!r}" for k in self)
        return f"FlightSummary({present})"

    def as_dict(self) -> dict:
        """The summary as the JSON-shaped dict: present fields only, the fault and the
        dict-valued fields as (copied) dicts."""
        return {k: dict(v) if isinstance(v, dict) else v for k, v in self.items()}

    def decide_outcome(self, max_late_commands: int | None) -> str:
        """``outcome`` from this summary's own fields (rt_sim/run/outcome.py); returns it.
        ``max_late_commands`` None: no late budget (batch)."""
        self.outcome = flight_outcome(interrupted=bool(self.interrupted),
                                      aborted=bool(self.aborted), fault=self.fault is not None,
                                      impact=self.t_impact_s is not None,
                                      late_commands=self.late_commands,
                                      max_late_commands=max_late_commands).value
        return self.outcome


_FIELD_NAMES = tuple(f.name for f in fields(FlightSummary))


def interp_at(times: np.ndarray, values: np.ndarray, t: float) -> float:
    return float(np.interp(t, times, values))


def signed_max(err: np.ndarray) -> float:
    if err.size == 0:
        return math.nan
    return float(err[int(np.argmax(np.abs(err)))])


NOZZLE_LIMIT_FROM_S = 12.0        # the end of the launch maneuver (t_kick, thesis Sec. 2.5.1)


def nozzle_at_limit(truth: np.ndarray) -> np.ndarray:
    """Per frame (row of ``truth``), True where the nozzle ended it at its position stop, or
    moved at its rate limit for the whole frame (within 0.5 %), on either axis."""
    out = np.zeros(truth.shape[0], dtype=bool)
    step = 0.995 * ACT_RATE_LIMIT_RPS * FRAME_S
    for col in (plant.T_NOZ_P, plant.T_NOZ_Y):
        d = truth[:, col]
        out |= np.abs(d) >= ACT_POS_LIMIT_RAD * (1.0 - 1e-9)
        out[1:] |= np.abs(np.diff(d)) >= step
    return out


def add_burnout_numbers(summ: FlightSummary, times_s: np.ndarray, truth: np.ndarray,
                        fsw_t_s: np.ndarray, thrust_est: np.ndarray, mass_est: np.ndarray,
                        t_burnout_s: float, t_tailoff_s: float, q_desired_psf: float) -> None:
    """The thesis's numbers of a flight that reached burnout, into ``summ``.

    ``truth`` rows are stamped ``times_s``; estimator columns are stamped ``fsw_t_s``."""
    flown = times_s <= t_burnout_s + 1e-9
    qa = truth[flown, plant.T_QALPHA]
    i_max = int(np.argmax(qa))
    q_bo = interp_at(times_s, truth[:, plant.T_QBAR], t_burnout_s)
    summ.q_burnout_psf = q_bo
    summ.q_err_psf = q_bo - q_desired_psf
    summ.max_qalpha_deg_psf = float(qa[i_max])
    summ.t_max_qalpha_s = float(times_s[flown][i_max])
    summ.t_burnout_s = float(t_burnout_s)
    summ.alt_burnout_ft = interp_at(times_s, truth[:, plant.T_ALT], t_burnout_s)
    summ.v_burnout_fps = interp_at(times_s, truth[:, plant.T_VEL], t_burnout_s)
    summ.gamma_burnout_deg = math.degrees(interp_at(times_s, truth[:, plant.T_GAMMA],
                                                    t_burnout_s))
    summ.downrange_burnout_ft = interp_at(times_s, truth[:, plant.T_DOWNRANGE], t_burnout_s)
    summ.max_qbar_psf = float(np.max(truth[flown, plant.T_QBAR]))
    steered = flown & (times_s > NOZZLE_LIMIT_FROM_S + 1e-9)
    summ.nozzle_at_limit_frames = int(np.count_nonzero(nozzle_at_limit(truth)[steered]))
    _t, ef, em = estimate_errors(fsw_t_s, thrust_est, mass_est, times_s, truth, t_tailoff_s,
                                 EST_WINDOW_START_S)
    summ.thrust_est_max_err_pct = signed_max(ef)
    summ.mass_est_max_err_pct = signed_max(em)


def estimate_errors(fsw_t_s: np.ndarray, thrust_est: np.ndarray, mass_est: np.ndarray,
                    truth_t_s: np.ndarray, truth: np.ndarray, t_tailoff_s: float,
                    t_start_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """THE thrust and mass estimate error metric, %: (t, thrust, mass) at each update in
    (``t_start_s``, ``t_tailoff_s``). The summary, the campaign's Table 4-2 and the recording's
    error plot use it with their own start.

    Estimates are updated every steering cycle and describe the cycle just ended: the thrust
    is its mean (compared with truth half a cycle earlier), the mass its end value. Between
    updates they are held, so only the update instants are compared."""
    frame = np.round(fsw_t_s / FRAME_S).astype(np.int64)
    win = (frame % STEERING_DIVIDER == 0) & (fsw_t_s > t_start_s) & (fsw_t_s < t_tailoff_s)
    t_w = fsw_t_s[win]
    f_true = np.interp(t_w - 0.5 * STEERING_DIVIDER * FRAME_S, truth_t_s, truth[:, plant.T_FVAC])
    m_true = np.interp(t_w, truth_t_s, truth[:, plant.T_MASS])
    return (t_w, 100.0 * (thrust_est[win] - f_true) / f_true,
            100.0 * (mass_est[win] - m_true) / m_true)


# ---- the summary as printed (rtsim fly) and shown in the viewer's Run tab ---------------------

SUMMARY_ROWS = (
    ("q at burnout", "q_burnout_psf", "psf", "{:.2f}"),
    ("Q_err", "q_err_psf", "psf", "{:+.2f}"),
    ("max q-alpha", "max_qalpha_deg_psf", "deg psf", "{:.0f}"),
    ("  at", "t_max_qalpha_s", "s", "{:.2f}"),
    ("burnout", "t_burnout_s", "s", "{:.2f}"),
    ("altitude at burnout", "alt_burnout_ft", "ft", "{:.0f}"),
    ("velocity at burnout", "v_burnout_fps", "ft/s", "{:.1f}"),
    ("gamma at burnout", "gamma_burnout_deg", "deg", "{:.2f}"),
    ("thrust est. max err (t>16 s)", "thrust_est_max_err_pct", "%", "{:+.3f}"),
    ("mass est. max err (t>16 s)", "mass_est_max_err_pct", "%", "{:+.3f}"),
    ("nozzle at a limit, 12 s-burnout", "nozzle_at_limit_frames", "frames", "{}"),
    ("wall time", "wall_s", "s", "{:.2f}"),
    ("real-time factor", "realtime_factor", "x", "{:.1f}"),
)


def _cell(fmt: str, value) -> str:
    """``value`` formatted, or ``n/a`` when there is none (None, NaN, +-inf)."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "n/a"
    return fmt.format(value)


# linked modes: {p50, p99, max} in microseconds
LINK_PERCENTILE_ROWS = (("frame lateness, us", "frame_lateness_us"),
                        ("round trip, us", "rtt_us"))


def format_summary(summary: Mapping) -> str:
    """The printed summary of a ``FlightSummary`` (or a dict of its keys)."""
    head = f"{summary['scenario']} / {summary['steering']} / {summary['mode']}"
    lines = [head, "-" * len(head)]
    for label, key, unit, fmt in SUMMARY_ROWS:
        if key in summary:
            lines.append(f"{label:<30} {_cell(fmt, summary[key]):>12} {unit}")
    pct = [(label, summary[key]) for label, key in LINK_PERCENTILE_ROWS if key in summary]
    if pct:
        lines.append(f"{'':<30} {'p50':>12} {'p99':>9} {'max':>9}")
        for label, p in pct:
            p = p or {}
            lines.append(f"{label:<30} {_cell('{:.0f}', p.get('p50')):>12} "
                         f"{_cell('{:.0f}', p.get('p99')):>9} {_cell('{:.0f}', p.get('max')):>9}")
    if "dropped_frames" in summary:
        by_reason = {k: v for k, v in sorted((summary["dropped_frames"] or {}).items()) if v}
        detail = " (" + ", ".join(f"{k} {v}" for k, v in by_reason.items()) + ")" \
            if by_reason else ""
        lines.append(f"{'dropped frames':<30} {sum(by_reason.values()):>12}{detail}")
    for key in ("late_arrivals", "late_commands", "frames"):
        if key in summary:
            lines.append(f"{key.replace('_', ' '):<30} {_cell('{}', summary[key]):>12}")
    fsw_sched = summary.get("fsw_scheduling")
    if fsw_sched and fsw_sched != summary.get("scheduling"):
        lines.append(f"{'fsw scheduling':<30} {fsw_sched}")
    for note in summary.get("door") or ():
        lines.append(f"door open: {note}")
    if summary.get("second_writer"):
        ev = ", ".join(f"{k.replace('_', ' ')} {v}" for k, v in summary["second_writer"].items())
        lines.append(f"{'second writer':<30} {sum(summary['second_writer'].values()):>12} ({ev})")
    if "fault" in summary:
        f = summary["fault"]
        lines.append(f"FAULT at {f['t_s']:.2f} s (frame {f['frame']}): {f['reason']}; "
                     f"policy {f['policy']}")
    if "t_impact_s" in summary:
        lines.append(f"GROUND IMPACT at {summary['t_impact_s']:.2f} s, "
                     f"{summary.get('downrange_impact_ft', math.nan):,.0f} ft downrange")
    elif summary.get("interrupted") or "t_reached_s" in summary:
        lines.append(f"{'INTERRUPTED' if summary.get('interrupted') else 'ENDED'} at "
                     f"{summary.get('t_reached_s', 0.0):.2f} s")
    if "outcome" in summary:
        outcome = summary["outcome"]
        why = ""
        if outcome == "late":
            why = (f" ({summary.get('late_commands')} late commands, more than "
                   f"run.max_late_commands)")
        lines.append(f"{'outcome':<30} {outcome.upper() if outcome != 'ok' else 'ok':>12}"
                     f"{why}  (exit {exit_status(outcome)})")
    return "\n".join(lines)
