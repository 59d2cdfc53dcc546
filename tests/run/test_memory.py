"""A batch flight reuses the pages the flight before it freed (rt_sim/run/memory.py): a
campaign's flights do not fault their arrays in again, page by page, each time."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

# Three nominal batch flights in a fresh process; the page faults of the third. With
# ``keep`` False, keep_freed_memory is made a no-op first: the same measure, glibc's defaults.
_SCRIPT = """
import json, resource, sys
import rt_sim.run.flight as flight
from rt_sim.scenario import load_scenario
if sys.argv[1] == "0":
    flight.keep_freed_memory = lambda: False
scn = load_scenario("nominal")
flight.fly_batch(scn); flight.fly_batch(scn)
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
flight.fly_batch(scn)
print(json.dumps(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before))
"""


def _third_flight_faults(keep: bool) -> int:
    out = subprocess.run([sys.executable, "-c", _SCRIPT, "1" if keep else "0"], cwd=ROOT,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_a_later_batch_flight_reuses_the_freed_pages():
    from rt_sim.run.memory import keep_freed_memory
    if not keep_freed_memory():
        pytest.skip("not glibc: malloc's thresholds cannot be set")
    default, kept = _third_flight_faults(False), _third_flight_faults(True)
    # a nominal flight's arrays are ~4 MB: ~1,000 pages with glibc's defaults (550-1,000
    # measured), a handful when they are kept
    assert default > 300, default
    assert kept < 100, (kept, default)
