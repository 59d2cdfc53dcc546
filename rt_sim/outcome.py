"""A flight's outcome and the exit status it gives ``rtsim fly``: one table, used by the CLI,
the summaries and the README.

A flight is ``ok`` only when it flew every frame it was asked to, with the flight software
answering in time, the vehicle stayed above the ground and its load within the structure's.
How close it came to Q_desired is not judged here: that criterion is a campaign's (its
dispersion file's ``[failure]`` table), and the summary prints Q_err for every flight.
Worst first (the first that applies names the outcome):

| outcome | exit | when |
|---|---|---|
| interrupted | 130 | Ctrl-C or SIGTERM ended the flight early |
| aborted | 5 | the fault policy ``abort`` ended the flight at a fault |
| fault | 3 | the flight software was lost, unresponsive or exited with an error; the plant's state became non-finite |
| impact | 6 | the vehicle hit the ground: the flight ended at that frame, before its end |
| overload | 7 | q-alpha passed the structure's design limit (12,000 deg psf, rt_sim/plant/vehicle.py) before burnout: the vehicle would have broken up |
| late | 4 | more late commands than ``run.max_late_commands`` (realtime) |
| ok | 0 | none of the above |

Exit status 2 is bad input (a one-line error, no flight), 1 an internal error.
"""
from __future__ import annotations

from enum import Enum


class Outcome(str, Enum):
    OK = "ok"
    LATE = "late"
    FAULT = "fault"
    ABORTED = "aborted"
    IMPACT = "impact"
    OVERLOAD = "overload"
    INTERRUPTED = "interrupted"


EXIT_OK = 0
EXIT_INTERNAL = 1
EXIT_USAGE = 2
EXIT_STATUS = {Outcome.OK: EXIT_OK, Outcome.FAULT: 3, Outcome.LATE: 4, Outcome.ABORTED: 5,
               Outcome.IMPACT: 6, Outcome.OVERLOAD: 7, Outcome.INTERRUPTED: 130}


def flight_outcome(*, interrupted: bool, aborted: bool, fault: bool, impact: bool,
                   overload: bool, late_commands: int,
                   max_late_commands: int | None) -> Outcome:
    """The outcome of a flight (worst first); ``max_late_commands`` None: no late budget.
    A fault that led to a ground impact is the fault: it is the cause."""
    if interrupted:
        return Outcome.INTERRUPTED
    if aborted:
        return Outcome.ABORTED
    if fault:
        return Outcome.FAULT
    if impact:
        return Outcome.IMPACT
    if overload:
        return Outcome.OVERLOAD
    if max_late_commands is not None and late_commands > max_late_commands:
        return Outcome.LATE
    return Outcome.OK


def exit_status(outcome: str | Outcome) -> int:
    return EXIT_STATUS[Outcome(outcome)]
