"""The Python API (rt_sim/api.py) and the one wiring place (rt_sim/run/wiring.py): the command
line and a script fly one path; the example flies; importing rt_sim stays cheap."""
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import rt_sim
from rt_sim.api import fly_scenario
from rt_sim.run import wiring
from rt_sim.run.clock import NoClock, WallClock
from rt_sim.run.loop import Clock, Port, ReplaySource, Source, TruthSource
from rt_sim.run.options import MODES, FlyOptions
from rt_sim.run.ports import InProcessPort, LinkPort
from rt_sim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]
SHORT = {"run.stop_s": 2.0}


def test_the_example_flies_nominal_and_prints_the_thesis_numbers():
    out = subprocess.run([sys.executable, str(ROOT / "examples" / "fly_nominal.py")],
                         capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    q_err = float(re.search(r"Q_err\s+([-+0-9.]+) psf", out.stdout).group(1))
    qalpha = float(re.search(r"max q-alpha\s+([0-9.]+) deg psf", out.stdout).group(1))
    s = rt_sim.fly("nominal").summary
    assert q_err == pytest.approx(s.q_err_psf, abs=0.005)
    assert qalpha == pytest.approx(s.max_qalpha_deg_psf, abs=0.5)


def test_the_example_fails_a_failed_flight():
    out = subprocess.run([sys.executable, str(ROOT / "examples" / "fly_nominal.py"),
                          "--set", "launch.angle_deg=170"],
                         capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert out.returncode != 0 and "outcome      impact" in out.stdout, out.stdout


def test_fly_is_the_batch_flight_bit_for_bit_with_named_telemetry():
    from rt_sim.run.flight import fly_batch
    rec = rt_sim.fly("nominal", set={"wind.profile": "thesis99"}, steering="logarithmic")
    ref = fly_batch(load_scenario("nominal", ["wind.profile=thesis99",
                                              "fsw.steering=logarithmic"]))
    assert isinstance(rec, rt_sim.FlightRecord) and isinstance(rec.summary, rt_sim.FlightSummary)
    assert rec.summary.steering == "logarithmic" and rec.summary.outcome == ref.summary.outcome
    assert np.array_equal(rec.truth, ref.truth)
    assert sorted(rec.fsw) == sorted(ref.fsw) and "alpha_est_rad" in rec.fsw
    for name, column in rec.fsw.items():
        assert column.shape == (rec.summary.frames,), name
        assert np.array_equal(column, ref.fsw[name], equal_nan=True), name
    # the same keys as strings, as --set takes them
    same = rt_sim.fly("nominal", set=["wind.profile=thesis99"], steering="logarithmic")
    assert np.array_equal(same.truth, rec.truth)


def test_the_cli_flies_through_the_api(tmp_path, monkeypatch):
    from rt_sim.cli import main as cli
    assert cli.fly_scenario is fly_scenario
    seen = []
    monkeypatch.setattr(cli, "fly_scenario", lambda scn, opts: seen.append((scn, opts))
                        or fly_scenario(scn, opts))
    assert cli.main(["fly", "nominal", "--mode", "batch", "--no-record",
                     "--set", "run.stop_s=2"]) == 0
    (scn, opts), = seen
    assert isinstance(opts, FlyOptions) and opts.mode == "batch" and scn["run.stop_s"] == 2.0


@pytest.mark.parametrize("kw, field", [
    ({"fsw": "builtin"}, "fsw"),                      # no flight-software process in batch
    ({"viewer": "web"}, "viewer"),                    # a viewer without a recording
    ({"set": "run.stop_s=1"}, "set"),                 # one string, not a list of them
    ({"mode": "replay"}, "mode"),                     # replay is rtsim replay's, not fly's
    ({"set": {"fault.kill_fsw_at_s": 1.0}}, "fault.kill_fsw_at_s"),   # a drill needs a process
])
def test_fly_refuses_what_cannot_fly_in_one_line(kw, field):
    with pytest.raises(ValueError) as exc:
        rt_sim.fly("nominal", **{"set": SHORT, **kw})
    assert field in str(exc.value) and "\n" not in str(exc.value)


def test_the_wiring_table_names_every_mode_and_its_parts():
    w = wiring.WIRING
    assert {name for name, m in w.items() if m.fly is not None} == set(MODES)
    assert (w["batch"].source, w["batch"].port, w["batch"].clock) == \
        (TruthSource, InProcessPort, NoClock)
    assert (w["lockstep"].port, w["lockstep"].clock) == (LinkPort, NoClock)
    assert (w["realtime"].port, w["realtime"].clock) == (LinkPort, WallClock)
    assert (w["replay"].source, w["replay"].port) == (ReplaySource, LinkPort)
    assert [m.lockstep for m in w.values()] == [False, True, False, True]
    assert [m.paced for m in w.values()] == [False, False, True, False]
    assert wiring.linked_modes() == ("lockstep", "realtime")


FLIGHT_MODE = r"""["'](batch|lockstep|realtime|replay)["']"""
ASKS = re.compile(rf"(==|!=)\s*{FLIGHT_MODE}|{FLIGHT_MODE}\s*(==|!=)|\bin\s*\(\s*{FLIGHT_MODE}")
# a recording's metadata, read back: which mode wrote the file (not a flight being wired)
READS_A_FILE = {"rt_sim/record/compare.py"}


def test_no_mode_is_asked_by_name_outside_the_wiring_place():
    found = [f"{p.relative_to(ROOT)}:{i}: {line.strip()}" for pkg in ("rt_sim", "links")
             for p in sorted((ROOT / pkg).rglob("*.py"))
             if str(p.relative_to(ROOT)) not in READS_A_FILE
             for i, line in enumerate(p.read_text().splitlines(), 1) if ASKS.search(line)]
    assert found == [], found
    # the pattern finds what it is for
    assert ASKS.search('if opts.mode == "batch":') and ASKS.search("x in ('realtime', 'b')")


def test_the_loop_s_parts_satisfy_its_protocols():
    scn = load_scenario("nominal", SHORT)
    from rt_sim.plant.model import build_truth_model
    from flight_sw.config import FswConfig
    assert isinstance(TruthSource(scn, build_truth_model(scn), 2), Source)
    assert isinstance(ReplaySource(np.zeros((2, 21))), Source)
    assert isinstance(InProcessPort(FswConfig.from_options(scn.values)), Port)
    assert all(hasattr(LinkPort, m) for m in ("exchange", "frame_stats", "telemetry_rows"))
    assert isinstance(NoClock(), Clock) and isinstance(WallClock(), Clock)


def test_montecarlo_returns_the_statistics_and_the_runs():
    res = rt_sim.montecarlo(runs=2, seed=3)
    assert res.stats["runs"] == 2 and [r.index for r in res.records] == [0, 1]
    assert all(not r.error for r in res.records), [r.error for r in res.records]
    q = [r.summary["q_err_psf"] for r in res.records]
    assert q[0] != q[1]                                  # two different draws
    assert res.stats["q_err_psf"]["mean"] == pytest.approx(np.mean(q), rel=1e-12)
    again = rt_sim.montecarlo(runs=1, seed=3)            # run (3, 0) again: the same flight
    assert again.records[0].summary == res.records[0].summary


def test_importing_rt_sim_loads_no_numba_zenoh_or_rerun():
    code = ("import sys, rt_sim; print(sorted(m for m in ('numba', 'zenoh', 'rerun') "
            "if m in sys.modules)); print(callable(rt_sim.fly))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, cwd=ROOT)
    assert out.stdout.split() == ["[]", "True"], out.stderr
