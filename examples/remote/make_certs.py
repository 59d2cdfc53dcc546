#!/usr/bin/env python3
"""Generate a throwaway CA, the plant and flight-computer certificates, a user/password and the
two zenoh configuration files for a flight computer on another machine.

    python examples/remote/make_certs.py OUT_DIR --run-id bench1 --plant-host 192.168.1.20

writes

    OUT_DIR/certs/ca.pem  ca.key          the CA (keep ca.key off both machines afterwards)
    OUT_DIR/certs/plant.pem  plant.key    the plant's certificate, SAN = every --plant-host
    OUT_DIR/certs/fsw.pem  fsw.key        the flight computer's client certificate (mTLS)
    OUT_DIR/certs/credentials             "user:password" (the plant's usrpwd dictionary)
    OUT_DIR/plant.json5                   for: rtsim fly ... --zenoh-config plant.json5
    OUT_DIR/fsw.json5                     for: python -m flight_sw ... --zenoh-config fsw.json5

Copy to the flight computer: ``fsw.json5``, ``certs/ca.pem``, ``certs/fsw.pem`` and
``certs/fsw.key``, into ``--fsw-dir`` (the paths in fsw.json5 point there; by default they
point at OUT_DIR/certs, which is right for a trial on one machine). Uses the ``openssl``
command line tool. 127.0.0.1 is always in the plant certificate's SAN, so the same files work
for a loopback trial.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

try:
    from rt_sim.tools import security
except ImportError:  # run from a checkout without rtsim installed
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    from rt_sim.tools import security


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="make_certs.py", description=__doc__.split("\n")[0])
    ap.add_argument("out_dir", type=Path)
    ap.add_argument("--run-id", required=True, help="the run id the ACL confines the peer to")
    ap.add_argument("--plant-host", action="append", default=[],
                    help="IP or DNS name the flight computer uses to reach the plant "
                         "(repeatable; goes into the plant certificate's SAN)")
    ap.add_argument("--port", type=int, default=7447)
    ap.add_argument("--user", default=security.DEFAULT_USER)
    ap.add_argument("--password", help="default: a random one")
    ap.add_argument("--fsw-dir", help="where ca.pem, fsw.pem, fsw.key will be on the flight "
                                      "computer (default: OUT_DIR/certs)")
    ap.add_argument("--no-mtls", action="store_true",
                    help="TLS + password only (no client certificate)")
    ap.add_argument("--days", type=int, default=30)
    ap.add_argument("--force", action="store_true", help="replace an existing CA in OUT_DIR")
    args = ap.parse_args(argv)
    try:
        security.check_run_id(args.run_id)
        hosts = ["127.0.0.1"] + [h for h in args.plant_host if h != "127.0.0.1"]
        main_host = args.plant_host[0] if args.plant_host else "127.0.0.1"
        h = f"[{main_host}]" if ":" in main_host else main_host
        endpoint = f"tls/{h}:{args.port}"
        if (args.out_dir / "certs" / "ca.pem").exists() and not args.force:
            raise ValueError(f"{args.out_dir / 'certs'} already holds a CA (--force replaces it)")
        certs = security.make_certificates(args.out_dir / "certs", plant_hosts=hosts,
                                           days=args.days, overwrite=args.force)
        security.write_credentials(certs.credentials, args.user, args.password)
        plant, fsw = security.write_config_files(
            args.out_dir, args.run_id, endpoint, certs.dir, args.user,
            fsw_certs_dir=args.fsw_dir, mtls=not args.no_mtls)
    except (ValueError, RuntimeError, OSError) as exc:
        print(f"make_certs.py: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {certs.dir}/ (CA, plant and flight-computer certificates, credentials)")
    print(f"wrote {plant} and {fsw} (run {args.run_id}, endpoint {endpoint})")
    remote = "" if main_host == "127.0.0.1" else " --allow-remote"
    print(f"plant:  rtsim fly nominal --run-id {args.run_id} --mode realtime --fsw external "
          f"--listen {endpoint}{remote} --zenoh-config {plant}")
    print(f"flight: python -m flight_sw --run-id {args.run_id} --connect {endpoint}{remote} "
          f"--zenoh-config {args.fsw_dir + '/fsw.json5' if args.fsw_dir else fsw}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
