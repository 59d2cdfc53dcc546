#!/usr/bin/env python3
"""Can this machine join a plant's run? Opens one zenoh session with a flight-software config
and zenoh's own warnings on (rtsim does not turn them on), and looks for the plant's liveliness
token, without flying anything.

    python examples/remote/check_link.py --run-id bench1 --connect tls/192.0.2.10:7447 \
        --allow-remote --zenoh-config fsw.json5

Start the plant first (``rtsim fly ... --fsw external``; it waits 120 s for a flight software).
Exit status 0: session up and the plant of that run seen; 1: not (zenoh's warnings above say
why: "Received a close message ... in response to an OpenSyn" is a refused user/password,
"peer sent no certificates" on the plant a missing client certificate, a certificate error a
CA or SAN mismatch); 2: bad arguments or config.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

try:
    from links.zenoh_config import make_config
except ImportError:  # run from a checkout without rtsim installed
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    from links.zenoh_config import make_config

import zenoh


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="check_link.py", description=__doc__.split("\n")[0])
    ap.add_argument("--run-id", required=True)
    ap.add_argument("--connect", help="the plant's endpoint (default: the file's)")
    ap.add_argument("--zenoh-config", required=True)
    ap.add_argument("--allow-remote", action="store_true")
    ap.add_argument("--timeout", type=float, default=5.0)
    args = ap.parse_args(argv)
    zenoh.init_log_from_env_or("warn")
    try:
        conf = make_config("fsw", connect=[args.connect] if args.connect else None,
                           user_config_path=args.zenoh_config, allow_remote=args.allow_remote)
        conf.insert_json5("connect/timeout_ms", json.dumps(int(args.timeout * 1000)))
        conf.insert_json5("connect/exit_on_failure", "true")
    except (ValueError, zenoh.ZError) as exc:
        print(f"check_link.py: error: {exc}", file=sys.stderr)
        return 2
    try:
        session = zenoh.open(conf)
    except zenoh.ZError as exc:
        print(f"check_link.py: no session: {exc}", file=sys.stderr)
        return 1
    try:
        key = f"rtsim/{args.run_id}/alive/plant"
        deadline = time.monotonic() + args.timeout
        while time.monotonic() < deadline:
            replies = list(session.liveliness().get(key, timeout=1.0))
            if any(r.ok is not None for r in replies):
                print(f"check_link.py: OK, session up and {key} alive")
                return 0
            time.sleep(0.2)
        print(f"check_link.py: session up but no {key} (another run id, or the plant's ACL "
              f"does not allow this run)", file=sys.stderr)
        return 1
    finally:
        session.close()


if __name__ == "__main__":
    sys.exit(main())
