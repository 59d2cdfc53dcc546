"""Best-effort real-time scheduling for the two processes of a paced run, while it paces.

On a shared machine an ordinary process can be kept off the CPU for tens of milliseconds when
others are busy, and a 10 ms frame cannot survive that. Where the process may (root, or
CAP_SYS_NICE), every thread of it, zenoh's and the recorder's included, is moved to SCHED_FIFO
at a modest priority: all of them, because the frame loop waits on them through the GIL and
through rerun's queues, and one left ordinary while it holds either stalls the loop (with
only the loop's and zenoh's threads raised, a live-viewer flight beside a second test suite
had its plant silent for 2 s: 771 late commands). Where SCHED_FIFO is refused, the process
asks for a better nice value; else it carries on as it is. Call ``elevate`` after the zenoh
session and the recorder are open, so that their threads exist.

``ordinary`` puts every thread back to SCHED_OTHER once the paced frames are over: what a
process does after its flight (the summary, merging and closing the recording, seconds of
work) must not hold a core from every ordinary process on the machine.
"""
from __future__ import annotations

import os

from links.procfs import threads

FIFO_PRIORITY = 10


def _threads() -> list[int]:
    return [int(t) for t in os.listdir("/proc/self/task")]


def _set_all(policy: int, priority: int) -> None:
    param = os.sched_param(priority)
    for tid in _threads():
        try:
            os.sched_setscheduler(tid, policy, param)
        except ProcessLookupError:
            pass                             # the thread has ended meanwhile


def elevate() -> str:
    """Raise this process's scheduling; returns what it got: "fifo", "nice" or "normal"."""
    try:
        _set_all(os.SCHED_FIFO, FIFO_PRIORITY)
        return "fifo"
    except (AttributeError, OSError, PermissionError):
        pass
    try:
        os.nice(-10)
        return "nice"
    except OSError:
        return "normal"


def ordinary(granted: str) -> None:
    """Undo ``elevate`` (given what it granted): every thread back to SCHED_OTHER."""
    if granted != "fifo":
        return                               # a nice value only lowers with privilege: keep it
    try:
        _set_all(os.SCHED_OTHER, 0)
    except (AttributeError, OSError):
        pass


def elevate_process(pid: int, granted: str) -> str:
    """Give process ``pid`` (the flight software rtsim started, and its children) what
    ``elevate`` granted this one: every thread to SCHED_FIFO at FIFO_PRIORITY ("fifo"), or
    nice -10 ("nice"). Returns what it got, or "normal (why)" where it could not."""
    if granted == "normal":
        return "normal (the plant itself got no real-time scheduling)"
    tids = threads(pid)
    if not tids:
        return "normal (the flight software has exited)"
    try:
        for tid in tids:
            try:
                if granted == "fifo":
                    os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(FIFO_PRIORITY))
                else:
                    os.setpriority(os.PRIO_PROCESS, tid, -10)
            except ProcessLookupError:
                pass
    except (AttributeError, OSError) as exc:
        return f"normal ({getattr(exc, 'strerror', None) or exc})"
    return granted


def ordinary_process(pid: int, granted: str) -> None:
    """Undo ``elevate_process`` (its SCHED_FIFO; a nice value is kept, as by ``ordinary``)."""
    if granted != "fifo":
        return
    for tid in threads(pid):
        try:
            os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))
        except OSError:
            pass


def is_interrupt(exc: BaseException) -> bool:
    """Is ``exc`` a Ctrl-C (or a SIGTERM mapped to KeyboardInterrupt), however it surfaced?

    A signal that lands while a numba kernel runs in a tight loop rarely comes out as
    KeyboardInterrupt: the handler raises inside the kernel's dispatcher, which then returns
    its result with that exception set, and Python reports SystemError("... returned a result
    with an exception set"), caused by the KeyboardInterrupt (sometimes by another such
    SystemError). Measured: 37 of 40 SIGINTs into a loop of plant frames. So follow the
    causes."""
    seen = 0
    while exc is not None and seen < 16:
        if isinstance(exc, KeyboardInterrupt):
            return True
        if not isinstance(exc, SystemError):
            return False
        exc = exc.__cause__ or exc.__context__
        seen += 1
    return False
