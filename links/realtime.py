"""Best-effort real-time scheduling for the two processes of a paced run.

On a shared machine an ordinary process can be kept off the CPU for tens of milliseconds when
others are busy, and a 10 ms frame cannot survive that. Where the process may (root, or
CAP_SYS_NICE), the threads a frame waits on are moved to SCHED_FIFO at a modest priority: the
calling thread (the frame loop) and zenoh's runtime threads (``ZENOH_THREADS``). Every other
thread stays ordinary, the recorder's above all: rerun's chunk batcher, file writer and
encoders work in bursts, and at SCHED_FIFO a burst took whole cores from zenoh's threads of
the same priority and from every ordinary process on the machine (a second test suite's
flights missed their 3 s zenoh lease at frame 0). Where SCHED_FIFO is refused, the process
asks for a better nice value; else it carries on as it is. The frame loop sleeps most of each
frame, so this takes a few percent of a core, not the machine. Call it after the zenoh session
is open, so that its threads exist (threads they start later inherit their scheduling).
"""
from __future__ import annotations

import os
import threading

FIFO_PRIORITY = 10
# zenoh's runtime threads, by the names its runtimes give them (app-0, rx-1, ...)
ZENOH_THREADS = ("app-", "acc-", "net-", "rx-", "tx-")


def _threads() -> list[tuple[int, str]]:
    """(thread id, name) of every thread of this process."""
    out = []
    for t in os.listdir("/proc/self/task"):
        try:
            with open(f"/proc/self/task/{t}/comm", encoding="utf-8", errors="replace") as fh:
                out.append((int(t), fh.read().strip()))
        except OSError:
            pass                             # the thread has ended meanwhile
    return out


def frame_threads() -> list[int]:
    """The threads a frame waits on: this one and zenoh's."""
    me = threading.get_native_id()
    return [tid for tid, name in _threads() if tid == me or name.startswith(ZENOH_THREADS)]


def elevate() -> str:
    """Raise the frame's threads' scheduling; returns what it got: "fifo", "nice" or
    "normal"."""
    try:
        param = os.sched_param(FIFO_PRIORITY)
        for tid in frame_threads():
            try:
                os.sched_setscheduler(tid, os.SCHED_FIFO, param)
            except ProcessLookupError:
                pass                         # the thread has ended meanwhile
        return "fifo"
    except (AttributeError, OSError, PermissionError):
        pass
    try:
        os.nice(-10)
        return "nice"
    except OSError:
        return "normal"
