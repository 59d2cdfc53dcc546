"""A flight's summary as text: the table ``rtsim fly`` prints and the viewer's Run tab shows
(``/meta/summary``, rt_sim/record/meta.py ``log_summary``).

It reads a ``FlightSummary`` (rt_sim/run/summary.py) as the mapping it is, or a dict of its
keys, so it sits below both of its users: the recorder and the command line.
"""
from __future__ import annotations

import math
from collections.abc import Mapping

from rt_sim.outcome import exit_status
from rt_sim.plant.vehicle import QALPHA_DESIGN_LIMIT_DEG_PSF


SUMMARY_ROWS = (
    ("q at burnout", "q_burnout_psf", "psf", "{:.2f}"),
    ("Q_err", "q_err_psf", "psf", "{:+.2f}"),
    ("max q-alpha", "max_qalpha_deg_psf", "deg psf", "{:.0f}"),
    ("  at", "t_max_qalpha_s", "s", "{:.2f}"),
    ("burnout", "t_burnout_s", "s", "{:.2f}"),
    ("altitude at burnout", "alt_burnout_ft", "ft", "{:.0f}"),
    ("velocity at burnout", "v_burnout_fps", "ft/s", "{:.1f}"),
    ("gamma at burnout", "gamma_burnout_deg", "deg", "{:.2f}"),
    ("thrust est. max err (t>16 s)", "thrust_est_max_err_pct", "%", "{:+.3f}"),
    ("mass est. max err (t>16 s)", "mass_est_max_err_pct", "%", "{:+.3f}"),
    ("nozzle at a limit, 12 s-burnout", "nozzle_at_limit_frames", "frames", "{}"),
    ("sounding flown times", "sounding_factor", "", "{:+.2f}"),
    ("  from (the in-flight check)", "t_sounding_factor_s", "s", "{:.2f}"),
    ("wall time", "wall_s", "s", "{:.2f}"),
    ("real-time factor", "realtime_factor", "x", "{:.1f}"),
)


def _cell(fmt: str, value) -> str:
    """``value`` formatted, or ``n/a`` when there is none (None, NaN, +-inf)."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "n/a"
    return fmt.format(value)


# linked modes: {p50, p99, max} in microseconds
LINK_PERCENTILE_ROWS = (("frame lateness, us", "frame_lateness_us"),
                        ("round trip, us", "rtt_us"))


def format_summary(summary: Mapping) -> str:
    """The printed summary of a ``FlightSummary`` (or a dict of its keys)."""
    head = f"{summary['scenario']} / {summary['steering']} / {summary['mode']}"
    lines = [head, "-" * len(head)]
    for label, key, unit, fmt in SUMMARY_ROWS:
        if key in summary:
            lines.append(f"{label:<30} {_cell(fmt, summary[key]):>12} {unit}")
    pct = [(label, summary[key]) for label, key in LINK_PERCENTILE_ROWS if key in summary]
    if pct:
        lines.append(f"{'':<30} {'p50':>12} {'p99':>9} {'max':>9}")
        for label, p in pct:
            p = p or {}
            lines.append(f"{label:<30} {_cell('{:.0f}', p.get('p50')):>12} "
                         f"{_cell('{:.0f}', p.get('p99')):>9} {_cell('{:.0f}', p.get('max')):>9}")
    if "dropped_frames" in summary:
        by_reason = {k: v for k, v in sorted((summary["dropped_frames"] or {}).items()) if v}
        detail = " (" + ", ".join(f"{k} {v}" for k, v in by_reason.items()) + ")" \
            if by_reason else ""
        lines.append(f"{'dropped frames':<30} {sum(by_reason.values()):>12}{detail}")
    for key in ("late_arrivals", "late_commands", "frames"):
        if key in summary:
            lines.append(f"{key.replace('_', ' '):<30} {_cell('{}', summary[key]):>12}")
    if summary.get("viewer_start"):
        lines.append(f"{'viewer':<30} {summary['viewer_start']}")
    fsw_sched = summary.get("fsw_scheduling")
    if fsw_sched and fsw_sched != summary.get("scheduling"):
        lines.append(f"{'fsw scheduling':<30} {fsw_sched}")
    for note in summary.get("door") or ():
        lines.append(f"door open: {note}")
    if summary.get("second_writer"):
        ev = ", ".join(f"{k.replace('_', ' ')} {v}" for k, v in summary["second_writer"].items())
        lines.append(f"{'second writer':<30} {sum(summary['second_writer'].values()):>12} ({ev})")
    if summary.get("after_run_messages"):
        lines.append(f"{'messages after the run':<30} {summary['after_run_messages']:>12} "
                     "(a peer that joined as the flight software left; not evidence)")
    if "fault" in summary:
        f = summary["fault"]
        lines.append(f"FAULT at {f['t_s']:.2f} s (frame {f['frame']}): {f['reason']}; "
                     f"policy {f['policy']}")
    if "t_overload_s" in summary:
        lines.append(f"OVERLOAD at {summary['t_overload_s']:.2f} s: q-alpha passed the "
                     f"structure's design limit, {QALPHA_DESIGN_LIMIT_DEG_PSF:,.0f} deg psf")
    if "t_impact_s" in summary:
        lines.append(f"GROUND IMPACT at {summary['t_impact_s']:.2f} s, "
                     f"{summary.get('downrange_impact_ft', math.nan):,.0f} ft downrange")
    elif summary.get("interrupted") or "t_reached_s" in summary:
        lines.append(f"{'INTERRUPTED' if summary.get('interrupted') else 'ENDED'} at "
                     f"{summary.get('t_reached_s', 0.0):.2f} s")
    if "outcome" in summary:
        outcome = summary["outcome"]
        why = ""
        if outcome == "late":
            why = (f" ({summary.get('late_commands')} late commands, more than "
                   f"run.max_late_commands)")
        lines.append(f"{'outcome':<30} {outcome.upper() if outcome != 'ok' else 'ok':>12}"
                     f"{why}  (exit {exit_status(outcome)})")
    return "\n".join(lines)
