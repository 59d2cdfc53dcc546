"""The one place a mode is wired: what feeds the frame loop, what the flight software sits
behind, and what paces it.

``WIRING`` maps each mode to its ``Wiring`` (source, port, clock; flown by):

* batch: ``TruthSource``, ``InProcessPort``, ``NoClock`` (``fly_batch``: the three fused
  into one kernel, rt_sim/run/fused.py);
* lockstep: ``TruthSource``, ``LinkPort``, ``NoClock`` (``linked.fly_linked``);
* realtime: ``TruthSource``, ``LinkPort``, ``WallClock`` (``linked.fly_linked``);
* replay: ``ReplaySource``, ``LinkPort``, ``NoClock`` (``rtsim replay``,
  rt_sim/studies/regress.py, through ``linked.linked_session``).

Everything else that differs between the modes follows from the table: a mode is *linked*
when its port is the link (the flight software in its own process, reached through
``linked.linked_session``), *paced* when its clock is the wall clock (the processes are
elevated, the flight software is told ``--realtime``, late commands count against
``run.max_late_commands``), and a linked mode that is not paced waits for each command (a
lockstep ``LinkPort``). No code outside this module asks a mode by its name.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from rt_sim.run.clock import NoClock, WallClock
from rt_sim.run.flight import FlightRecord, fly_batch
from rt_sim.run.linked import fly_linked
from rt_sim.run.loop import ReplaySource, TruthSource
from rt_sim.run.options import MODES, FlyOptions
from rt_sim.run.ports import InProcessPort, LinkPort
from rt_sim.scenario import Scenario


@dataclass(frozen=True)
class Wiring:
    """One mode: the frame loop's source, port and clock, and how a flight of it is flown."""

    name: str
    source: type                         # TruthSource | ReplaySource
    port: type                           # InProcessPort | LinkPort
    clock: type                          # NoClock | WallClock
    # (scenario, options, wiring, recorder sink) -> FlightRecord; None: not `rtsim fly`'s
    fly: Callable[..., FlightRecord] | None = None

    @property
    def linked(self) -> bool:
        """The flight software in another process, behind the zenoh link."""
        return self.port is LinkPort

    @property
    def paced(self) -> bool:
        """Frames paced to absolute wall-clock deadlines."""
        return self.clock is WallClock

    @property
    def lockstep(self) -> bool:
        """The plant waits for each command (at most a timeout: a miss is a fault)."""
        return self.linked and not self.paced

    def max_late_commands(self, scn: Scenario) -> int:
        """Late commands the outcome tolerates: only a paced flight has any."""
        return scn["run.max_late_commands"] if self.paced else 0


def _fly_batch(scn: Scenario, opts: FlyOptions, _wiring: Wiring, _sink=None) -> FlightRecord:
    return fly_batch(scn, opts.mission)


BATCH = Wiring("batch", TruthSource, InProcessPort, NoClock, _fly_batch)
LOCKSTEP = Wiring("lockstep", TruthSource, LinkPort, NoClock, fly_linked)
REALTIME = Wiring("realtime", TruthSource, LinkPort, WallClock, fly_linked)
REPLAY = Wiring("replay", ReplaySource, LinkPort, NoClock)

WIRING: dict[str, Wiring] = {w.name: w for w in (BATCH, LOCKSTEP, REALTIME, REPLAY)}


def wiring_of(mode: str) -> Wiring:
    try:
        return WIRING[mode]
    except KeyError:
        raise ValueError(f"mode {mode!r}: expected one of {', '.join(WIRING)}") from None


def fly(scn: Scenario, opts: FlyOptions, sink=None) -> FlightRecord:
    """Fly ``scn`` in ``opts.mode``; ``sink`` opens a linked flight's live recorder
    (``linked.RecorderSink``; None: no recording)."""
    wiring = wiring_of(opts.mode)
    return wiring.fly(scn, opts, wiring, sink)


def linked_modes() -> tuple[str, ...]:
    """The modes of ``rtsim fly`` that fly the flight software in its own process."""
    return tuple(name for name, w in WIRING.items() if w.linked and name in MODES)
