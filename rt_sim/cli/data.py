"""``rtsim export`` and ``rtsim compare``: a flight's telemetry as a table, and flights side by
side (rt_sim/record/table.py, rt_sim/record/compare.py)."""
from __future__ import annotations

import sys
from pathlib import Path


def _check_dir(path: Path, flag: str) -> None:
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise ValueError(f"{flag} {path}: directory {parent} does not exist")


def export_format(to: str | None, out: str | None) -> str:
    """--to, else the --out suffix (.csv, .parquet), else csv."""
    if to:
        return to
    if out and Path(out).suffix.lower() in (".parquet", ".pq"):
        return "parquet"
    return "csv"


def cmd_export(args) -> int:
    from rt_sim.record.table import recording_table, write_table   # pyarrow, rerun: here only
    fmt = export_format(args.to, args.out)
    src = Path(args.recording)
    out = Path(args.out) if args.out else src.with_suffix(f".{fmt}")
    _check_dir(out, "--out")
    if out.resolve() == src.resolve():
        raise ValueError(f"--out {out}: that is the recording itself")
    prefix = "/" + args.entities.strip("/") if args.entities else "/"
    table = recording_table(src, prefix, salvage=args.salvage)
    write_table(table, out, fmt)
    t_end = table.t_ns[-1] / 1e9 if table.t_ns.size else 0.0
    if not table.complete:
        print(f"rtsim: partial recording: {table.meta['notes']}; exported what it holds "
              f"(to t = {t_end:.2f} s)", file=sys.stderr)
    print(f"exported {len(table.columns)} signals x {table.t_ns.size} rows "
          f"(t = 0 - {t_end:.2f} s) to {out}")
    return 0


def cmd_compare(args) -> int:
    from rt_sim.record import compare              # matplotlib, pyarrow, rerun: here only
    if len(args.recordings) < 2:
        raise ValueError("compare: give two recordings or more")
    out = Path(args.plot) if args.plot is not None else None
    if out is not None:
        compare.check_plot_path(out)              # before reading anything
    tables = compare.read_runs(args.recordings)
    labels = compare.run_labels(tables, args.recordings)
    for tab, label in zip(tables, labels):
        if not tab.complete:
            print(f"rtsim: {label}: partial recording: {tab.meta['notes']}", file=sys.stderr)
    if out is None:
        return compare.view_runs(tables, labels, args.web)
    compare.plot_runs(tables, labels, out)
    print(f"compared {len(tables)} runs ({', '.join(labels)}): {out}")
    return 0


def register(sub) -> None:
    exp = sub.add_parser(
        "export", help="a recording's signals as a CSV or Parquet table (one column per "
                       "signal, on sim_time)",
        description="Every scalar signal of both processes, one column per signal named "
                    "<entity>/<series> as the viewer shows it (the series name ends in its "
                    "unit), on the sim_time index; the run's metadata (scenario, flight-"
                    "software parameters, commit, run id) in the CSV's '#' lines or the "
                    "Parquet schema's metadata. A killed run's recording exports what it "
                    "holds, and says so.")
    exp.add_argument("recording", help="an .rrd file written by rtsim fly")
    exp.add_argument("--to", choices=("csv", "parquet"), default=None,
                     help="format (default: from --out's suffix, else csv)")
    exp.add_argument("--out", metavar="PATH",
                     help="file to write (default: the recording's path, .csv or .parquet)")
    exp.add_argument("--entities", metavar="PREFIX",
                     help="only the signals under this entity path, e.g. /plant/aero or /fsw")
    exp.add_argument("--salvage", action="store_true",
                     help="a file cut short inside a message (a run killed while writing, a "
                          "copy cut short): export what precedes the cut")
    exp.set_defaults(func=cmd_export)

    cmp = sub.add_parser(
        "compare", help="flights side by side: one viewer with the recordings overlaid, or "
                        "a picture of their main signals",
        description="Two or more recordings overlaid, each series named by its run "
                    "(scenario/steering/commit): in one viewer with the rtsim layout, each "
                    "run under /run1, /run2, ... in its own shades; or, with --plot, a "
                    "picture of the main signals (q vs its target, q-alpha vs its limits, "
                    "alpha, gamma, the nozzle, the thrust and mass estimates).")
    cmp.add_argument("recordings", nargs="+", metavar="RUN.rrd", help="rtsim recordings")
    cmp.add_argument("--plot", metavar="PATH",
                     help="write a static picture (.png, .pdf or .svg, for a report or a "
                          "pull request), instead of opening a viewer")
    cmp.add_argument("--web", action="store_true",
                     help="serve the web viewer on 127.0.0.1 (printed URL) instead of the "
                          "native one")
    cmp.set_defaults(func=cmd_compare)
