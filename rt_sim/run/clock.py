"""Clocks of the frame loop: ``NoClock`` (batch, lockstep, replay: as fast as the port
allows) and ``WallClock`` (realtime: absolute 10 ms deadlines on the monotonic clock)."""
from __future__ import annotations

import time

from links.messages import FRAME_PERIOD_NS

SPIN_NS = 300_000                 # spin the last 0.3 ms before a deadline
START_LEAD_NS = 100_000_000       # first deadline this long after the loop starts


class NoClock:
    """As fast as the port allows."""

    def start(self) -> None:
        pass

    def wait_frame(self, k: int) -> int:
        return 0

    def deadline_ns(self, k: int) -> int:
        """No deadline: every frame is due now."""
        return time.monotonic_ns()


class WallClock:
    """Absolute 10 ms deadlines on the monotonic clock (sleep, then spin the last fraction);
    never drifts (no accumulated sleep)."""

    def __init__(self, period_ns: int = FRAME_PERIOD_NS):
        self.period_ns = period_ns
        self.t0_ns = 0

    def start(self) -> None:
        self.t0_ns = time.monotonic_ns() + START_LEAD_NS

    def deadline_ns(self, k: int) -> int:
        return self.t0_ns + k * self.period_ns

    def wait_frame(self, k: int) -> int:
        """Wait for frame k's deadline; returns the lateness, ns (>= 0 means on or after it)."""
        deadline = self.deadline_ns(k)
        now = time.monotonic_ns()
        if deadline - now > SPIN_NS:
            time.sleep((deadline - now - SPIN_NS) * 1e-9)
        while time.monotonic_ns() < deadline:
            pass
        return time.monotonic_ns() - deadline
