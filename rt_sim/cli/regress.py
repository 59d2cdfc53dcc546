"""``rtsim regress`` and ``rtsim replay`` (recorded-run regression, rt_sim/studies/regress.py)."""
from __future__ import annotations

from pathlib import Path


def cmd_regress(args) -> int:
    from rt_sim import api                  # numba and the plant load here, not for --help
    from rt_sim.studies import regress
    if args.update:
        if not args.reason:
            raise regress.GoldenError("--update needs --reason TEXT (it is kept beside the goldens)")
        if args.set:
            raise regress.GoldenError("--update re-blesses the goldens as they are: no --set")
        paths = regress.bless(args.reason, mode=args.mode)
        for path in paths:
            print(f"blessed {path}")
        print(f"{len(paths)} golden(s) rewritten, {len(regress.GOLDEN_RUNS) - len(paths)} "
              "unchanged")
        return 0
    plot_dir = Path(args.plot) if args.plot else None
    if plot_dir is not None:
        parent = plot_dir.parent if str(plot_dir.parent) else Path(".")
        if not parent.is_dir() or (plot_dir.exists() and not plot_dir.is_dir()):
            raise regress.GoldenError(f"--plot {plot_dir}: not a directory, nor one to make "
                                      f"in an existing {parent}")
    reports = api.regress(args.set or [], mode=args.mode, only=args.run or ())
    for r in reports:
        for line in r.table():
            print(line)
    if plot_dir is not None and not all(r.passed for r in reports):
        from rt_sim.studies.regress_plots import plot_failures   # matplotlib: only here
        plot_dir.mkdir(exist_ok=True)
        for path in plot_failures(reports, plot_dir):
            print(f"picture: {path}")
    if args.view:
        if all(r.passed for r in reports):
            print("--view: nothing failed, no viewer")
        else:
            from rt_sim.studies.regress_view import view_failures   # rerun: only here
            view_failures(reports, args.web)
    failed = sum(not r.passed for r in reports)
    print(f"{len(reports) - failed} passed, {failed} failed")
    return 1 if failed else 0


def cmd_replay(args) -> int:
    from rt_sim.studies import regress      # numba and the plant load here, not for --help
    rep = regress.replay(Path(args.recording), fsw=args.fsw)
    print(rep.line())
    return 0 if rep.passed else 1


def register(sub) -> None:
    reg = sub.add_parser("regress", help="re-fly the golden runs and compare them signal by signal")
    reg.add_argument("--set", action="append", metavar="KEY=VALUE",
                     help="override applied to every re-flight (what does it change?)")
    reg.add_argument("--mode", choices=("lockstep", "batch"), default="lockstep")
    reg.add_argument("--run", action="append", metavar="NAME", help="only this golden run")
    reg.add_argument("--update", action="store_true", help="re-bless the goldens (overwrites)")
    reg.add_argument("--reason", help="why the goldens are re-blessed (kept in BLESSINGS.json)")
    reg.add_argument("--plot", metavar="DIR",
                     help="for every failing golden, DIR/<golden>.png: the first signal out "
                          "of tolerance beside its golden, with its tolerance band")
    reg.add_argument("--view", action="store_true",
                     help="open every failing golden in one viewer beside the flight that "
                          "failed, on its first signal out of tolerance, its band drawn")
    reg.add_argument("--web", action="store_true",
                     help="with --view: the web viewer on 127.0.0.1 (printed URL)")
    reg.set_defaults(func=cmd_regress)

    rep = sub.add_parser("replay", help="feed a golden's sensor frames to a flight software and "
                                        "compare its commands with the recorded ones")
    rep.add_argument("recording", help="a golden run's directory or its run.rrd")
    rep.add_argument("--fsw", default="builtin", metavar="CMD",
                     help="flight software to check: builtin, or a command (see rtsim fly --fsw)")
    rep.set_defaults(func=cmd_replay)
