"""Flight-software ports: what the frame loop hands sensor frame k to, and gets command k
from (``exchange(frame, k)``, None when it came too late).

* ``InProcessPort``: ``FlightSoftware.step`` in this process (the stepwise batch check);
* ``LinkPort``: the flight software behind the zenoh link (realtime, lockstep, replay).

Each is a ``Port`` (the protocol of rt_sim/run/loop.py): it also gives the loop its per-frame
numbers (``frame_stats``: the link's round trip and drops; none in process) and, after the
flight, the flight software's telemetry by frame (``telemetry_rows``).
"""
from __future__ import annotations

import math
import threading
import time

from flight_sw.config import FswConfig
from flight_sw.core import FlightSoftware
from flight_sw.mission import Mission
from flight_sw.state import TLM_NAMES
from links.messages import COMMAND_DELAY_NS, NozzleCommand, SensorFrame, frame_time_s
from links.transport import PlantLink
from rt_sim.run.loop import AbortFlight, Clock
from rt_sim.run.summary import Fault

WAIT_SLICE_S = 0.02               # re-check the flight software's liveliness this often
# A remote session closed mid-run: if no command comes within this (lockstep; paced: the
# frame's own deadline), the flight software was the one that left. A second peer's
# alive/fsw token would keep its death from showing by liveliness (zenoh merges the tokens
# of one key), its session's end cannot be hidden.
SESSION_LEFT_WAIT_NS = 1_000_000_000
COMMANDS_KEPT = 256               # accepted commands remembered, to see a second one for a seq
TELEMETRY_TAIL_S = 5.0            # the longest wait for the last frame's telemetry


class InProcessPort:
    """The flight software in this process, called as its own process calls it."""

    def __init__(self, cfg: FswConfig, mission: Mission | None = None):
        self.fsw = FlightSoftware(cfg, mission)
        self.rows: list[dict] = []

    def exchange(self, frame: SensorFrame, k: int) -> NozzleCommand | None:
        cmd = self.fsw.step(frame.imu, frame.nav, frame.seq)
        self.rows.append(dict(self.fsw.tlm))
        return cmd

    def frame_stats(self, stats: dict) -> None:
        """No link, no per-frame numbers of its own."""

    def telemetry_rows(self, n: int) -> list[dict]:
        """One telemetry dict per frame 0..n-1."""
        return self.rows[:n]

    def predictive_updates(self) -> list:
        return list(self.fsw.predictive_updates())


class LinkPort:
    """The flight software behind the link: publish frame k, wait for command k.

    Losing the flight software (its liveliness token gone; in lockstep, one command missing
    ``lockstep_timeout_s``; paced, ``max_late`` late commands in a row: a hung process keeps
    its token until the lease runs out) is a fault: it is recorded once, and from then on
    every frame gets the policy's command without waiting: ``hold`` the last one, ``center``
    the nozzle, or ``abort`` the run.
    """

    def __init__(self, link: PlantLink, clock: Clock, lockstep: bool, lost_event: threading.Event,
                 policy: str = "hold", max_late: int = 20, lockstep_timeout_s: float = 10.0):
        self.link = link
        self.clock = clock
        self.lockstep = lockstep
        self.lost_event = lost_event
        self.policy = policy
        self.max_late = max_late
        self.lockstep_timeout_ns = int(lockstep_timeout_s * 1e9)
        self.rtt_ns: list[int] = []     # round trips of the commands that came in time
        self.frame_rtt_ns: list[int] = []   # per frame, -1 where no command came in time
        self.late_arrivals = 0          # commands that came after their deadline
        self.seq_drops = {"stale": 0, "duplicate": 0, "future": 0}
        self._answered = -1
        self._rtt_this_frame = -1
        self.telemetry: dict[int, tuple] = {}
        self.fault: Fault | None = None
        self._late_run = 0
        self.drill = None               # fault drill hook: called with k before each frame
        # evidence of a second writer: a second, different COMMAND for a seq already answered
        self.conflicting_commands = 0
        self._taken: dict[int, tuple[float, float]] = {}
        self.second_writer_fault: Fault | None = None   # recorded, no policy: flying goes on
        self._left_seen = 0

    def second_writer(self) -> dict[str, int]:
        """The evidence of a second writer seen so far, by kind (nonzero only)."""
        ev = {"conflicting_commands": self.conflicting_commands,
              "foreign_hellos": getattr(self.link, "foreign_hellos", 0),
              "forged_plant_frames": getattr(self.link, "forged_plant_frames", 0)}
        return {k: v for k, v in ev.items() if v}

    def check_second_writer(self, k: int) -> None:
        """Record the fault (once) when there is evidence of a second writer: the flight is
        not the one flight software's any more, whatever its commands did."""
        if self.second_writer_fault is not None:
            return
        if self.conflicting_commands + getattr(self.link, "second_writer_evidence", 0):
            ev = ", ".join(f"{n.replace('_', ' ')} {c}" for n, c in self.second_writer().items())
            self.second_writer_fault = Fault(f"second writer on the link ({ev})", k,
                                             frame_time_s(k), "none")

    def _declare_lost(self, k: int, reason: str):
        if self.fault is None:
            self.fault = Fault(reason, k, frame_time_s(k), self.policy)
        if self.policy == "abort":
            raise AbortFlight(reason)

    def _policy_command(self, frame):
        if self.policy == "center":
            return NozzleCommand(frame.seq, frame.t_ns, 0.0, 0.0)
        return None                     # hold: the loop keeps the last command

    def frame_stats(self, stats: dict) -> None:
        """The last frame's round trip (us, NaN if no command came in time) and the frames
        dropped so far, into the frame loop's ``stats`` (rt_sim/run/loop.py)."""
        rtt = self.frame_rtt_ns[-1] if self.frame_rtt_ns else -1
        stats["round_trip_us"] = rtt * 1e-3 if rtt >= 0 else math.nan
        stats["dropped"] = self.dropped_total()

    def dropped_total(self) -> int:
        return self.link.total_dropped + sum(self.seq_drops.values())

    def exchange(self, frame, k: int):
        cmd = self._exchange(frame, k)
        self.frame_rtt_ns.append(self._rtt_this_frame)
        return cmd

    def _exchange(self, frame, k: int):
        self._rtt_this_frame = -1
        if self.drill is not None:
            self.drill(k)
        if self.fault is not None:
            self._declare_lost(k, self.fault.reason)
            return self._policy_command(frame)
        if self.lost_event.is_set():
            self._declare_lost(k, "flight software lost (liveliness)")
            return self._policy_command(frame)
        t_pub = time.monotonic_ns()          # before the put: an answer can beat its return
        self.link.publish_sensor(frame)
        if self.lockstep:
            deadline = t_pub + self.lockstep_timeout_ns
        else:
            # 5 ms from the frame's deadline, or from when it actually went out if the plant
            # itself overran (a stalled machine): a plant overrun is recorded as frame
            # lateness, not blamed on the flight software
            deadline = max(self.clock.deadline_ns(k), t_pub) + COMMAND_DELAY_NS
        cmd = self._await_command(k, t_pub, deadline)
        self._drain_telemetry()
        self.check_second_writer(k)
        left = getattr(self.link, "sessions_left", 0)
        if cmd is not None:
            self._late_run = 0
            self._left_seen = left        # whoever left, it was not the flight software
            return cmd
        self._late_run += 1
        if self.lost_event.is_set():
            self._declare_lost(k, "flight software lost (liveliness)")
        elif left != self._left_seen:
            self._declare_lost(k, "flight software lost (its session closed, no command "
                                  "since)")
        elif self.lockstep:
            self._declare_lost(k, "flight software unresponsive (no command within "
                                  f"{self.lockstep_timeout_ns * 1e-9:g} s, lockstep)")
        elif self._late_run >= self.max_late:
            self._declare_lost(k, f"flight software unresponsive ({self._late_run} late "
                                  "commands in a row)")
        else:
            return None                              # late: the loop holds the last command
        return self._policy_command(frame)

    def _await_command(self, k: int, t_pub: int, deadline_ns: int) -> NozzleCommand | None:
        """Command k if it comes before ``deadline_ns``; other seqs are counted and dropped.
        A session that closes meanwhile shortens the wait (SESSION_LEFT_WAIT_NS)."""
        shortened = False
        while True:
            if not shortened and getattr(self.link, "sessions_left", 0) != self._left_seen:
                deadline_ns = min(deadline_ns, time.monotonic_ns() + SESSION_LEFT_WAIT_NS)
                shortened = True
            left = (deadline_ns - time.monotonic_ns()) * 1e-9
            if left <= 0 or self.lost_event.is_set():
                return None
            got = self.link.recv_command(timeout_s=min(left, WAIT_SLICE_S))
            if got is None:
                continue
            if got.seq == k:
                self._answered = k
                self._rtt_this_frame = time.monotonic_ns() - t_pub
                self.rtt_ns.append(self._rtt_this_frame)
                self._taken[k] = (got.pitch_rad, got.yaw_rad)
                self._taken.pop(k - COMMANDS_KEPT, None)
                return got
            taken = self._taken.get(got.seq)
            if taken is not None and taken != (got.pitch_rad, got.yaw_rad):
                self.conflicting_commands += 1    # two different answers to one frame
            if got.seq > k:
                self.seq_drops["future"] += 1     # no flight software answers a frame not sent
            elif got.seq <= self._answered:
                self.seq_drops["duplicate" if got.seq == self._answered else "stale"] += 1
            else:
                self.late_arrivals += 1           # the answer to an earlier frame, too late

    def _drain_telemetry(self, timeout_s: float = 0.0) -> None:
        for tel in self.link.drain_telemetry(timeout_s):
            self.telemetry[tel.seq] = (tel.t_ns * 1e-9, *tel.values)

    def telemetry_rows(self, n: int) -> list[dict]:
        """One dict per frame 0..n-1 of the flight software's telemetry, by the names of its
        telemetry row (``t_s`` and the wire's TELEMETRY_NAMES); NaN where none came.

        Telemetry follows each command and may lag it (a loaded machine kept it ~0.4 s behind
        a lockstep flight): a flight software that sends it gets up to TELEMETRY_TAIL_S for
        the telemetry of the last frame it answered, rather than a tail of NaN."""
        self._drain_telemetry(0.0)
        deadline = time.monotonic() + TELEMETRY_TAIL_S
        last = min(self._answered, n - 1)
        while (self.telemetry and last >= 0 and last not in self.telemetry
               and time.monotonic() < deadline):
            self._drain_telemetry(0.05)
        nan_row = (math.nan,) * len(TLM_NAMES)
        return [dict(zip(TLM_NAMES, self.telemetry.get(k, nan_row))) for k in range(n)]
