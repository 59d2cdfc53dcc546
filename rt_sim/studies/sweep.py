"""The sweep off the thesis's matrix: every thrust profile x launch angle x wind, batch.

A default of the flight software is changed only once it has flown here, not only on the rows
of one table (an adaptive drag default once missed the sawtooth by 318 psf, unnoticed)::

    python -m rt_sim.studies.sweep                          # the defaults: 72 flights
    python -m rt_sim.studies.sweep --set fsw.launch_maneuver=vertical

prints one line per flight (Q_err, max q-alpha and its time, frames at a nozzle limit after
12 s, the estimator errors after 16 s), then the worst of each over the sweep per thrust
profile, and exits 1 if a flight's outcome is not ok (2, with one line, for a bad ``--set``,
typed as ``rtsim fly --set`` types it). Goals are issue 14's: |Q_err| <= 3 psf, no frame at a
nozzle limit.
"""
from __future__ import annotations

import argparse
import itertools
import sys
from dataclasses import dataclass

from flight_sw.options import OptionError, parse_assignment
from rt_sim.scenario import load_scenario
from rt_sim.studies.campaign import fly_case
from rt_sim.studies.distributed import Engine
from rt_sim.studies.thesis_tables import WINDS

THRUST_PROFILES = ("nominal", "thrust90", "thrust110", "gradient5", "gradient10", "sawtooth")
LAUNCH_ANGLES_DEG = (62.0, 90.0, 118.0)


@dataclass(frozen=True)
class SweepFlight:
    thrust: str
    launch_deg: float
    wind: str

    def overrides(self, sets: dict) -> dict:
        return {**WINDS[self.wind], "launch.angle_deg": self.launch_deg, **sets}


def sweep_flights() -> list[SweepFlight]:
    return [SweepFlight(t, a, w) for t, a, w in
            itertools.product(THRUST_PROFILES, LAUNCH_ANGLES_DEG, tuple(WINDS))]


def _line(f: SweepFlight, r: dict) -> str:
    return (f"{f.thrust:10s} {f.launch_deg:5.0f} {f.wind:5s}  Q_err {r['q_err_psf']:+7.2f}  "
            f"q-alpha {r['max_qalpha_deg_psf']:6.0f} at {r['t_max_qalpha_s']:5.2f} s  "
            f"limit {r['nozzle_at_limit_frames']:4d}  thrust {r['thrust_est_max_err_pct']:+6.2f} %"
            f"  mass {r['mass_est_max_err_pct']:+6.3f} %  {r['outcome']}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m rt_sim.studies.sweep", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="an override for every flight (repeatable)")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    flights = sweep_flights()
    try:
        sets = dict(parse_assignment(a) for a in args.set)
        load_scenario(flights[0].thrust, flights[0].overrides(sets))   # a bad key: now
    except OptionError as exc:
        print(f"sweep: error: {exc}", file=sys.stderr)
        return 2
    with Engine(n_workers=args.workers) as engine:
        results = engine.map(fly_case, [(f.thrust, f.overrides(sets)) for f in flights],
                             desc="sweep")
    bad = 0
    for f, r in zip(flights, results):
        print(_line(f, r))
        bad += r["outcome"] != "ok"
    print("\nworst per thrust profile: max |Q_err| psf, max q-alpha deg psf, max nozzle-limit "
          "frames, max |thrust err| %, max |mass err| %")
    for t in THRUST_PROFILES:
        rs = [r for f, r in zip(flights, results) if f.thrust == t]
        print(f"{t:10s} {max(abs(r['q_err_psf']) for r in rs):7.2f} "
              f"{max(r['max_qalpha_deg_psf'] for r in rs):7.0f} "
              f"{max(r['nozzle_at_limit_frames'] for r in rs):5d} "
              f"{max(abs(r['thrust_est_max_err_pct']) for r in rs):6.2f} "
              f"{max(abs(r['mass_est_max_err_pct']) for r in rs):6.3f}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
