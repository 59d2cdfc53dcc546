"""The thesis campaign: every case of the thesis's Chapter 7 (docs/REFERENCE.md), our numbers beside the thesis's.

``rtsim campaign thesis`` flies, in batch mode on the distributed engine, the cases of

* Tables 7-9 to 7-13 (predictive vs logarithmic: off-nominal thrust, thrust gradients, launch
  angles, winds, CA and pressure functionalization errors) and the main table that sums them up,
* Table 5-1 (exponential vs logarithmic), Table 4-2 (thrust-mass estimator, 11 runs),
* Tables 7-3, 7-5, 7-6 and 7-8 (Nsteer, COUNTdelay, update option, altitude compensation) on
  the flight conditions the thesis names for each,

computes Tables 7-1 and 7-2 (predictor integrators from the zero-alpha reference at 12 and
32 s; no flight), and writes for each table a Markdown and a CSV file (ours beside the
thesis's, and the command that re-flies each row), ``README_table.md`` (the main table, ready
for the README) and PNG plots.

Each distinct flight is flown once (rows of different tables that are the same scenario share
it). Every flight is deterministic (sensor noise off, as in the thesis), so the campaign's
numbers do not depend on which worker flies which case.

This module flies the tables and checks the result against the issue's acceptance bounds; the
tables themselves (and the thesis's numbers) are rt_sim.studies.thesis_tables, the Markdown,
CSV and README files rt_sim.studies.campaign_report, the plots rt_sim.studies.campaign_plots.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from flight_sw import vehicle_model as vm
from flight_sw.core import reference_for
from flight_sw.predictor import INTEGRATORS as PREDICTOR_METHODS
from flight_sw.predictor import predict_burnout, scaled_table
from flight_sw.wind_dol import NO_WIND
from rt_sim.plant.vehicle import QALPHA_DESIGN_LIMIT_DEG_PSF
from rt_sim.record.derived import estimate_errors
from rt_sim.run.flight import fly_batch
from rt_sim.scenario import load_scenario
from rt_sim.studies.distributed import timed_map
from rt_sim.studies.thesis_tables import (EST_T_CHECK_S, EST_T_START_S, INTEGRATORS, Case,
                                          Table, all_tables)

HISTORY_T_START_S = 5.0
PREDICTIVE_Q_ERR_BOUND_PSF = 20.0
LOG_MISS_PSF = 80.0
# where the logarithmic law must miss as the thesis's does. The thesis's misses in Tables
# 7-11/7-12 are all at 118 deg, and they belong to the kick targeted for a vertical launch:
# they are checked in that kick's reproduction, 8-kick (the default kick, targeted for the
# launch flown, brings them down to 37-78 psf).
LOG_MISS_TABLES = ("7-9", "7-10", "8-kick")
QALPHA_LIMIT_DEG_PSF = QALPHA_DESIGN_LIMIT_DEG_PSF


# --------------------------------------------------------------------------- one flight
def estimator_errors(rec) -> dict:
    """Table 4-2 numbers and the error histories, compared at the estimator's update
    instants by the summary's metric (rt_sim/record/derived.py ``estimate_errors``; thrust:
    the cycle's mean, vs truth half a cycle earlier; mass: its end value)."""
    t = rec.fsw_t_s
    f_est = rec.fsw.get("thrust_est_lbf")
    m_est = rec.fsw.get("mass_est_slug")
    out: dict[str, Any] = {}
    if f_est is None or m_est is None or t.size == 0:
        return out
    tw, ef, em = estimate_errors(t, f_est, m_est, rec.truth_t_s, rec.truth,
                                 float(rec.model.thrust_tab[-2, 0]), HISTORY_T_START_S)
    win = tw > EST_T_START_S
    if win.any():
        i = int(np.argmax(np.abs(ef[win])))
        j = int(np.argmax(np.abs(em[win])))
        out["thrust_est_max_err_t_s"] = float(tw[win][i])
        out["mass_est_max_err_t_s"] = float(tw[win][j])
        out["thrust_est_max_err_pct_check"] = float(ef[win][i])
        out["mass_est_max_err_pct_check"] = float(em[win][j])
    k = np.nonzero(np.abs(tw - EST_T_CHECK_S) < 1e-6)[0]
    out["thrust_est_err_39_pct"] = float(ef[k[0]]) if k.size else math.nan
    out["mass_est_err_39_pct"] = float(em[k[0]]) if k.size else math.nan
    out["history"] = {"t_s": tw.tolist(), "thrust_err_pct": ef.tolist(),
                      "mass_err_pct": em.tolist()}
    return out


def fly_case(scenario: str, overrides: dict) -> dict:
    """One campaign flight (runs on a worker): summary without timings, estimator numbers
    and error histories."""
    rec = fly_batch(load_scenario(scenario, overrides))
    out = {k: v for k, v in rec.summary.items() if k not in ("wall_s", "realtime_factor")}
    out.update(estimator_errors(rec))
    out["wall_s"] = rec.summary.wall_s
    return out


def integrator_errors(t0_s: float) -> dict[float, dict[str, float]]:
    """Tables 7-1 / 7-2: predicted burnout q from the zero-alpha reference at ``t0_s``,
    minus the RK4 0.1 s prediction, per step and integrator."""
    ref = reference_for(1200.0)
    i = int(np.argmin(np.abs(ref.times_s - t0_s)))
    tab_nom = vm.NOMINAL_THRUST_TABLE
    # nominal mass at t0 on the constant-thrust segment (Eq. A.5)
    m = tab_nom[1, 2] - tab_nom[1, 1] * (ref.times_s[i] - tab_nom[1, 0]) / (vm.ISP_S * vm.G_FPS2)
    v, g, h = float(ref.vel_fps[i]), float(ref.gamma_rad[i]), float(ref.alt_ft[i])
    tab = scaled_table(tab_nom, m, 1.0, 0.0, vm.ISP_S)
    q_ref = predict_burnout(v, g, h, m, tab, 0.1, PREDICTOR_METHODS["rk4"], 1.0, 1.0,
                            NO_WIND, vm.ISP_S)[3]
    out = {}
    for step in (0.1, 0.5, 1.0, 2.0):
        out[step] = {name: float(predict_burnout(v, g, h, m, tab, step, PREDICTOR_METHODS[name],
                                                 1.0, 1.0, NO_WIND, vm.ISP_S)[3] - q_ref)
                     for name, _ in INTEGRATORS}
    return out


# --------------------------------------------------------------------------- the campaign
@dataclass
class CampaignResult:
    tables: list
    flights: dict                 # flight key -> result dict
    case_results: dict            # Case -> result dict
    wall_s: float
    engine: str


def distinct_flights(tables: list[Table]) -> tuple[dict, dict]:
    """{flight key: Case} (one per distinct flight) and {Case: flight key}."""
    by_key: dict[tuple, Case] = {}
    case_key: dict[Case, tuple] = {}
    for tab in tables:
        for row in tab.rows:
            for case in row.cases.values():
                if case in case_key:
                    continue
                key = case.flight_key()
                case_key[case] = key
                by_key.setdefault(key, case)
    return by_key, case_key


def _fill_integrator_table(tab: Table) -> None:
    errs = integrator_errors(12.0 if tab.id == "7-1" else 32.0)
    for row in tab.rows:
        row.ours = dict(errs[float(row.cond[0])])


def _fill_flight_table(tab: Table, case_results: dict) -> None:
    for row in tab.rows:
        for m in tab.metrics:
            case = row.cases.get(m.case)
            if case is None:
                row.ours[m.id] = None
                continue
            res = case_results[case]
            val = res.get(m.key, math.nan)
            row.ours[m.id] = (val, res.get(m.tkey, math.nan)) if m.tkey else val
        row.commands = {name: c.command() for name, c in row.cases.items()}


def run_thesis(engine=None, tables: list[Table] | None = None) -> CampaignResult:
    """Fly every distinct flight of ``tables`` (default: all) on ``engine`` (a started
    rt_sim.studies.distributed Engine; None: in this process) and fill in the tables."""
    tables = tables if tables is not None else all_tables()
    by_key, case_key = distinct_flights(tables)
    keys = list(by_key)
    args = [(by_key[k].scenario, by_key[k].overrides()) for k in keys]
    results, wall, description = timed_map(engine, fly_case, args, "thesis campaign")
    flights = dict(zip(keys, results))
    case_results = {c: flights[k] for c, k in case_key.items()}
    for tab in tables:
        if tab.kind == "integrator":
            _fill_integrator_table(tab)
        else:
            _fill_flight_table(tab, case_results)
    return CampaignResult(tables, flights, case_results, wall, description)


# --------------------------------------------------------------------------- acceptance
def _rows_of(tabs: dict, tids: tuple, steering: str):
    """(table id, row) of the rows of ``tids`` flown with ``steering``."""
    for tid in tids:
        for row in tabs[tid].rows:
            if row.cases[""].steering == steering:
                yield tid, row


def _predictive_misses(tabs: dict) -> list[str]:
    return [f"Table {tid} {' / '.join(row.cond)}: {row.ours['q_err']:+.2f}"
            for tid, row in _rows_of(tabs, ("7-9", "7-10", "7-11", "7-12", "7-13"), "predictive")
            if not abs(row.ours["q_err"]) <= PREDICTIVE_Q_ERR_BOUND_PSF]


def log_miss_expected(tid: str, row) -> bool:
    """Must the logarithmic law miss in this row as the thesis's does (> LOG_MISS_PSF)?"""
    return (tid in LOG_MISS_TABLES and row.cases[""].steering == "logarithmic"
            and abs(row.thesis["q_err"]) > LOG_MISS_PSF)


def _logarithmic_misses(tabs: dict) -> list[str]:
    return [f"Table {tid} {' / '.join(row.cond)}: {row.ours['q_err']:+.2f} "
            f"(thesis {row.thesis['q_err']:+.2f})"
            for tid, tab in tabs.items() for row in tab.rows
            if log_miss_expected(tid, row) and not abs(row.ours["q_err"]) > LOG_MISS_PSF]


def acceptance(result: CampaignResult) -> list[tuple[str, bool, str]]:
    """The issue's acceptance checks on the campaign's numbers: (check, ok, detail)."""
    tabs = {t.id: t for t in result.tables}
    pred, log = _predictive_misses(tabs), _logarithmic_misses(tabs)
    main = tabs["main"]
    worst = max((row.ours[m.id][0], row.cond[0], m.case) for row in main.rows
                for m in main.metrics if m.tkey and row.ours.get(m.id))
    return [(f"predictive |Q_err| <= {PREDICTIVE_Q_ERR_BOUND_PSF:g} psf in Tables 7-9..7-13",
             not pred, "; ".join(pred) or "all rows"),
            (f"logarithmic |Q_err| > {LOG_MISS_PSF:g} psf where the thesis's is", not log,
             "; ".join(log) or "all rows"),
            (f"max q-alpha under {QALPHA_LIMIT_DEG_PSF:,.0f} deg psf in every main-table flight",
             worst[0] < QALPHA_LIMIT_DEG_PSF, f"largest {worst[0]:,.0f}: {worst[1]}, {worst[2]}"),
            _nozzle_limit_check(tabs["beyond"])]


def _nozzle_limit_check(beyond) -> tuple[str, bool, str]:
    """Issue 14: no frame at a nozzle limit after 12 s, in the flights off the thesis's matrix
    where the thesis's phase changes set off limit cycles (the sawtooth, the sweep's worst
    corners)."""
    hits = [f"{' / '.join(row.cond)}: {row.ours['nozzle_limit']:,.0f}" for row in beyond.rows
            if row.ours.get("nozzle_limit")]
    return ("no frame at a nozzle limit after 12 s in table beyond's flights", not hits,
            "; ".join(hits) or f"all {len(beyond.rows)} rows")
