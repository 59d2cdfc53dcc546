"""Shared fixtures: batch flights are cached per test session (each costs ~0.3 s), handed
out read-only so no test can change what the next one reads; the prerequisite check that skips
a test locally but fails it in CI."""
import copy
import dataclasses
import functools
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from rt_sim.run.flight import fly_batch
from rt_sim.scenario import load_scenario


def _freeze(obj) -> None:
    """Every numpy array reachable from ``obj``'s attributes and dicts made read-only."""
    items = vars(obj).values() if hasattr(obj, "__dict__") else obj.values()
    for v in items:
        if isinstance(v, np.ndarray):
            v.flags.writeable = False
        elif isinstance(v, dict):
            _freeze(v)


@functools.lru_cache(maxsize=None)
def _flight(name: str, sets: tuple[str, ...]):
    rec = fly_batch(load_scenario(name, list(sets)))
    _freeze(rec)
    _freeze(rec.model)
    return rec


def shared_flight(name: str, *sets: str):
    """The session's flight: its arrays read-only (a write raises), its containers copies
    (a test may add to its summary or telemetry dict without the next test seeing it)."""
    rec = _flight(name, tuple(sets))
    return dataclasses.replace(rec, summary=copy.deepcopy(rec.summary), fsw=dict(rec.fsw),
                               timing=dict(rec.timing),
                               predictive_updates=copy.deepcopy(rec.predictive_updates))


@pytest.fixture(scope="session")
def flight():
    """flight(name, *sets) -> FlightRecord, flown once per session, handed out read-only."""
    return shared_flight


def fly_cli(tmp_path: Path, mode: str, sets: list[str] | tuple[str, ...] = ()):
    """``rtsim fly nominal --mode MODE --no-record --set ...`` in its own process, as a user
    runs it: (the CompletedProcess, the summary JSON it wrote)."""
    summary = tmp_path / "summary.json"
    args = ["fly", "nominal", "--mode", mode, "--no-record", "--summary", str(summary)]
    for item in sets:
        args += ["--set", item]
    proc = subprocess.run([sys.executable, "-m", "rt_sim.cli.main", *args],
                          cwd=Path(__file__).resolve().parents[1], capture_output=True,
                          text=True, timeout=300)
    return proc, json.loads(summary.read_text())


def in_ci() -> bool:
    """``CI=true`` (or 1/yes) in the environment, as CI services set it."""
    return os.environ.get("CI", "").strip().lower() in ("true", "1", "yes")


def require_tool(ok: bool, what: str) -> None:
    """Skip the test when a prerequisite (a browser, openssl) is missing; under CI=true fail
    it instead, with ``what`` as the message: a CI run that skipped the browser or security
    tests would pass without having checked them."""
    if ok:
        return
    if in_ci():
        pytest.fail(f"{what}; CI=true: a missing prerequisite fails the run instead of "
                    "skipping the test", pytrace=False)
    pytest.skip(what)


@pytest.fixture(scope="session")
def require():
    """``require(ok, what)``: see ``require_tool``."""
    return require_tool


def default_sigint() -> None:
    """``preexec_fn`` for a child a test sends SIGINT (Ctrl-C) to: SIGINT at its default, as a
    terminal's foreground job has it. A background job of a non-interactive shell (a CI
    script, ``make test &``) starts with SIGINT ignored, and a child inherits that: the
    test's Ctrl-C would not reach it."""
    import signal
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.fixture
def open_door(tmp_path) -> dict:
    """FlyOptions keywords that hold a flight's door open (PROTOCOL.md section 2, "Who may
    join a run"): no per-run credential (``--no-auth``) and a zenoh file that lets more than
    one session in. For the tests of what stands behind the door (a peer that got in), and
    of two runs sharing one zenoh network."""
    path = tmp_path / "open-door.json5"
    path.write_text("{transport: {unicast: {max_sessions: 4}}}\n")
    return {"auth": False, "zenoh_config": str(path)}


def poll_until(pred, timeout: float) -> bool:
    """Poll ``pred`` every 5 ms until it holds or ``timeout`` s pass; its last value."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(0.005)
    return pred()


def listening(pids) -> list[tuple[str, int, int]]:
    """(ip, port, pid) of every listening TCP socket of ``pids`` (gone processes skipped)."""
    import psutil
    out = []
    for pid in pids:
        try:
            conns = psutil.Process(pid).net_connections(kind="inet")
        except psutil.NoSuchProcess:
            continue
        out += [(c.laddr.ip, c.laddr.port, pid) for c in conns if c.status == psutil.CONN_LISTEN]
    return out
