"""LinkPort's late-command and fault policy, frame by frame, behind a stand-in link (the rule
is pure bookkeeping; the real link's part is in tests/run/test_faults.py): which seq is taken,
when a run of late commands becomes a fault, and the outcome's late budget."""
from __future__ import annotations

import threading
import time

from links.messages import ImuFrame, NavFrame, NozzleCommand, SensorFrame
from rt_sim.outcome import Outcome, flight_outcome
from rt_sim.run.ports import LinkPort


class StandInLink:
    """Answers sensor frame k with the commands ``answers(k)`` (a list of seqs), then nothing."""

    def __init__(self, answers):
        self.answers = answers
        self.pending: list[int] = []
        self.dropped: dict[str, int] = {}

    def publish_sensor(self, frame) -> None:
        self.pending = list(self.answers(frame.seq))

    def recv_command(self, timeout_s):
        if self.pending:
            return NozzleCommand(self.pending.pop(0), 0, 0.001, 0.0)
        time.sleep(min(timeout_s, 0.0005))
        return None

    def drain_telemetry(self, timeout_s=0.0):
        return []


class NowClock:
    """Paced, with frame k's deadline 'now': each command is due 5 ms after it goes out."""

    def deadline_ns(self, k: int) -> int:
        return time.monotonic_ns()


def _frame(k: int) -> SensorFrame:
    t = k * 10_000_000
    return SensorFrame(k, ImuFrame(t, (0.3, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0, 0.0),
                       NavFrame(t, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0, (1.0, 0.0, 0.0, 0.0)))


def _fly(answers, frames: int, max_late: int, lockstep: bool = False):
    port = LinkPort(StandInLink(answers), NowClock(), lockstep=lockstep,
                    lost_event=threading.Event(), policy="hold", max_late=max_late,
                    lockstep_timeout_s=0.005)
    got = [port.exchange(_frame(k), k) for k in range(frames)]
    return port, got


def test_the_fault_trips_at_the_max_late_th_late_command_in_a_row():
    port, got = _fly(lambda k: [k] if k < 3 else [], frames=12, max_late=5)
    assert [c.seq for c in got[:3]] == [0, 1, 2] and got[3:] == [None] * 9
    assert port.fault is not None and port.fault.frame == 3 + 5 - 1
    assert "5 late commands in a row" in port.fault.reason


def test_a_command_in_time_starts_the_run_of_late_commands_again():
    """Two late, one in time, two late ...: never three in a row, never a fault."""
    port, got = _fly(lambda k: [k] if k % 3 == 2 else [], frames=30, max_late=3)
    assert port.fault is None
    assert sum(c is None for c in got) == 20


def test_only_the_awaited_seq_is_taken():
    """Answers for the next frame, this frame's twice, and an old one: only seq k counts."""
    port, got = _fly(lambda k: [k + 1, k, k, max(k - 2, 0)], frames=6, max_late=100)
    assert [c.seq for c in got] == list(range(6))
    assert port.seq_drops["future"] == 6


def test_a_command_for_a_later_frame_alone_is_late():
    port, got = _fly(lambda k: [k + 1], frames=4, max_late=100)
    assert got == [None] * 4 and port.seq_drops["future"] == 4


def test_in_lockstep_one_missed_command_is_the_fault():
    port, got = _fly(lambda k: [k] if k < 2 else [], frames=5, max_late=100, lockstep=True)
    assert port.fault is not None and port.fault.frame == 2 and "lockstep" in port.fault.reason


def test_the_late_budget_allows_exactly_max_late_commands():
    kw = dict(interrupted=False, aborted=False, fault=False, impact=False, overload=False)
    assert flight_outcome(late_commands=10, max_late_commands=10, **kw) == Outcome.OK
    assert flight_outcome(late_commands=11, max_late_commands=10, **kw) == Outcome.LATE
    assert flight_outcome(late_commands=0, max_late_commands=0, **kw) == Outcome.OK
    assert flight_outcome(late_commands=10**6, max_late_commands=None, **kw) == Outcome.OK


def test_the_outcome_is_the_worst_that_applies():
    every = dict(interrupted=True, aborted=True, fault=True, impact=True, overload=True,
                 late_commands=99,
                 max_late_commands=0)
    assert flight_outcome(**every) == Outcome.INTERRUPTED
    assert flight_outcome(**{**every, "interrupted": False}) == Outcome.ABORTED
    assert flight_outcome(**{**every, "interrupted": False, "aborted": False}) == Outcome.FAULT
    assert flight_outcome(**{**every, "interrupted": False, "aborted": False,
                             "fault": False}) == Outcome.IMPACT
    assert flight_outcome(**{**every, "interrupted": False, "aborted": False,
                             "fault": False, "impact": False}) == Outcome.OVERLOAD
    assert flight_outcome(**{**every, "interrupted": False, "aborted": False,
                             "fault": False, "impact": False,
                             "overload": False}) == Outcome.LATE
