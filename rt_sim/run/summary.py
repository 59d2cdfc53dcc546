"""A flight's typed summary (``FlightSummary``) and the fault that ended its trust
(``Fault``).

``FlightSummary`` is built once per flight: ``rt_sim.run.flight.finish_record`` fills the
flight's own fields (and, past burnout, the thesis's numbers: rt_sim/run/metrics.py
``add_burnout_numbers``), the linked modes (rt_sim/run/linked.py) their link fields. It reads
as a read-only mapping over its present fields (a field that is None is absent), as the dict
it replaced did, and ``as_dict()`` is the JSON ``rtsim fly --summary`` writes
(rt_sim/strict_json.py); rt_sim/record/summary_text.py prints it.
"""
from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, fields
from typing import Any

from rt_sim.outcome import flight_outcome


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
    # with a sounding: the factor its winds were flown times at the end (its telemetry
    # sounding_factor: flight_sw/sounding_check.py), and when the check set it (None: never)
    sounding_factor: float | None = None
    t_sounding_factor_s: float | None = None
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
    # the end of the first frame whose q-alpha passed the structure's design limit
    # (rt_sim/plant/vehicle.py QALPHA_DESIGN_LIMIT_DEG_PSF), up to burnout
    t_overload_s: float | None = None
    outcome: str = ""                               # rt_sim/outcome.py, from the above
    # -- linked modes only (rt_sim/run/linked.py)
    run_id: str | None = None                       # the run id both processes log under
    fsw: str | None = None                          # --fsw command, when not the built-in
    startup_s: float | None = None                  # start to the clock's start
    # the web viewer's hold of the clock (--viewer-wait): connected after how long, or none
    viewer_start: str | None = None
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
    # messages on the plant's keys once the run was over (a peer that joined as the flight
    # software left: PROTOCOL.md section 2), not evidence; None when there were none
    after_run_messages: int | None = None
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
        """``outcome`` from this summary's own fields (rt_sim/outcome.py); returns it.
        ``max_late_commands`` None: no late budget (batch)."""
        self.outcome = flight_outcome(interrupted=bool(self.interrupted),
                                      aborted=bool(self.aborted), fault=self.fault is not None,
                                      impact=self.t_impact_s is not None,
                                      overload=self.t_overload_s is not None,
                                      late_commands=self.late_commands,
                                      max_late_commands=max_late_commands).value
        return self.outcome


_FIELD_NAMES = tuple(f.name for f in fields(FlightSummary))
