"""`make bench`: run every benchmark and write bench/results.json.

Each entry: name, value, unit, and the baseline it is compared with, measured in the same run
(or the stated target). No timing is asserted anywhere in the test suite.
"""
from __future__ import annotations

import importlib
import platform
import sys
import time
import traceback
from pathlib import Path

from rt_sim import strict_json

MODULES = ("bench.core_bench", "bench.link_bench", "bench.hil_bench", "bench.logging_bench",
           "bench.mc_bench", "bench.live_viewer_latency")


def main() -> int:
    results: list = []
    failures = []
    for name in MODULES:
        try:
            mod = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:
                continue            # a benchmark module not written yet
            raise
        t0 = time.perf_counter()
        try:
            mod.run(results)
        except Exception:               # report and carry on: one broken bench must not hide others
            failures.append(name)
            traceback.print_exc()
        print(f"# {name}: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    doc = {"machine": {"python": platform.python_version(), "platform": platform.platform()},
           "when": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
           "results": results, "failed_modules": failures}
    out = Path(__file__).with_name("results.json")
    strict_json.write(out, doc)
    for r in results:
        b = r.get("baseline")
        if isinstance(b, dict):
            base = f"{b.get('name', '')}: {b.get('value', float('nan')):.3f} {b.get('unit', '')}"
        else:
            base = f"baseline: {b}"
        print(f"{r['name']:<45} {r['value']:>12.3f} {r['unit']:<16} | {base}")
    print(f"wrote {out}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
