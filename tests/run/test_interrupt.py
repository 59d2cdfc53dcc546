"""A Ctrl-C that lands inside a numba kernel is still an interrupt (links.realtime.is_interrupt):
the frame loops and the CLI end the flight as interrupted, not as an internal error."""
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np

from links.realtime import is_interrupt
from rt_sim.run.loop import run_frames
from rt_sim.run.clock import NoClock
from rt_sim.run.ports import InProcessPort
from rt_sim.run.loop import TruthSource
from rt_sim.run.flight import frames_to_fly
from rt_sim.plant.model import build_truth_model
from rt_sim.scenario import load_scenario
from flight_sw.config import FswConfig

ROOT = Path(__file__).resolve().parents[2]


def _chained(depth: int) -> BaseException:
    """What numba's dispatcher hands back: SystemError caused by (SystemError caused by ...)
    KeyboardInterrupt."""
    exc: BaseException = KeyboardInterrupt()
    for _ in range(depth):
        outer = SystemError("<function plant_frame> returned a result with an exception set")
        outer.__cause__ = exc
        exc = outer
    return exc


def test_is_interrupt_follows_the_causes_and_nothing_else():
    assert is_interrupt(KeyboardInterrupt())
    assert is_interrupt(_chained(1)) and is_interrupt(_chained(3))
    assert not is_interrupt(SystemError("a real one"))
    other = SystemError("wrapped")
    other.__cause__ = ValueError("not a signal")
    assert not is_interrupt(other)
    assert not is_interrupt(ValueError("x"))


def test_a_signal_inside_a_plant_frame_surfaces_as_an_interrupt():
    """The real thing, in its own process: SIGINTs into a tight loop of plant frames. Each
    one, KeyboardInterrupt or SystemError, is recognised (most come out as SystemError)."""
    code = r"""
import os, signal, threading, time
import numpy as np
from links.realtime import is_interrupt
from rt_sim.plant.model import build_truth_model
from rt_sim.scenario import load_scenario
model = build_truth_model(load_scenario("nominal"))
z = np.zeros(2)
model.frame(model.initial_state(), 0, z, z)
kinds = []
for trial in range(12):
    x = model.initial_state()
    threading.Timer(0.03 + 0.002 * trial, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
    try:
        for k in range(10 ** 6):
            x, _ideal, _truth = model.frame(x, k % 4000, z, z)
    except BaseException as exc:
        kinds.append((type(exc).__name__, is_interrupt(exc)))
    time.sleep(0.01)
print(kinds)
assert len(kinds) == 12 and all(ok for _, ok in kinds), kinds
"""
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr


class _InterruptingSource(TruthSource):
    """The truth plant, whose frame k_stop comes back as the dispatcher's SystemError."""

    k_stop = 150

    def advance(self, k, cmd_prev, cmd_new):
        row = super().advance(k, cmd_prev, cmd_new)
        if k == self.k_stop:
            raise _chained(2)
        return row


def test_the_frame_loop_ends_interrupted_with_the_frames_flown():
    scn = load_scenario("nominal")
    model = build_truth_model(scn)
    src = _InterruptingSource(scn, model, frames_to_fly(scn, model))
    res = run_frames(src, InProcessPort(FswConfig.from_options(scn.values)), NoClock())
    assert res.interrupted and res.fault is None
    assert res.frames_flown == _InterruptingSource.k_stop
    assert np.isfinite(res.truth).all() and len(res.truth) == _InterruptingSource.k_stop


def test_any_other_system_error_is_still_an_error():
    class Broken(TruthSource):
        def advance(self, k, cmd_prev, cmd_new):
            raise SystemError("a real one")
    scn = load_scenario("nominal")
    model = build_truth_model(scn)
    try:
        run_frames(Broken(scn, model, 10), InProcessPort(FswConfig.from_options(scn.values)),
                   NoClock())
    except SystemError as exc:
        assert "a real one" in str(exc)
    else:
        raise AssertionError("a SystemError that is not a signal was swallowed")
