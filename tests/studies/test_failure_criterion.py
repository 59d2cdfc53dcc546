"""Issue 31 item 7: the failure criterion is the dispersion set's (its ``[failure]`` table),
used by the Monte Carlo's failure test, stats.md, stats.json, the requirement and the worst
runs; a file without the table is judged at 20 psf / 12,000 deg psf and says so."""
import csv
import io
import json
import tomllib
from pathlib import Path

import pytest

from flight_sw.options import OptionError
from rt_sim.studies import montecarlo as mc
from rt_sim.studies import montecarlo_records as mc_records
from rt_sim.studies import montecarlo_report as mc_report
from rt_sim.studies.dispersions import (DEFAULT_FAILURE, FailureCriterion,
                                        default_dispersions_path, load_dispersions,
                                        parse_dispersions)

THESIS = Path(default_dispersions_path()).with_name("dispersions_thesis.toml")
ONE_KEY = """
[launch.angle_deg]
dist = "uniform"
min = 85.0
max = 95.0
"""


def test_each_shipped_set_carries_its_own_criterion():
    program = load_dispersions()
    assert program.failure == FailureCriterion(25.0, 12_000.0, from_file=True)
    thesis = load_dispersions(THESIS)
    assert thesis.failure == FailureCriterion(20.0, 12_000.0, from_file=True)
    # the table is not a dispersion
    assert not any(k.startswith("failure") for k in program.keys() + thesis.keys())
    bare = parse_dispersions(tomllib.loads(ONE_KEY))
    assert bare.failure == DEFAULT_FAILURE and not bare.failure.from_file
    assert (DEFAULT_FAILURE.q_err_psf, DEFAULT_FAILURE.max_qalpha_deg_psf) == (20.0, 12_000.0)
    assert "no [failure] table" in bare.failure.origin()


@pytest.mark.parametrize("table,msg", [
    ("q_err_psf = 25.0", "failure.max_qalpha_deg_psf: missing"),
    ("max_qalpha_deg_psf = 12000.0", "failure.q_err_psf: missing"),
    ("q_err_psf = 25.0\nmax_qalpha_deg_psf = 12000.0\nq_err = 3.0", "failure.q_err: unknown key"),
    ("q_err_psf = '25'\nmax_qalpha_deg_psf = 12000.0", "failure.q_err_psf: must be a finite"),
    ("q_err_psf = 25.0\nmax_qalpha_deg_psf = -1.0", "failure.max_qalpha_deg_psf: must be"),
    ("q_err_psf = true\nmax_qalpha_deg_psf = 12000.0", "failure.q_err_psf: must be"),
    ("q_err_psf = nan\nmax_qalpha_deg_psf = 12000.0", "failure.q_err_psf: must be"),
])
def test_a_bad_failure_table_is_refused_with_one_line_naming_the_key(table, msg):
    with pytest.raises(OptionError) as exc:
        parse_dispersions(tomllib.loads("[failure]\n" + table + "\n" + ONE_KEY))
    assert msg in str(exc.value) and "\n" not in str(exc.value)
    with pytest.raises(OptionError, match="^failure: expected a table"):
        parse_dispersions({"failure": 25.0})


def test_the_failure_test_takes_the_criterion():
    at25 = FailureCriterion(25.0, 12_000.0, from_file=True)
    rec = mc_records.RunRecord(0, 0, summary={"q_err_psf": -22.0, "max_qalpha_deg_psf": 11_000.0})
    assert mc.failure_reason(rec) == "|Q_err| > 20 psf"               # the default
    assert mc.failure_reason(rec, at25) == ""
    rec.summary["max_qalpha_deg_psf"] = 12_100.0
    assert mc.failure_reason(rec, at25) == "max q-alpha > 12,000 deg psf"
    assert mc.failure_reason(rec, FailureCriterion(25.0, 13_000.0)) == ""
    assert mc.failure_reason(mc_records.RunRecord(0, 0, summary={}), at25) == \
        "no burnout: the flight ended first (run.stop_s), so no Q_err"  # nothing to judge


def _campaign(tmp_path, name: str, failure: str):
    path = tmp_path / f"{name}.toml"
    path.write_text(failure + ONE_KEY)
    res = mc.run_campaign(3, 4, dset=load_dispersions(path))
    return res, mc_report.write_outputs(res, tmp_path / path.stem)


def test_the_campaign_judges_and_states_its_files_criterion(tmp_path):
    """The same three runs, judged by a file's criterion every run misses and by the default,
    which none misses: the failures, stats.md, stats.json, the requirement and the worst list
    follow the criterion."""
    tight, tight_paths = _campaign(tmp_path, "tight",
                                   "[failure]\nq_err_psf = 0.001\nmax_qalpha_deg_psf = 1.0\n")
    loose, loose_paths = _campaign(tmp_path, "loose", "")
    assert [r.summary for r in tight.records] == [r.summary for r in loose.records]
    assert all(r.failure == "|Q_err| > 0.001 psf; max q-alpha > 1 deg psf"
               for r in tight.records)
    assert tight.stats["failures"] == 3 and loose.stats["failures"] == 0
    data = json.loads(tight_paths["json"].read_text())
    assert data["failure_definition"]["abs_q_err_psf_gt"] == 0.001
    assert data["failure_definition"]["max_qalpha_deg_psf_gt"] == 1.0
    assert data["failure_definition"]["from"] == "file"
    assert data["requirement"]["failure"] == "|Q_err| > 0.001 psf or max q-alpha > 1 deg psf"
    assert data["requirement"]["failures"] == 3
    assert all(w["why"].startswith("failure: |Q_err| > 0.001 psf") for w in data["worst"])
    md = tight_paths["stats"].read_text()
    assert ("Failure criterion: |Q_err| > 0.001 psf or max q-alpha > 1 deg psf, a flight "
            "into the ground, or an exception (the file's [failure] table)") in md
    assert "a failure being |Q_err| > 0.001 psf or max q-alpha > 1 deg psf" in md
    plain = json.loads(loose_paths["json"].read_text())
    assert plain["failure_definition"]["abs_q_err_psf_gt"] == 20.0
    assert plain["failure_definition"]["max_qalpha_deg_psf_gt"] == 12_000.0
    assert plain["failure_definition"]["from"] == "default"
    assert "(the default: the file has no [failure] table)" in loose_paths["stats"].read_text()
    # runs.csv keeps both numbers the criterion judges, for every run
    rows = list(csv.DictReader(io.StringIO(tight_paths["runs"].read_text())))
    assert len(rows) == 3
    for row, rec in zip(rows, tight.records):
        assert float(row["q_err_psf"]) == rec.summary["q_err_psf"]
        assert float(row["max_qalpha_deg_psf"]) == rec.summary["max_qalpha_deg_psf"]
        assert row["failure"] == rec.failure


def test_cli_refuses_a_bad_failure_table(tmp_path, capsys):
    from rt_sim.cli.main import main
    path = tmp_path / "d.toml"
    path.write_text("[failure]\nq_err_psf = 25.0\n" + ONE_KEY)
    out = tmp_path / "mc"
    assert main(["montecarlo", "--runs", "2", "--seed", "3", "--scheduler", "inprocess",
                 "--no-progress", "--dispersions", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"--dispersions {path}: failure.max_qalpha_deg_psf: missing" in err[0]
    assert not (out / "stats.json").exists()
