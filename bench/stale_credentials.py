"""Issue 34's credential goal, measured: 0 credential folders left after 10 SIGKILLed plants
and one more flight.

    .venv/bin/python -m bench.stale_credentials

Starts ``rtsim fly nominal --mode lockstep --fsw external`` ten times on 127.0.0.1 (each
makes its run's credential folder, prints its path, and waits for a flight software), SIGKILLs
each once it has printed the path (a SIGKILLed plant cannot remove its folder), counts the
folders, flies one more short lockstep flight, and counts again. Every process is bounded
(120 s) and stopped by its pid; the folders live in a private XDG_RUNTIME_DIR, so other runs
on the machine are neither counted nor touched.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PLANTS = 10
WAIT_S = 120.0


def _folders(base: Path) -> int:
    return sum(1 for p in base.iterdir() if p.name.startswith("rtsim-"))


def _kill_after_credential(env: dict) -> bool:
    p = subprocess.Popen([sys.executable, "-m", "rt_sim.cli", "fly", "nominal", "--mode",
                          "lockstep", "--no-record", "--fsw", "external"], cwd=ROOT, env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + WAIT_S
        while time.monotonic() < deadline:
            line = p.stdout.readline()
            if not line:
                return False
            if "the run's credential is" in line:
                return True
        return False
    finally:
        if p.poll() is None:
            os.kill(p.pid, signal.SIGKILL)
        p.wait()


def main() -> int:
    with tempfile.TemporaryDirectory(prefix="stale-cred-") as tmp:
        base = Path(tmp)
        env = dict(os.environ, XDG_RUNTIME_DIR=str(base))
        started = sum(_kill_after_credential(env) for _ in range(PLANTS))
        before = _folders(base)
        out = subprocess.run([sys.executable, "-m", "rt_sim.cli", "fly", "nominal", "--mode",
                              "lockstep", "--no-record", "--set", "run.stop_s=1.0"], cwd=ROOT,
                             env=env, capture_output=True, text=True, timeout=WAIT_S)
        after = _folders(base)
    print(f"plants SIGKILLed after printing their credential: {started} of {PLANTS}")
    print(f"credential folders left by them: {before}")
    print(f"one more flight: exit {out.returncode}; "
          f"{next((ln for ln in out.stdout.splitlines() if 'removed' in ln), 'no removal line')}")
    print(f"credential folders left after it: {after}")
    return 0 if started == PLANTS and after == 0 and out.returncode == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
