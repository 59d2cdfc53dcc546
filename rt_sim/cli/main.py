"""The ``rtsim`` command line.

Every user error (unknown scenario or key, bad value, bad ``--set``, unreadable file) ends
with exit status 2 and one line naming what is wrong; no traceback.
"""
from __future__ import annotations

import argparse
import os
import signal
import sys
from collections.abc import Mapping
from pathlib import Path

from flight_sw.config import FSW_SCHEMA, STEERING_LAWS
from flight_sw.options import OptionError
from links.realtime import is_interrupt
from rt_sim import strict_json
from rt_sim.cli import campaign as cli_campaign
from rt_sim.cli import data as cli_data
from rt_sim.cli import keys as cli_keys
from rt_sim.cli import regress as cli_regress
from rt_sim.api import fly_scenario, scenario_of
from rt_sim.run.flight import compile_kernels
from rt_sim.run.fsw_process import StartFault
from rt_sim.run.options import MODES, VIEWER_SETTLE_S, VIEWER_WAIT_S, FlyOptions
from rt_sim.outcome import EXIT_INTERNAL, EXIT_OK, EXIT_USAGE, exit_status
from rt_sim.record.summary_text import format_summary
from rt_sim.scenario import builtin_names, load_scenario

class UsageError(Exception):
    """A user error: printed as one line, exit status 2."""


def _scenario_from_args(args):
    return scenario_of(args.scenario, getattr(args, "steering", None), list(args.set or []))


def cmd_fly(args) -> int:
    # a Monte Carlo run's --set is judged on the run (its draws decided), not on the base
    scn = (cli_campaign.montecarlo_scenario(args) if args.montecarlo
           else _scenario_from_args(args))
    if args.summary:
        _check_writable(Path(args.summary), "--summary")
    rec = fly_scenario(scn, FlyOptions.from_namespace(args))    # typed from here on
    try:
        print(format_summary(rec.summary))
        if args.summary:
            strict_json.write(args.summary, rec.summary, sort_keys=True)
        if rec.viewer is not None:
            from rt_sim.record.show import serve_viewer  # rerun: only with a viewer
            # after the summary: a web viewer serves until Ctrl-C, unless the flight itself
            # was interrupted (one Ctrl-C ends everything)
            serve_viewer(rec.viewer, serve=not rec.summary.interrupted)
    except BaseException:
        # a Ctrl-C (or an error) between the flight and the serving: a web viewer, in a
        # session of its own, would outlive rtsim; it ends with the run, as after an
        # interrupted flight (a native viewer's window stays, as it always does)
        if rec.viewer is not None:
            from rt_sim.record.show import serve_viewer
            serve_viewer(rec.viewer, serve=False)
        raise
    return exit_status(rec.summary.outcome)


def cmd_compile(args) -> int:
    secs = compile_kernels()
    print(f"rtsim: kernels compiled or loaded in {secs:.1f} s "
          f"(cache {os.environ.get('NUMBA_CACHE_DIR', 'numba default')})")
    return 0


def cmd_view(args) -> int:
    from rt_sim.record.viewer import view                 # rerun: only to view
    return view(args.recording, args.web)


def cmd_scenarios(args) -> int:
    for name in builtin_names():
        print(f"{name:<12} {load_scenario(name)['description']}")
    return 0


def cmd_show(args) -> int:
    print(_scenario_from_args(args).to_toml(), end="")
    return 0


def cmd_stability(args) -> int:
    from flight_sw import stability         # numba and the reference flight: only here
    stability.run(design=args.design)
    return 0


def _check_writable(path: Path, flag: str) -> None:
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise UsageError(f"{flag} {path}: directory {parent} does not exist")


def _choices_help(described: Mapping[str, str], default: str) -> str:
    """An option's --help: one line a choice, ``a: what a does``, then the default."""
    return "\n".join(f"{k}: {v}" for k, v in described.items()) + f"\n(default: {default})"


class _LinesFormatter(argparse.HelpFormatter):
    """Help texts keep their line breaks (one line a choice); each line is wrapped, its
    continuation indented."""

    def _split_lines(self, text, width):
        out = []
        for line in text.splitlines():
            first, *rest = super()._split_lines(line, width)
            out.append(first)
            if rest:
                out += ["  " + r for r in super()._split_lines(" ".join(rest), width - 2)]
        return out


STEERING_CHOICES = FSW_SCHEMA["fsw.steering"].choices
STEERING_HELP = _choices_help(
    STEERING_LAWS, f"the scenario's fsw.steering, {FSW_SCHEMA['fsw.steering'].default} unless "
                   "it sets one; --steering LAW is --set fsw.steering=LAW")


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="rtsim", description="Real-time boost-phase simulator")
    sub = ap.add_subparsers(dest="command", required=True)

    fly = sub.add_parser("fly", help="fly one scenario", formatter_class=_LinesFormatter)
    fly.add_argument("scenario", help="built-in scenario name or path to a .toml file")
    fly.add_argument("--mode", choices=tuple(MODES), default=FlyOptions.mode,
                     help=_choices_help(MODES, FlyOptions.mode))
    fly.add_argument("--steering", choices=STEERING_CHOICES, help=STEERING_HELP)
    fly.add_argument("--set", action="append", metavar="KEY=VALUE",
                     help="override a scenario key (repeatable), e.g. launch.angle_deg=118")
    fly.add_argument("--summary", metavar="PATH", help="write the summary as JSON")
    fly.add_argument("--fsw", default="builtin", metavar="CMD",
                     help="flight software: builtin (python -m flight_sw), a command, or external")
    fly.add_argument("--port", type=int, default=0, help="zenoh listen port (0: pick a free one)")
    fly.add_argument("--run-id", default=None, help="run id (default: generated)")
    fly.add_argument("--zenoh-config", metavar="PATH", help="your own zenoh JSON5 configuration")
    fly.add_argument("--allow-remote", action="store_true",
                     help="allow non-loopback endpoints (a remote flight computer)")
    fly.add_argument("--no-auth", dest="auth", action="store_false",
                     help="no per-run credential: any process on this machine may join the "
                          "run (for a flight software that cannot authenticate)")
    fly.add_argument("--listen", metavar="ENDPOINT", help="zenoh listen endpoint")
    fly.add_argument("--connect", action="append", metavar="ENDPOINT",
                     help="also connect to this zenoh endpoint (another bench, a router)")
    fly.add_argument("--record", metavar="PATH",
                     help="Rerun recording to write (default: recordings/<time>-<scenario>-<steering>.rrd)")
    fly.add_argument("--no-record", action="store_true",
                     help="no recording and no viewer (batch: nothing written to "
                          "recordings/; linked modes: the fastest lockstep)")
    fly.add_argument("--viewer", choices=("spawn", "web", "none"), default=None,
                     help="live viewer: native (web without a display), web on 127.0.0.1, or none "
                          "(default: spawn from a terminal, none otherwise)")
    fly.add_argument("--viewer-wait", dest="viewer_wait_s", type=float, default=VIEWER_WAIT_S,
                     metavar="S", help="with the web viewer, hold the clock up to S s for a page to "
                     f"connect (default {VIEWER_WAIT_S:g}; 0: start at once)")
    fly.add_argument("--viewer-settle", dest="viewer_settle_s", type=float,
                     default=VIEWER_SETTLE_S, metavar="S",
                     help="then S s more for a web page to take in the start-up before frame 0 "
                          f"(default {VIEWER_SETTLE_S:g})")
    fly.add_argument("--mission", metavar="PATH",
                     help="hand the flight software this mission data load (docs/MISSION.md: "
                          "weighed masses, the lot's Isp and burn rate or trace, the day's "
                          "sounding); or derive one: --set mission.load=vehicle")
    fly.add_argument("--montecarlo", metavar="S:INDEX", help="re-fly Monte Carlo run S:INDEX[:PATH]")
    fly.set_defaults(func=cmd_fly)

    comp = sub.add_parser("compile", help="compile every numba kernel into the cache (make "
                                          "setup does it; a first flight then starts at once)")
    comp.set_defaults(func=cmd_compile)

    lst = sub.add_parser("scenarios", help="list the built-in scenarios")
    lst.set_defaults(func=cmd_scenarios)

    show = sub.add_parser("show", help="print a scenario, resolved, as TOML",
                          formatter_class=_LinesFormatter)
    show.add_argument("scenario")
    show.add_argument("--set", action="append", metavar="KEY=VALUE")
    show.add_argument("--steering", choices=STEERING_CHOICES, help=STEERING_HELP)
    show.set_defaults(func=cmd_show)

    cli_keys.register(sub)

    stab = sub.add_parser("stability", help="margins of the pitch control loop at the design "
                                            "points (thesis Sec. 6.1-6.4)")
    stab.add_argument("--design", action="store_true",
                      help="design K_c at the four points and print the schedule to store")
    stab.set_defaults(func=cmd_stability)

    view = sub.add_parser("view", help="open a Rerun recording with the rtsim layout")
    view.add_argument("recording", help="an .rrd file written by rtsim fly")
    view.add_argument("--web", action="store_true",
                      help="serve the web viewer on 127.0.0.1 (printed URL) instead of the native one")
    view.set_defaults(func=cmd_view)
    cli_campaign.register(sub)
    cli_regress.register(sub)
    cli_data.register(sub)
    return ap


def _sigterm_as_interrupt(_signum, _frame):
    raise KeyboardInterrupt


def _interrupted() -> int:
    print("rtsim: interrupted", file=sys.stderr)
    return exit_status("interrupted")


def main(argv: list[str] | None = None) -> int:
    try:
        signal.signal(signal.SIGTERM, _sigterm_as_interrupt)   # stop cleanly, keep the data
    except ValueError:
        pass                                                   # not the main thread
    ap = build_parser()
    args = ap.parse_args(argv)
    try:
        return args.func(args)
    except (OptionError, UsageError, ValueError) as exc:
        print(f"rtsim: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except StartFault as exc:
        print(f"rtsim: fault before frame 0: {exc}", file=sys.stderr)
        return exit_status("fault")
    except KeyboardInterrupt:
        if os.environ.get("RTSIM_DEBUG"):
            raise
        return _interrupted()
    except BrokenPipeError:              # `rtsim ... | head`: the reader left, nothing is wrong
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())         # no second error when Python flushes
        return EXIT_OK
    except Exception as exc:             # one line, not a traceback, for anything unforeseen
        if os.environ.get("RTSIM_DEBUG"):
            raise
        if is_interrupt(exc):            # a Ctrl-C that landed inside a numba kernel
            return _interrupted()
        print(f"rtsim: internal error: {exc.__class__.__name__}: {exc}", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
