"""The flight software's warm-up reaches every numba kernel a flight calls from Python.

A kernel first called in flight is loaded from the cache (or compiled) then, inside a frame:
the kick's re-targeting kernels, first called at 6.0 s, cost that frame 6 ms and a late
command in every realtime flight. The check is on numba's own record, not on time: in a fresh
process, ``FlightSoftware.warm_up`` runs, the signatures of every dispatcher in flight_sw are
noted, a whole flight is flown a frame at a time through Python (as the flight-software
process steps it), and no dispatcher may have gained a signature.
"""
import subprocess
import sys

import pytest

PROBE = r"""
import importlib, pkgutil, sys
import flight_sw
from numba.core.registry import CPUDispatcher
from flight_sw.config import FswConfig
from flight_sw.core import FlightSoftware
from rt_sim.run.flight import fly_batch_stepwise
from rt_sim.scenario import load_scenario

scn = load_scenario(sys.argv[1], dict(a.split("=", 1) for a in sys.argv[2:]))
FlightSoftware(FswConfig.from_options(scn.values)).warm_up()

def dispatchers():
    out = {}
    for info in pkgutil.iter_modules(flight_sw.__path__):
        if info.name == "__main__":
            continue
        mod = importlib.import_module("flight_sw." + info.name)
        for name, obj in vars(mod).items():
            if isinstance(obj, CPUDispatcher) and obj.__module__ == mod.__name__:
                out[mod.__name__ + "." + name] = set(map(str, obj.signatures))
    return out

before = dispatchers()
fly_batch_stepwise(scn)
after = dispatchers()
missed = sorted(k for k in after if after[k] - before.get(k, set()))
print("KERNELS", len(after), "WARMED", sum(1 for v in before.values() if v))
print("MISSED", ",".join(missed))
"""

CASES = {
    "nominal, predictive": ("nominal",),
    "sawtooth (the drag filter's misfit)": ("sawtooth",),
    "118 deg, head wind": ("launch118", "wind.profile=thesis99", "wind.direction=head"),
    "logarithmic": ("nominal", "fsw.steering=logarithmic"),
    "exponential": ("nominal", "fsw.steering=exponential"),
}


@pytest.mark.parametrize("name", list(CASES))
def test_no_kernel_is_first_called_in_flight(name):
    out = subprocess.run([sys.executable, "-c", PROBE, *CASES[name]], capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    lines = dict(line.split(" ", 1) for line in out.stdout.splitlines()
                 if line.startswith(("KERNELS", "MISSED")))
    assert int(lines["KERNELS"].split()[0]) > 20           # the probe found the dispatchers
    assert lines["MISSED"].strip() == "", f"first called in flight: {lines['MISSED']}"
