"""Typed options of one flight (built once: at the CLI edge, rt_sim/cli/main.py, or by the
Python API, rt_sim/api.py): ``FlyOptions``, and its linked half, ``LinkOptions``."""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

# The web viewer holds a linked flight's clock (``--viewer-wait``, ``--viewer-settle``): up to
# this long for one to connect, then this long for a web page to take in the start-up data
# (docs/performance.md "The live viewer" has the measurements behind the 8 s).
VIEWER_WAIT_S = 30.0
VIEWER_SETTLE_S = 8.0

# the modes of `rtsim fly --mode`, each with what it does (its --help)
MODES: dict[str, str] = {
    "realtime": "the flight software in its own process over zenoh, paced to the wall clock "
                "(absolute 10 ms frame deadlines); a command due 5 ms after its frame that "
                "comes later is late: counted, and the last command held",
    "lockstep": "the flight software in its own process over zenoh, unpaced: the plant waits "
                "for each command (at most run.lockstep_timeout_s, a miss is a fault), so the "
                "flight is the batch trajectory bit for bit",
    "batch": "the flight software in-process, the fused numba loop, no pacing: the fastest "
             "(campaigns, Monte Carlo)",
}


@dataclass(frozen=True)
class LinkOptions:
    """How a linked flight reaches its flight software (rt_sim/run/linked.py)."""

    fsw: str = "builtin"                 # builtin | external | a command
    run_id: str | None = None            # None: generated
    port: int = 0                        # zenoh listen port (0: a free one)
    listen: str | None = None            # zenoh listen endpoint (wins over port)
    connect: tuple[str, ...] = ()        # further zenoh endpoints to connect to
    zenoh_config: str | None = None      # the user's zenoh JSON5 file
    allow_remote: bool = False           # non-loopback endpoints allowed
    auth: bool = True                    # a per-run credential closes the link (links/auth.py)


@dataclass(frozen=True)
class FlyOptions(LinkOptions):
    """How to fly a scenario (the scenario itself is a ``Scenario``): the link's options
    (``LinkOptions``, which a batch flight has no use for) and the flight's own."""

    mode: str = "realtime"               # realtime | lockstep | batch
    record: str | None = None            # recording path (None: recordings/<time>-...)
    no_record: bool = False              # no recording and no viewer
    viewer: str | None = None            # spawn | web | none (None: by terminal)
    # the web viewer holds the clock: up to viewer_wait_s for a page to connect, then
    # viewer_settle_s for a web page to take in the start-up (rt_sim/record/viewer.py)
    viewer_wait_s: float = VIEWER_WAIT_S
    viewer_settle_s: float = VIEWER_SETTLE_S
    mission: str | None = None           # the user's mission data load (docs/MISSION.md)

    def __post_init__(self):
        if self.mode not in MODES:
            raise ValueError(f"--mode {self.mode}: expected one of {', '.join(MODES)}")
        for flag, value in (("--viewer-wait", self.viewer_wait_s),
                            ("--viewer-settle", self.viewer_settle_s)):
            if not (math.isfinite(value) and 0.0 <= value <= 3600.0):
                raise ValueError(f"{flag} {value:g}: expected 0-3600 s")

    @property
    def link(self) -> LinkOptions:
        """The options of the link (those a batch flight has no use for)."""
        return LinkOptions(**{f.name: getattr(self, f.name) for f in fields(LinkOptions)})

    @classmethod
    def from_namespace(cls, ns) -> "FlyOptions":
        """From argparse's namespace: the fields it has, the defaults for the rest."""
        kw = {f.name: getattr(ns, f.name) for f in fields(cls) if hasattr(ns, f.name)}
        kw["connect"] = tuple(kw.get("connect") or ())
        if kw.get("port") is None:
            kw["port"] = 0
        return cls(**kw)
