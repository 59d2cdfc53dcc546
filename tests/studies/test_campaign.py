"""Issue 7: the thesis campaign (every case of the thesis's Chapter 7, ours beside the thesis's; docs/REFERENCE.md).

The whole campaign (~70 batch flights) runs once per session on the embedded two-worker
loopback cluster (about 15-20 s); every test reads its tables.
"""
import math

import pytest

from rt_sim.studies import campaign
from rt_sim.studies.campaign_report import write_campaign
from rt_sim.studies.distributed import Engine
from rt_sim.studies.thesis_tables import all_tables

# the main table's rows (thesis Tables 7-9 to 7-13; its 62 / 118 deg wind rows split per wind)
THESIS_ROWS = [
    "90 deg launch, nominal, no wind", "thrust 90 %", "thrust 110 %", "gradient 5 %",
    "gradient 10 %", "launch 62 deg", "launch 118 deg", "90 deg, tail wind",
    "90 deg, head wind", "90 deg, cross wind", "62 deg, tail wind", "62 deg, head wind",
    "62 deg, cross wind", "118 deg, tail wind", "118 deg, head wind", "118 deg, cross wind",
    "FSW CA x 1.05", "FSW pressure x 1.05",
]
BOUND_TABLES = ("7-9", "7-10", "7-11", "7-12", "7-13")

# Every predictive row of these tables must hold the 20 psf bound: no row is excused
# (with the thesis's estimator, tables 8-wind and 8-drag, the CA x 1.05 row misses, -21.7
# [-21.4], and the tail and head winds, -28.3 [-14.5] and +23.7 [-3.7]; the defaults,
# wind-aware and adaptive drag, bring them within it). A row that starts to miss fails.


@pytest.fixture(scope="session")
def thesis():
    with Engine(None, n_workers=2, progress=False) as engine:
        result = campaign.run_thesis(engine)
    return result


@pytest.fixture(scope="session")
def tables(thesis):
    return {t.id: t for t in thesis.tables}


def _bound_rows():
    out = []
    for tab in all_tables():
        if tab.id not in BOUND_TABLES:
            continue
        for i, row in enumerate(tab.rows):
            if row.cases[""].steering != "predictive":
                continue
            out.append(pytest.param(tab.id, i, id=f"{tab.id}:{'/'.join(row.cond)}"))
    return out


def _log_rows():
    out = []
    for tab in all_tables():
        for i, row in enumerate(tab.rows):
            if campaign.log_miss_expected(tab.id, row):
                out.append(pytest.param(tab.id, i, id=f"{tab.id}:{'/'.join(row.cond)}"))
    return out


def test_rows_exist_for_every_spec_case(tables):
    main = tables["main"]
    assert [r.cond[0] for r in main.rows] == THESIS_ROWS
    for row in main.rows:
        for m in main.metrics:
            if m.case in row.cases:
                val = row.ours[m.id]
                v = val[0] if isinstance(val, tuple) else val
                assert math.isfinite(v), (row.cond, m.id)
            assert (row.thesis[m.id] is None) == (m.case not in row.cases)
    # every row of the thesis's tables was flown, in its order, and has each of our numbers
    thesis_rows = {t.id: [r.cond for r in t.rows] for t in all_tables()}
    assert set(tables) == set(thesis_rows)
    for tid, conds in thesis_rows.items():
        assert [r.cond for r in tables[tid].rows] == conds, tid
        for row in tables[tid].rows:
            for m in tables[tid].metrics:
                if getattr(m, "case", "") in row.cases:      # a metric of a case it flies
                    assert row.ours.get(m.id) is not None, (tid, row.cond, m.id)


def test_the_factorial_tables_are_whole_grids(tables):
    """Tables 7-9 to 7-12 cross their columns (steering law x thrust, gradient, launch angle,
    wind): each holds every combination once, so the row count is the product of the
    columns' values, not a number copied from the code."""
    for tid in ("7-9", "7-10", "7-11", "7-12"):
        conds = [r.cond for r in tables[tid].rows]
        columns = [sorted({c[j] for c in conds}) for j in range(len(conds[0]))]
        assert len(set(conds)) == len(conds) == math.prod(len(c) for c in columns), tid
    assert {c[0] for c in (r.cond for r in tables["7-12"].rows)} == {"predictive", "logarithmic"}
    assert len(tables["7-12"].rows) == 2 * 3 * 4     # 2 laws x 62/90/118 deg x none/tail/head/cross


@pytest.mark.parametrize("tid,i", _bound_rows())
def test_predictive_q_err_within_20_psf(tables, tid, i):
    row = tables[tid].rows[i]
    assert abs(row.ours["q_err"]) <= campaign.PREDICTIVE_Q_ERR_BOUND_PSF, row.ours["q_err"]


@pytest.mark.parametrize("tid,i", _log_rows())
def test_logarithmic_misses_by_80_psf_where_the_thesis_does(tables, tid, i):
    row = tables[tid].rows[i]
    assert abs(row.ours["q_err"]) > campaign.LOG_MISS_PSF, (row.ours["q_err"],
                                                           row.thesis["q_err"])


def test_max_qalpha_under_the_design_limit_in_the_main_table(tables):
    for row in tables["main"].rows:
        for m in tables["main"].metrics:
            if m.tkey and m.case in row.cases:
                assert row.ours[m.id][0] < 12_000.0, (row.cond, m.case)


def test_estimator_errors_are_of_the_thesis_size(tables):
    """Table 4-2: the thesis's worst over its 11 runs is 0.73 % (thrust), 0.23 % (mass)."""
    rows = tables["4-2"].rows
    worst_f = max(abs(r.ours["thrust_max_err"][0]) for r in rows)
    worst_m = max(abs(r.ours["mass_max_err"][0]) for r in rows)
    assert worst_f <= 2.0 * 0.73
    assert worst_m <= 2.0 * 0.23
    nominal = rows[0].ours
    assert abs(nominal["thrust_max_err"][0]) <= 0.73 and abs(nominal["mass_max_err"][0]) <= 0.23


def test_integrator_ordering(tables):
    """Tables 7-1 / 7-2: RK4 beats modified Euler beats Euler from 0.5 s steps on."""
    for tid in ("7-1", "7-2"):
        for row in tables[tid].rows[1:]:
            o = row.ours
            assert abs(o["rk4"]) < abs(o["modified_euler"]) < abs(o["euler"]), (tid, row.cond)
        assert tables[tid].rows[0].ours["rk4"] == 0.0


def test_outputs_markdown_csv_readme_and_plots(thesis, tmp_path):
    paths = write_campaign(thesis, tmp_path)
    names = {p.name for p in paths}
    for tab in thesis.tables:
        assert f"{tab.slug}.md" in names and f"{tab.slug}.csv" in names
        csv_text = (tmp_path / f"{tab.slug}.csv").read_text()
        assert len(csv_text.strip().splitlines()) == len(tab.rows) + 1
    readme = (tmp_path / "README_table.md").read_text()
    for case in THESIS_ROWS:
        assert f"| {case} |" in readme
    assert "[-272.09]" in readme                     # thesis values in brackets
    for png in ("pred_vs_log.png", "estimator_errors.png", "nsteer.png"):
        assert (tmp_path / png).stat().st_size > 10_000


def test_row_commands_fly_the_row_scenario(tables):
    """The command written beside each row resolves to the scenario the row was flown with."""
    import shlex

    from rt_sim.cli.main import _scenario_from_args, build_parser
    ap = build_parser()
    for tid in ("7-3", "7-12", "7-13", "8-wind"):
        for row in tables[tid].rows:
            case = row.cases[""]
            args = ap.parse_args(shlex.split(row.commands[""])[1:])
            assert _scenario_from_args(args).values == case.scenario_obj().values


def test_shared_rows_are_one_flight(thesis):
    """Rows that are the same flight share it, so they agree exactly."""
    by_key, case_key = campaign.distinct_flights(thesis.tables)
    assert len(thesis.flights) == len(by_key) < len(case_key)
    tabs = {t.id: t for t in thesis.tables}
    assert tabs["7-12"].rows[0].ours == tabs["7-13"].rows[0].ours     # nominal, predictive


def test_adaptive_drag_beats_the_reproduced_drag_model_miss(tables):
    """Table 7-13's CA x 1.05 row: with Sec. 4's drag and mass flow (table 8-drag) our flight
    software misses as the thesis's did (-21.36 psf); the defaults (adaptive drag model,
    midpoint mass flow) hold it well inside the bound."""
    def q_err(tid):
        row = next(r for r in tables[tid].rows if r.cond[0] == "FSW CA x 1.05")
        return row.ours["q_err" if tid == "8-drag" else "pred_q_err"]
    assert q_err("8-drag") < -campaign.PREDICTIVE_Q_ERR_BOUND_PSF
    assert abs(q_err("main")) < 0.5 * campaign.PREDICTIVE_Q_ERR_BOUND_PSF


def test_the_cli_prints_a_verdict_not_every_table(thesis, tmp_path, monkeypatch, capsys):
    """``rtsim campaign thesis``: the rows flown, each check and the verdict, and where the
    tables went (``--tables`` prints them too); a missed check exits 1."""
    from rt_sim.cli.main import main
    monkeypatch.setattr(campaign, "run_thesis", lambda engine: thesis)
    argv = ["campaign", "thesis", "--out", str(tmp_path), "--scheduler", "inprocess",
            "--no-progress"]
    checks = campaign.acceptance(thesis)
    status = main(argv)
    out = capsys.readouterr().out
    rows = sum(len(t.rows) for t in thesis.tables)
    assert f"{len(thesis.tables)} tables, {rows} rows" in out
    assert f"verdict: {sum(ok for _n, ok, _d in checks)} of {len(checks)} checks pass" in out
    assert status == (0 if all(ok for _n, ok, _d in checks) else 1)
    md = [line for line in out.splitlines() if line.startswith("|")]
    assert not md and len(out.splitlines()) <= len(checks) + 4              # no Markdown
    assert main(argv + ["--tables"]) == status
    md = [line for line in capsys.readouterr().out.splitlines() if line.startswith("|")]
    assert len(md) > rows                       # every row, with the header lines
    monkeypatch.setattr(campaign, "acceptance", lambda result: [("a check", False, "missed")])
    assert main(argv) == 1 and "MISS: a check (missed)" in capsys.readouterr().out


def test_every_flight_table_says_which_flight_software_options_flew_it(tables):
    """Table 4-2 is flown with the thesis's estimator, and says so; the main table with the
    defaults."""
    from rt_sim.studies.campaign_report import table_markdown
    from rt_sim.studies.thesis_tables import THESIS_ESTIMATOR
    md = table_markdown(tables["4-2"])
    for key, value in THESIS_ESTIMATOR.items():
        assert f"{key}={value}" in md.split("|")[0], md[:400]
    assert "default flight-software options" in table_markdown(tables["main"]).split("|")[0]
