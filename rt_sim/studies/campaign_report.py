"""The thesis campaign's files: per table a Markdown and a CSV file (ours beside the thesis's,
and the command that re-flies each row), ``README_table.md`` (the main table as the README
shows it), ``campaign.md`` (all of it, the acceptance checks and the plots)."""
from __future__ import annotations

import csv
import io
import math
from pathlib import Path

from rt_sim.studies.campaign import CampaignResult, acceptance
from rt_sim.studies.campaign_plots import plot_all
from rt_sim.studies.thesis_tables import Metric, Row, Table, flown_with, split_value


def _cell(m: Metric, v) -> str:
    if v is None:
        return ""
    if isinstance(v, tuple):
        val, t = v
        if val is None or (isinstance(val, float) and math.isnan(val)):
            return ""
        return f"{m.fmt.format(val)} ({t:.2f})" if t is not None and not math.isnan(t) \
            else m.fmt.format(val)
    if isinstance(v, float) and math.isnan(v):
        return "n/a"
    return m.fmt.format(v)


def table_markdown(tab: Table, title: bool = True) -> str:
    heads = list(tab.cond_cols)
    for m in tab.metrics:
        heads += [f"{m.label} ours", "thesis"]
    lines = []
    if title:
        lines += [f"### {tab.title}" if tab.id in ("main", "8-wind", "beyond")
                  else f"### Table {tab.id}: {tab.title}", ""]
        if tab.kind == "flight":
            lines += [f"Flown with {flown_with(tab.rows)}.", ""]
    lines += ["| " + " | ".join(heads) + " |", "|" + "---|" * len(heads)]
    for row in tab.rows:
        cells = list(row.cond)
        for m in tab.metrics:
            cells += [_cell(m, row.ours.get(m.id)), _cell(m, row.thesis.get(m.id))]
        lines.append("| " + " | ".join(cells) + " |")
    if tab.notes:
        lines.append("")
        lines += [f"{n}" for n in tab.notes]
    return "\n".join(lines) + "\n"


def _csv_heads(tab: Table, case_names: list[str]) -> list[str]:
    heads = ["table", *[c.replace(" ", "_").replace("/", "_per_") for c in tab.cond_cols]]
    for m in tab.metrics:
        heads += [f"ours_{m.id}"] + ([f"ours_{m.id}_t_s"] if m.tkey else [])
        heads += [f"thesis_{m.id}"] + ([f"thesis_{m.id}_t_s"] if m.tkey else [])
    return heads + [f"command{'_' + n if n else ''}" for n in case_names]


def _csv_row(tab: Table, row: Row, case_names: list[str]) -> list:
    out: list = [tab.id, *row.cond]
    for m in tab.metrics:
        for src in (row.ours, row.thesis):
            val, t = split_value(src.get(m.id))
            out.append("" if val is None else repr(float(val)))
            if m.tkey:
                out.append("" if t is None else repr(float(t)))
    return out + [row.commands.get(n, "") for n in case_names]


def table_csv(tab: Table) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    case_names = sorted({n for r in tab.rows for n in r.cases})
    w.writerow(_csv_heads(tab, case_names))
    for row in tab.rows:
        w.writerow(_csv_row(tab, row, case_names))
    return buf.getvalue()


def readme_table(tab: Table) -> str:
    """The main table as README.md shows it: ours, the thesis's in brackets."""
    lines = ["Q_err = q at burnout - 1200 psf; max q-alpha in deg psf (time, s). Thesis values "
             "in brackets. Written by `rtsim campaign thesis`.", "",
             "| case | predictive max q-alpha | predictive Q_err | logarithmic max q-alpha | "
             "logarithmic Q_err |", "|---|---|---|---|---|"]
    for row in tab.rows:
        cells = [row.cond[0]]
        for m in tab.metrics:
            ours, th = _cell(m, row.ours.get(m.id)), _cell(m, row.thesis.get(m.id))
            cells.append(f"{ours} [{th}]" if th else ours)
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_campaign(result: CampaignResult, out_dir: str | Path) -> list[Path]:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    index = ["# Thesis campaign: ours beside the thesis's", "",
             f"{len(result.flights)} distinct batch flights on {result.engine}, "
             f"{result.wall_s:.1f} s.", ""]
    for tab in result.tables:
        md, cs = out / f"{tab.slug}.md", out / f"{tab.slug}.csv"
        md.write_text(table_markdown(tab))
        cs.write_text(table_csv(tab))
        paths += [md, cs]
        index += [table_markdown(tab), ""]
    readme = out / "README_table.md"
    readme.write_text(readme_table(next(t for t in result.tables if t.id == "main")))
    paths.append(readme)
    index += ["## Acceptance checks", ""]
    for name, ok, detail in acceptance(result):
        index.append(f"- {'PASS' if ok else 'MISS'}: {name} ({detail})")
    try:
        pngs = plot_all(result, out)
        paths += pngs
        index += [""] + [f"![{p.stem}]({p.name})" for p in pngs]
    except ImportError:                 # no matplotlib: the tables without their plots
        pass
    summary = out / "campaign.md"
    summary.write_text("\n".join(index) + "\n")
    paths.insert(0, summary)
    return paths
