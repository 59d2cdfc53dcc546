"""Key expressions of a run: ``run_id`` is part of every key, so two runs never see each other
(the list is in links/transport.py's docstring and PROTOCOL.md section 2). No zenoh here."""
from __future__ import annotations

import re
from dataclasses import dataclass

_RUN_ID = re.compile(r"[A-Za-z0-9_.\-]{1,32}")


@dataclass(frozen=True, slots=True)
class Keys:
    run_id: str
    sensors: str
    command: str
    control_plant: str
    control_fsw: str
    alive_plant: str
    alive_fsw: str
    telemetry: str

    @classmethod
    def for_run(cls, run_id: str) -> "Keys":
        check_run_id(run_id)
        base = f"rtsim/{run_id}"
        return cls(run_id, f"{base}/sensors", f"{base}/command", f"{base}/control/plant",
                   f"{base}/control/fsw", f"{base}/alive/plant", f"{base}/alive/fsw",
                   f"{base}/telemetry")


def check_run_id(run_id: str) -> str:
    """A run id is 1-32 characters of ``[A-Za-z0-9_.-]`` (one key-expression chunk, and it fits
    the hello's 32-byte field)."""
    if not isinstance(run_id, str) or not _RUN_ID.fullmatch(run_id):
        raise ValueError(f"run_id must match [A-Za-z0-9_.-]{{1,32}}, not {run_id!r}")
    return run_id

