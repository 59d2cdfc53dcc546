"""Fly the nominal scenario in batch through the Python API and print the thesis's two numbers.

    python examples/fly_nominal.py [--set KEY=VALUE ...]

Q_err (dynamic pressure at burnout minus the desired one, psf) and the largest q-alpha up to
burnout (deg psf) come from the flight's typed summary; the flight software's telemetry is
in ``rec.fsw``, named numpy columns. Exits with the flight's status: 0 when it flew, non-zero
when it did not (a fault, a ground impact, Q_err or q-alpha out of bounds).
"""
from __future__ import annotations

import argparse
import sys

import rt_sim
from rt_sim.outcome import exit_status


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a scenario key over the nominal scenario (repeatable)")
    args = ap.parse_args(argv)
    rec = rt_sim.fly("nominal", mode="batch", set=args.set)
    s = rec.summary
    alpha = rec.fsw["alpha_est_rad"]
    print(f"outcome      {s.outcome}")
    if s.q_err_psf is not None:
        print(f"Q_err        {s.q_err_psf:+.2f} psf")
        print(f"max q-alpha  {s.max_qalpha_deg_psf:.0f} deg psf at t = {s.t_max_qalpha_s:.2f} s")
    else:
        print(f"no burnout: the flight ended at t = {rec.truth_t_s[-1]:.2f} s")
    print(f"frames       {s.frames} ({alpha.size} telemetry rows)")
    return exit_status(s.outcome)


if __name__ == "__main__":
    sys.exit(main())
