"""``rtsim campaign thesis`` and ``rtsim montecarlo``; the ``fly --montecarlo`` helper.

    rtsim campaign thesis [--out DIR] [--scheduler tcp://HOST:PORT] [--workers N]
    rtsim montecarlo [--runs N] --seed S [--steering LAW] [--scenario NAME] [--set K=V ...]
                     [--out DIR]
                     [--scheduler tcp://HOST:PORT] [--workers N] [--dispersions PATH]
    rtsim fly nominal --mode batch --montecarlo S:INDEX[:PATH]
    rtsim budget [--dispersions PATH] [--scenario NAME] [--set K=V ...] [--seeds N] [--out DIR]
                 [--scheduler tcp://HOST:PORT] [--workers N]

The campaigns and the budget run on rt_sim.studies.distributed: an embedded loopback cluster by
default, an existing Dask cluster with ``--scheduler``, this process with ``--scheduler
inprocess``. User errors end with one line and exit status 2 (the main
CLI's handler: OptionError / ValueError).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rt_sim.scenario import load_scenario
from rt_sim.studies.dispersions import check_applies, check_campaign, load_dispersions
from rt_sim.studies.draws import mc_scenario, parse_run_ref

STEERING = ("predictive", "logarithmic", "exponential")


def _add_engine_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="run on an existing Dask cluster (default: an embedded local cluster "
                        "on 127.0.0.1; 'inprocess': serially in this process, no Dask)")
    p.add_argument("--workers", type=int, default=2,
                   help="worker processes of the embedded cluster (default 2)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _engine(args):
    # the studies' engine, campaign and Monte Carlo modules load numba and the plant (~1 s):
    # imported by the commands that fly, not at every rtsim start-up (rtsim --help: 0.2 s)
    from rt_sim.studies.distributed import Engine
    return Engine(args.scheduler, n_workers=args.workers, progress=not args.no_progress)


def _out_dir(text: str, flag: str = "--out") -> Path:
    out = Path(text)
    if out.exists() and not out.is_dir():
        raise ValueError(f"{flag} {out}: exists and is not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)      # results/thesis on a fresh checkout
    except OSError as exc:
        raise ValueError(f"{flag} {out}: cannot create ({exc.strerror})") from None
    return out


def cmd_campaign_thesis(args) -> int:
    # numba and the plant: not at every rtsim start-up (see _engine)
    from rt_sim.studies.campaign import acceptance, run_thesis
    from rt_sim.studies.campaign_report import table_markdown, write_campaign
    out = _out_dir(args.out)
    with _engine(args) as engine:
        print(f"thesis campaign on {engine.description}", file=sys.stderr)
        result = run_thesis(engine)
    paths = write_campaign(result, out)
    if args.tables:
        for tab in result.tables:
            print(table_markdown(tab))
    rows = sum(len(tab.rows) for tab in result.tables)
    print(f"{len(result.tables)} tables, {rows} rows: {len(result.flights)} distinct flights in "
          f"{result.wall_s:.1f} s on {result.engine}")
    checks = acceptance(result)
    for name, ok, detail in checks:
        print(f"{'PASS' if ok else 'MISS'}: {name} ({detail})")
    missed = sum(not ok for _n, ok, _d in checks)
    print(f"verdict: {len(checks) - missed} of {len(checks)} checks pass")
    print(f"wrote {len(paths)} files to {out} (every table: {out}/table_*.md; README table: "
          f"{out / 'README_table.md'}; --tables prints them)")
    return 1 if missed else 0


def cmd_montecarlo(args) -> int:
    from rt_sim import api                           # numba and the plant (see _engine)
    from rt_sim.studies import montecarlo_report as mc_report
    from rt_sim.studies import montecarlo_stats as mc_stats
    if args.runs is None:
        args.runs = mc_stats.STANDARD_RUNS
    if args.runs < 1:
        raise ValueError(f"--runs {args.runs}: must be at least 1")
    if args.seed < 0:
        raise ValueError(f"--seed {args.seed}: must be >= 0")
    dset = load_dispersions(args.dispersions)
    sets = list(args.set or [])
    check_campaign(dset, args.scenario, sets, args.steering)     # refused before any engine
    out = _out_dir(args.out or f"results/montecarlo-s{args.seed}-{args.steering}")
    with _engine(args) as engine:
        print(f"montecarlo: {args.runs} runs, seed {args.seed}, {args.steering}, on "
              f"{engine.description}", file=sys.stderr)
        res = api.montecarlo(args.runs, args.seed, steering=args.steering,
                             scenario=args.scenario, set=sets, dispersions=dset, engine=engine)
    paths = mc_report.write_outputs(res, out)
    mc_report.print_report(res, paths)
    return 0


def cmd_budget(args) -> int:
    from rt_sim.studies import budget as bd          # numba and the plant (see _engine)
    if args.seeds < 1:
        raise ValueError(f"--seeds {args.seeds}: must be at least 1")
    dset = load_dispersions(args.dispersions)
    sets = list(args.set or [])
    check_applies(dset, load_scenario(args.scenario, sets))
    out = _out_dir(args.out)
    with _engine(args) as engine:
        print(f"budget: {args.scenario}, {dset.source}, on {engine.description}",
              file=sys.stderr)
        b = bd.run_budget(dset, args.scenario, sets, args.seeds, engine)
    text = bd.budget_markdown(b)
    (out / "budget.md").write_text(text)
    print(text, end="")
    print(f"{b.flights} flights in {b.wall_s:.1f} s on {b.engine}")
    print(f"wrote {out / 'budget.md'}", file=sys.stderr)
    return 0


def register(subparsers) -> None:
    """Add ``campaign``, ``montecarlo`` and ``budget`` to the ``rtsim`` sub-commands."""
    camp = subparsers.add_parser("campaign", help="fly a campaign of batch flights")
    csub = camp.add_subparsers(dest="campaign", required=True)
    th = csub.add_parser("thesis", help="every case of the thesis's Chapter 7, ours beside "
                                        "the thesis's: Markdown, CSV and PNG per table")
    th.add_argument("--out", default="results/thesis", metavar="DIR",
                    help="output directory (default results/thesis)")
    th.add_argument("--tables", action="store_true",
                    help="also print every table as Markdown (they are written to --out)")
    _add_engine_args(th)
    th.set_defaults(func=cmd_campaign_thesis)

    mcp = subparsers.add_parser("montecarlo", help="dispersed batch flights, each reproducible "
                                                   "from (seed, index)")
    mcp.add_argument("--runs", type=int, default=None, metavar="N",
                     help="runs to fly (default 1,705: no failure in them shows 99.865 %% "
                          "success with 90 %% confidence)")
    mcp.add_argument("--seed", type=int, required=True, metavar="S")
    mcp.add_argument("--steering", choices=STEERING, default="predictive")
    mcp.add_argument("--scenario", default="nominal",
                     help="base scenario the dispersions apply to (default nominal)")
    mcp.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                     help="scenario key for every run, before the draws (repeatable), e.g. "
                          "--set fsw.drag_model=fixed; one the file draws in every run is "
                          "refused")
    mcp.add_argument("--dispersions", metavar="PATH",
                     help="dispersion TOML (default: the package's rt_sim/studies/dispersions.toml)")
    mcp.add_argument("--out", metavar="DIR",
                     help="output directory (default results/montecarlo-s<S>-<steering>)")
    _add_engine_args(mcp)
    mcp.set_defaults(func=cmd_montecarlo)

    bud = subparsers.add_parser("budget", help="one dispersion at a time at both ends of its "
                                               "range: what each costs in Q_err and q-alpha")
    bud.add_argument("--dispersions", metavar="PATH",
                     help="dispersion TOML (default: the package's rt_sim/studies/dispersions.toml)")
    bud.add_argument("--scenario", default="nominal", help="base scenario (default nominal)")
    bud.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                     help="scenario key for every flight (repeatable)")
    bud.add_argument("--seeds", type=int, default=10, metavar="N",
                     help="seeds flown per seeded process (thrust shape, wind; default 10)")
    bud.add_argument("--out", default="results/budget", metavar="DIR",
                     help="output directory for budget.md (default results/budget)")
    _add_engine_args(bud)
    bud.set_defaults(func=cmd_budget)


def montecarlo_scenario(args):
    """The scenario of ``rtsim fly SCENARIO --montecarlo S:INDEX[:PATH]``: exactly the one
    run INDEX of ``rtsim montecarlo --seed S --scenario SCENARIO`` flew (``--set`` is applied
    before the draws; a ``--set`` of a key the file draws in every run is refused)."""
    seed, index, path = parse_run_ref(args.montecarlo)
    dset = load_dispersions(path)
    return mc_scenario(args.scenario, seed, index, dset, list(args.set or []),
                       getattr(args, "steering", None))
