"""Rules of the suite itself (issue 19): the shared flights are read-only, the layout mirrors
the packages, no test asserts a wall-clock bound (speed is make bench's), a per-test timeout
is in force, and the markers `make test-fast` relies on exist."""
from __future__ import annotations

import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
TESTS = ROOT / "tests"


def test_the_shared_flight_cannot_be_changed_by_a_test(flight):
    a = flight("nominal")
    with pytest.raises(ValueError, match="read-only"):
        a.truth[0, 0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        a.nozzle_cmd[:] = 0.0
    with pytest.raises(ValueError, match="read-only"):
        next(iter(a.fsw.values()))[0] = 0.0
    with pytest.raises(TypeError):
        a.summary["q_err_psf"] = 1e9            # the summary is read-only (FlightSummary)
    a.summary.q_err_psf = 1e9                   # a test's own copy ...
    a.fsw.clear()
    b = flight("nominal")                       # ... the next one does not see
    assert b.summary["q_err_psf"] != 1e9 and b.fsw
    assert np.shares_memory(a.truth, b.truth)   # still flown once


def test_test_folders_mirror_the_packages():
    packages = {p.name for p in (ROOT / "rt_sim").iterdir() if (p / "__init__.py").exists()}
    packages |= {"flight_sw", "links"}
    folders = {p.name for p in TESTS.iterdir() if p.is_dir() and p.name != "__pycache__"}
    assert folders <= packages, folders - packages
    assert {"plant", "run", "record", "studies", "cli", "links", "flight_sw"} <= folders
    names = [p.name for p in TESTS.rglob("test_*.py")]
    assert len(names) == len(set(names)), "pytest needs unique basenames (no __init__.py here)"
    assert not list(TESTS.rglob("__init__.py"))   # one would shadow links/ or flight_sw/


# an assertion that a measured duration is under a bound: `assert ... perf_counter() - t0 < x`
TIMED = re.compile(r"assert[^\n#]*(perf_counter|monotonic|time)\(\)\s*-\s*\w+\s*<")


def test_no_test_asserts_a_wall_clock_bound():
    hits = [f"{p.relative_to(ROOT)}:{i}" for p in TESTS.rglob("*.py")
            if p.resolve() != Path(__file__).resolve()
            for i, line in enumerate(p.read_text().splitlines(), 1) if TIMED.search(line)]
    assert hits == [], f"timing belongs in bench/ (make bench): {hits}"
    assert TIMED.search("    assert time.monotonic() - t0 < 1.0")   # the pattern itself works


def test_a_per_test_timeout_and_the_markers_are_configured(pytestconfig):
    ini = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["pytest"]["ini_options"]
    assert pytestconfig.pluginmanager.hasplugin("timeout")
    assert float(pytestconfig.getini("timeout")) == ini["timeout"] >= 60
    assert pytestconfig.getini("timeout_method") == "thread"   # a traceback even in C code
    names = {m.split(":")[0] for m in pytestconfig.getini("markers")}
    assert {"slow", "browser"} <= names
    assert "--strict-markers" in ini["addopts"]
    make = (ROOT / "Makefile").read_text()
    assert re.search(r'^test-fast:.*\n\t.*-m "not slow and not browser"', make, re.M)
