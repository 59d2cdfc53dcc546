"""Best-effort real-time scheduling for the two processes of a paced run.

On a shared machine an ordinary process can be kept off the CPU for tens of milliseconds when
others are busy, and a 10 ms frame cannot survive that. Where the process may (root, or
CAP_SYS_NICE), every thread of it, zenoh's included, is moved to SCHED_FIFO at a modest
priority; where not, it asks for a better nice value; else it carries on as it is. The frame
loop sleeps most of each frame, so this takes a few percent of a core, not the machine.
Call it after the zenoh session is open, so that its threads exist.
"""
from __future__ import annotations

import os

FIFO_PRIORITY = 10


def elevate() -> str:
    """Raise this process's scheduling; returns what it got: "fifo", "nice" or "normal"."""
    try:
        param = os.sched_param(FIFO_PRIORITY)
        tids = [int(t) for t in os.listdir("/proc/self/task")]
        for tid in tids:
            os.sched_setscheduler(tid, os.SCHED_FIFO, param)
        return "fifo"
    except (AttributeError, OSError, PermissionError):
        pass
    try:
        os.nice(-10)
        return "nice"
    except OSError:
        return "normal"
