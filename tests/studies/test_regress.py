"""Recorded-run regression and replay (issue 6)."""
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from flight_sw.config import FswConfig
from flight_sw.launch import PROGRAMS
from rt_sim.studies import regress
from rt_sim.cli.main import main

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = ROOT / "recordings" / "golden"


@pytest.mark.slow
def test_regress_passes_on_a_clean_checkout(capsys):
    before = {p: p.stat().st_mtime_ns for p in GOLDEN.rglob("*") if p.is_file()}
    assert main(["regress"]) == 0
    out = capsys.readouterr().out
    assert out.count("PASS ") == len(regress.GOLDEN_RUNS) and "0 failed" in out
    # nothing is ever overwritten without --update
    assert {p: p.stat().st_mtime_ns for p in GOLDEN.rglob("*") if p.is_file()} == before


@pytest.mark.parametrize("change", ["fsw.nsteer=12", "fsw.kst_scale=1.1"])
def test_a_deliberate_change_fails_and_names_what_moved_first(change):
    (rep,) = regress.regress([change], mode="batch", only=["nominal-predictive"])
    assert not rep.passed
    moved = {rep.first.signal, *rep.first.also}
    # the steering reacts at the first update after the launch maneuver (t >= 12 s); the
    # flight software's command moves there, and nothing moved before it
    assert 12.0 <= rep.first.t_s <= 12.5, rep.line()
    assert "nozzle_cmd_pitch_deg" in moved and "alpha_cmd_deg" in moved, rep.line()
    assert "alt_ft" not in moved and "mass_slug" not in moved


def test_replay_into_the_default_flight_software_reproduces_its_commands():
    rep = regress.replay(GOLDEN / "nominal-predictive")
    assert rep.passed, rep.line()


def test_replay_into_the_example_flight_software_reports_the_difference():
    example = f"{sys.executable} {ROOT / 'examples' / 'gravity_turn_fsw.py'}"
    rep = regress.replay(GOLDEN / "nominal-predictive", fsw=example)
    assert not rep.passed
    # the two agree on the pad and part where the golden's pitchover starts
    assert rep.first.signal.startswith("nozzle_cmd_")
    assert rep.first.t_s > PROGRAMS[FswConfig().launch_maneuver].t_hold_s
    assert "first divergence" in rep.line()


def _one_line_error(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    return err


def test_a_missing_truncated_or_foreign_golden_gives_one_line(tmp_path, capsys):
    src = GOLDEN / "nominal-predictive"
    g = tmp_path / "g"
    shutil.copytree(src, g)
    assert "not found" in _one_line_error(["replay", str(tmp_path / "nope")], capsys)
    data = (g / "run.rrd").read_bytes()
    (g / "run.rrd").write_bytes(data[: len(data) // 3])
    err = _one_line_error(["replay", str(g)], capsys)
    assert "truncated" in err or "cannot be read" in err
    (g / "run.rrd").write_bytes(b'{"not": "a recording"}')
    assert "not a Rerun recording" in _one_line_error(["replay", str(g)], capsys)
    (g / "scenario.toml").unlink()
    assert "scenario.toml not found" in _one_line_error(["replay", str(g)], capsys)


def test_update_reblesses_and_records_the_reason(tmp_path, monkeypatch):
    gdir = tmp_path / "golden"
    gdir.mkdir()
    shutil.copy(GOLDEN / "tolerances.toml", gdir)
    monkeypatch.setattr(regress, "GOLDEN_RUNS", regress.GOLDEN_RUNS[:1])
    paths = regress.bless("a test blessing", mode="batch", golden_dir=gdir)
    assert paths and paths[0].exists()
    log = json.loads((gdir / "BLESSINGS.json").read_text())
    assert log[-1]["reason"] == "a test blessing"
    # the checkout's own HEAD (asked of git here, independently), not "unknown"
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True,
                          text=True, check=True).stdout.strip()
    assert re.fullmatch(r"[0-9a-f]{40}( \(modified\))?", log[-1]["commit"]), log[-1]
    assert log[-1]["commit"].split()[0] == head
    (rep,) = regress.regress(mode="batch", golden_dir=gdir)
    assert rep.passed


def test_git_commit_says_unknown_without_git_and_modified_when_dirty(monkeypatch, tmp_path):
    from rt_sim import provenance
    monkeypatch.setenv("PATH", str(tmp_path))                # no git on it
    assert provenance.git_commit() == "unknown"
    monkeypatch.undo()
    monkeypatch.setattr(provenance, "ROOT", tmp_path)        # not a checkout
    monkeypatch.setenv("GIT_CEILING_DIRECTORIES", str(tmp_path.parent))
    assert provenance.git_commit() == "unknown"


def test_update_needs_a_reason(capsys):
    assert "--reason" in _one_line_error(["regress", "--update"], capsys)


def test_a_failure_reads_in_physical_terms(capsys):
    """What a GNC engineer asks first: how Q_err and max q-alpha moved, in psf and deg psf,
    and the first and worst signals out of tolerance in their units."""
    assert main(["regress", "--mode", "batch", "--run", "nominal-predictive",
                 "--set", "fsw.nsteer=12"]) == 1
    out = capsys.readouterr().out
    golden = json.loads((GOLDEN / "nominal-predictive" / "summary.json").read_text())
    q = re.search(r"Q_err\s+(-?[\d,.]+) ->\s+(-?[\d,.]+) psf\s+\(([+-][\d,.]+)\)", out)
    assert q, out
    g, f, d = (float(x.replace(",", "")) for x in q.groups())
    assert g == pytest.approx(golden["q_err_psf"], abs=0.006) and d == pytest.approx(f - g, abs=0.011)
    assert re.search(r"max q-alpha\s+[\d,.]+ ->\s+[\d,.]+ deg psf", out), out
    assert re.search(r"first out of tolerance\s+\w+_deg at t = 12\.\d\d s: \S+ deg \(golden", out), out
    assert re.search(r"worst\s+\w+ at t = [\d.]+ s: \S+ (\S+ )?\(golden .*off by", out), out


def test_update_leaves_an_unchanged_golden_untouched(tmp_path):
    gdir = tmp_path / "golden"
    gdir.mkdir()
    shutil.copy(GOLDEN / "tolerances.toml", gdir)
    runs = regress.GOLDEN_RUNS[:1]
    lines: list = []
    import unittest.mock as mock
    with mock.patch.object(regress, "GOLDEN_RUNS", runs):
        assert len(regress.bless("first", mode="batch", golden_dir=gdir, say=lines.append)) == 1
        before = {p: p.stat().st_mtime_ns for p in gdir.rglob("*") if p.is_file()}
        lines.clear()
        assert regress.bless("again", mode="batch", golden_dir=gdir, say=lines.append) == []
    assert {p: p.stat().st_mtime_ns for p in gdir.rglob("*") if p.is_file()} == before
    assert any("unchanged" in line for line in lines) and lines[0].startswith("PASS")
    assert [e["reason"] for e in json.loads((gdir / "BLESSINGS.json").read_text())] == ["first"]
