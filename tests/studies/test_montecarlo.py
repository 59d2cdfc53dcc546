"""Issue 7: Monte Carlo dispersions, reproducibility from (seed, index), the distributed
engine (embedded loopback cluster and a separately started local Dask scheduler)."""
import hashlib
import math
import os
import signal
import socket
import subprocess
import sys
import time
import tomllib

import numpy as np
import psutil
import pytest

from conftest import listening

from flight_sw.options import OptionError
from rt_sim.studies import montecarlo as mc
from rt_sim.studies import montecarlo_records as mc_records
from rt_sim.studies import montecarlo_report as mc_report
from rt_sim.studies import montecarlo_sensitivity as mc_sens
from rt_sim.studies import montecarlo_stats as mc_stats
from rt_sim.studies.dispersions import (default_dispersions_path, load_dispersions,
                                        parse_dispersions)
from rt_sim.studies.distributed import INPROCESS, Engine, EngineError
from rt_sim.studies.draws import draw, noise_seed, reflight_command

SEED = 11
RUNS = 20


@pytest.fixture(scope="module")
def dset():
    return load_dispersions()


@pytest.fixture(scope="module")
def embedded():
    with Engine(None, n_workers=2, progress=False) as engine:
        yield engine


@pytest.fixture(scope="module")
def campaign_twice(embedded, dset):
    a = mc.run_campaign(RUNS, SEED, dset=dset, engine=embedded)
    b = mc.run_campaign(RUNS, SEED, dset=dset, engine=embedded)
    return a, b


# ------------------------------------------------------------------ dispersions and draws
def test_default_dispersions_cover_the_issue(dset):
    """The default is the program's set (issue 31): the truth motor's burn rate, Isp, modes
    and residual, the masses, aerodynamics, actuator, the wind model, and what the mission
    data load is told of them, with its knowledge errors and the day's sounding."""
    keys = set(dset.keys())
    assert {"propulsion.burn_rate_scale", "propulsion.isp_scale", "propulsion.propellant_scale",
            "propulsion.progressivity_pct", "propulsion.hump_pct", "propulsion.sliver_pct",
            "propulsion.shape_pct", "propulsion.shape_seed", "mass.dry_scale",
            "mass.xcg_shift_ft", "mass.inertia_scale", "aero.ca_scale", "aero.cn_alpha_scale",
            "aero.xcp_shift_ft", "actuator.wn_scale", "actuator.zeta_scale",
            "actuator.bias_pitch_deg", "actuator.bias_yaw_deg", "launch.angle_deg",
            "wind.profile", "wind.seed", "wind.gust_fps", "fsw.ca_scale", "fsw.pressure_scale",
            "sensors.noise"} <= keys
    assert {"mission.load", "mission.burnout_weight_error_pct",
            "mission.propellant_weight_error_pct", "mission.isp_error_pct",
            "mission.burn_rate_error_pct", "mission.sounding", "mission.sounding_seed"} <= keys
    assert dset.failure.q_err_psf == 25.0 and dset.failure.max_qalpha_deg_psf == 12000.0
    # the stress set keeps the former default: the thesis's thrust cases, a 1 % / 10 s shape
    stress = load_dispersions(default_dispersions_path().with_name("dispersions_stress.toml"))
    skeys = {d.key: d for d in stress.dispersions}
    assert {"propulsion.kburn2", "propulsion.gradient_pct", "propulsion.shape_pct"} <= set(skeys)
    assert skeys["propulsion.shape_pct"].p("value") == 1.0 and "mission.load" not in skeys
    assert stress.failure.q_err_psf == 20.0


def test_describe_states_each_file_entry(dset):
    """Each dispersion's one-line description carries the file's own numbers and condition."""
    raw = tomllib.loads(default_dispersions_path().read_text(encoding="utf-8"))
    for d in dset.dispersions:
        entry = raw
        for part in d.key.split("."):
            entry = entry[part]
        text = d.describe()
        if entry["dist"] in ("uniform", "truncnormal"):
            assert f"[{entry['min']:g}, {entry['max']:g}" in text, (d.key, text)
        if entry["dist"] in ("normal", "truncnormal"):
            assert f"mean {entry['mean']:g}, std {entry['std']:g}" in text, (d.key, text)
        if entry["dist"] == "choice":
            w = entry.get("weights") or [1.0] * len(entry["values"])
            assert text.split(" when ")[0] == ", ".join(
                f"{v} {wi / sum(w):.0%}" for v, wi in zip(entry["values"], w)), (d.key, text)
        when = entry.get("when", {})
        assert (" when " in text) == bool(when), (d.key, text)
        for k, v in when.items():
            assert f"{k} = {v!r}" in text, (d.key, text)


@pytest.mark.parametrize("spec,text", [
    ({"dist": "constant", "value": 3.5}, "3.5"),
    ({"dist": "uniform", "min": 80.0, "max": 100.0}, "uniform [80, 100)"),
    ({"dist": "normal", "mean": 90.0, "std": 1.5}, "normal mean 90, std 1.5"),
    ({"dist": "truncnormal", "mean": 90.0, "std": 2.0, "min": 85.0, "max": 95.0},
     "normal mean 90, std 2, truncated to [85, 95]"),
])
def test_describe_of_each_distribution(spec, text):
    (d,) = parse_dispersions({"launch": {"angle_deg": spec}}).dispersions
    assert d.describe() == text


def test_draws_are_a_pure_function_of_seed_and_index(dset):
    a = draw(dset, SEED, 3)
    assert a == draw(dset, SEED, 3)
    assert a != draw(dset, SEED, 4) and a != draw(dset, SEED + 1, 3)
    assert a["seed"] == noise_seed(SEED, 3)
    # KBURN2 applies to the scaled profile only, the gradient to the gradient profile only
    stress = load_dispersions(default_dispersions_path().with_name("dispersions_stress.toml"))
    for i in range(30):
        d = draw(stress, SEED, i)
        assert ("propulsion.kburn2" in d) == (d["propulsion.profile"] == "scaled")
        assert ("propulsion.gradient_pct" in d) == (d["propulsion.profile"] == "gradient")
        assert 62.0 <= d["launch.angle_deg"] <= 118.0
        assert 0.95 <= d["fsw.ca_scale"] <= 1.05


def test_each_key_has_its_own_stream(dset):
    """Removing one dispersion leaves every other key's draws unchanged."""
    table = {"launch": {"angle_deg": {"dist": "uniform", "min": 80.0, "max": 100.0}},
             "fsw": {"ca_scale": {"dist": "normal", "mean": 1.0, "std": 0.01}}}
    both = parse_dispersions(table)
    del table["fsw"]
    one = parse_dispersions(table)
    for i in range(5):
        assert draw(both, 3, i)["launch.angle_deg"] == draw(one, 3, i)["launch.angle_deg"]


@pytest.mark.parametrize("table,msg", [
    ({"launch": {"angle": {"dist": "uniform", "min": 1, "max": 2}}}, "unknown scenario key"),
    ({"seed": {"dist": "constant", "value": 3}}, "cannot be dispersed"),
    ({"launch": {"angle_deg": {"dist": "gauss", "mean": 90, "std": 1}}}, "dist must be"),
    ({"launch": {"angle_deg": {"dist": "uniform", "min": 100, "max": 80}}}, "min must be < max"),
    ({"launch": {"angle_deg": {"dist": "uniform", "min": 80, "max": 200}}}, "launch.angle_deg"),
    ({"launch": {"angle_deg": {"dist": "normal", "mean": 90}}}, "needs std"),
    ({"wind": {"direction": {"dist": "choice", "values": ["up"]}}}, "wind.direction"),
    ({"wind": {"scale": {"dist": "uniform", "min": 0, "max": 1,
                         "when": {"wind.profile": "thesis99"}}}}, "not another dispersed key"),
])
def test_bad_dispersions_refused_with_one_line(table, msg):
    with pytest.raises(OptionError) as exc:
        parse_dispersions(table)
    assert msg in str(exc.value) and "\n" not in str(exc.value)


# ------------------------------------------------------------------ reproducibility
def test_twenty_runs_identical_run_twice(campaign_twice):
    a, b = campaign_twice
    assert len(a.records) == RUNS
    assert mc_report.runs_csv(a) == mc_report.runs_csv(b)
    assert [r.summary for r in a.records] == [r.summary for r in b.records]
    assert a.stats == b.stats


def test_reflying_one_index_gives_its_summary_exactly(campaign_twice):
    from rt_sim.cli.main import build_parser
    from rt_sim.cli.campaign import montecarlo_scenario
    from rt_sim.run.flight import fly_batch
    a, _ = campaign_twice
    rec = a.records[7]
    cmd = reflight_command(a.base, a.steering, a.seed, rec.index, a.dset)
    assert cmd == f"rtsim fly nominal --mode batch --montecarlo {SEED}:7"
    args = build_parser().parse_args(cmd.split()[1:])
    flight = fly_batch(montecarlo_scenario(args))
    assert mc_records.deterministic_summary(flight.summary) == rec.summary


def test_serial_in_process_matches_the_cluster(campaign_twice, dset):
    a, _ = campaign_twice
    serial = mc.run_campaign(4, SEED, dset=dset)
    assert [r.summary for r in serial.records] == [r.summary for r in a.records[:4]]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop(procs) -> None:
    """Terminate the scheduler and worker processes we started, and their children, by pid."""
    pids = []
    for p in procs:
        try:
            pids += [c.pid for c in psutil.Process(p.pid).children(recursive=True)]
        except psutil.NoSuchProcess:
            pass
        pids.append(p.pid)
    for p in reversed(procs):
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
    for p in procs:
        try:
            p.wait(timeout=15)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=5)
    for pid in pids:
        try:
            psutil.Process(pid).kill()
        except psutil.NoSuchProcess:
            pass


@pytest.mark.slow
def test_identical_on_a_separately_started_local_scheduler(campaign_twice, dset, tmp_path):
    a, _ = campaign_twice
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    env = dict(os.environ)
    log = open(tmp_path / "dask.log", "w")
    sched = subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1",
                              "--port", str(port), "--no-dashboard",
                              "--dashboard-address", "127.0.0.1:0"],
                             stdout=log, stderr=subprocess.STDOUT, env=env)
    procs = [sched]
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=0.5).close()
                break
            except OSError:
                time.sleep(0.2)
        worker = subprocess.Popen([sys.executable, "-m", "dask", "worker", addr, "--host",
                                   "127.0.0.1", "--nworkers", "2", "--nthreads", "1",
                                   "--no-dashboard", "--dashboard-address", "127.0.0.1:0"],
                                  stdout=log, stderr=subprocess.STDOUT, env=env)
        procs.append(worker)
        with Engine(addr, progress=False, min_workers=2, connect_timeout_s=60) as engine:
            assert len(engine.worker_pids) == 2
            b = mc.run_campaign(RUNS, SEED, dset=dset, engine=engine)
            tree = [p.pid for p in procs]
            for p in procs:
                tree += [c.pid for c in psutil.Process(p.pid).children(recursive=True)]
            for sock in listening(tree):
                assert sock[0] == "127.0.0.1", sock
        assert mc_report.runs_csv(b) == mc_report.runs_csv(a)
        assert b.engine == f"cluster {addr}, 2 workers"
    finally:
        _stop(procs)
        log.close()


def test_embedded_cluster_is_loopback_only():
    """Every socket the embedded cluster opens (scheduler, its HTTP endpoint and the nannies
    in this process; the worker processes) listens on 127.0.0.1."""
    me = psutil.Process()
    before = set(listening([me.pid]))
    with Engine(None, n_workers=2, progress=False) as engine:
        cluster = engine.cluster
        addrs = [cluster.scheduler_address] + [w.address for w in cluster.workers.values()]
        addrs += list(engine.client.scheduler_info()["workers"])
        assert len(addrs) == 1 + 2 + 2
        for a in addrs:
            assert a.startswith("tcp://127.0.0.1:"), a
        new = set(listening([me.pid])) - before
        assert new, "the scheduler listens in this process"
        children = [c.pid for c in me.children(recursive=True)]
        assert set(engine.worker_pids) <= set(children) and len(engine.worker_pids) == 2
        for sock in list(new) + listening(engine.worker_pids):
            assert sock[0] == "127.0.0.1", sock


# ------------------------------------------------------------------ failures and output
def test_failures_are_counted_and_exceptions_kept(dset, monkeypatch):
    import rt_sim.run.flight as ex
    real = ex.fly_batch

    def flaky(scn):
        if scn.name.endswith(":1"):
            raise RuntimeError("boom")
        return real(scn)
    monkeypatch.setattr(ex, "fly_batch", flaky)
    res = mc.run_campaign(3, SEED, dset=dset)
    assert res.records[1].failure == "exception" and "boom" in res.records[1].error
    assert res.stats["exceptions"] == 1 and res.stats["flown"] == 2
    assert res.stats["failures"] >= 1 and 1 in res.stats["failure_indices"]
    fake = mc_records.RunRecord(0, SEED, summary={"q_err_psf": 60.0, "max_qalpha_deg_psf": 12_500.0})
    assert mc.failure_reason(fake) == "|Q_err| > 20 psf; max q-alpha > 12,000 deg psf"
    edge = mc_records.RunRecord(0, SEED, summary={"q_err_psf": -20.5, "max_qalpha_deg_psf": 11_999.0})
    assert mc.failure_reason(edge) == "|Q_err| > 20 psf"


def test_the_requirement_statement():
    """1,705 runs without a failure show 99.865 % with 90 % confidence (binomial), and
    not one run fewer; a failure costs the confidence."""
    assert mc_stats.STANDARD_RUNS == 1705
    assert mc_stats.confidence_shown(1705, 0) == pytest.approx(1.0 - 0.99865 ** 1705)
    assert mc_stats.confidence_shown(1705, 0) >= 0.90 > mc_stats.confidence_shown(1704, 0)
    # with one failure: 1 - P(X = 0) - P(X = 1)
    p = 1.0 - 0.99865
    one = 1.0 - 0.99865 ** 1705 - 1705 * p * 0.99865 ** 1704
    assert mc_stats.confidence_shown(1705, 1) == pytest.approx(one, rel=1e-9)
    assert mc_stats.runs_for(0.99865, 0.90) == 1705 and mc_stats.runs_for(0.999, 0.95) == 2995
    req = mc_stats.requirement({"runs": 1705, "failures": 0})
    assert req["shown"] and req["runs_needed_without_failure"] == 1705
    assert not mc_stats.requirement({"runs": 1705, "failures": 1})["shown"]


def test_outputs_and_worst_case_commands(campaign_twice, tmp_path):
    a, _ = campaign_twice
    paths = mc_report.write_outputs(a, tmp_path)
    runs = paths["runs"].read_text().splitlines()
    assert len(runs) == RUNS + 1 and runs[0].startswith("index,in.propulsion.burn_rate_scale")
    text = paths["stats"].read_text()
    for word in ("mean", "std", "0.135 %", "99.865 %", "Failures", "Worst cases",
                 "Requirement: P(success) >= 99.865 % with 90 % confidence", "## Sensitivity",
                 "The worst three by |Q_err|"):
        assert word in text
    assert f"`rtsim fly nominal --mode batch --montecarlo {SEED}:" in text
    st = a.stats
    assert math.isfinite(st["q_err_psf"]["std"]) and st["runs"] == RUNS
    assert st["q_err_psf"]["p0.135"] <= st["q_err_psf"]["mean"] <= st["q_err_psf"]["p99.865"]


def test_sensitivity_finds_the_key_that_drives_the_output(dset):
    """A fabricated campaign where Q_err is made of one key: that key ranks first, near
    rho 1, and the worst run's first driver is it."""
    rng = np.random.default_rng(0)
    recs = []
    for i in range(200):
        inputs = {d.key: rng.uniform(0.9, 1.1) for d in dset.dispersions}
        q = 100.0 * (inputs["propulsion.isp_scale"] - 1.0)
        recs.append(mc_records.RunRecord(i, SEED, inputs=inputs,
                                 summary={"q_err_psf": q, "max_qalpha_deg_psf": 5000.0 + i}))
    res = mc_records.MonteCarloResult("nominal", "predictive", SEED, 200, dset, recs)
    sens = mc_sens.sensitivity(res)
    rho = sens["spearman"]["q_err_psf"]
    assert rho["propulsion.isp_scale"] == pytest.approx(1.0)
    assert max(abs(v) for k, v in rho.items() if k != "propulsion.isp_scale") < 0.3
    worst = sens["worst"]["q_err_psf"][0]
    assert worst["drivers"][0]["key"] == "propulsion.isp_scale"
    assert "propulsion.shape_seed" not in rho and "wind.seed" not in rho
    assert sens["explained"]["q_err_psf"] == pytest.approx(1.0, abs=0.1)
    assert sens["explained"]["max_qalpha_deg_psf"] < 0.3     # the run's index: no key's


def test_cli_montecarlo_and_fly_errors(tmp_path, capsys):
    from rt_sim.cli.main import main
    out = tmp_path / "mc"
    assert main(["montecarlo", "--runs", "2", "--seed", "3", "--scheduler", INPROCESS,
                 "--no-progress", "--out", str(out)]) == 0
    assert (out / "runs.csv").exists() and (out / "stats.md").exists()
    assert "--montecarlo 3:1" in capsys.readouterr().out
    assert main(["montecarlo", "--runs", "2", "--seed", "3", "--scheduler", "0.0.0.0:8786",
                 "--out", str(out)]) == 2
    assert main(["fly", "nominal", "--mode", "batch", "--montecarlo", "x"]) == 2
    assert main(["montecarlo", "--runs", "2", "--seed", "3", "--dispersions",
                 str(tmp_path / "none.toml"), "--out", str(out)]) == 2
    assert "cannot read" in capsys.readouterr().err


def test_bad_scheduler_address_refused():
    with pytest.raises(EngineError):
        Engine("127.0.0.1:8786")


def test_set_applies_to_every_run_and_to_the_reflight():
    """``rtsim montecarlo --set KEY=VALUE``: every run flies it (before the draws), the
    outputs say so, and each re-fly command carries it, so re-flying gives that run."""
    import shlex

    from rt_sim.cli.main import build_parser
    from rt_sim.cli.campaign import montecarlo_scenario
    dset = load_dispersions()
    sets = ("fsw.drag_model=fixed", "fsw.mass_flow=thesis")
    res = mc.run_campaign(2, SEED, dset=dset, sets=sets)
    plain = mc.run_campaign(2, SEED, dset=dset)
    assert all(r.summary["q_err_psf"] != p.summary["q_err_psf"]
               for r, p in zip(res.records, plain.records))
    assert mc_report.stats_json(res)["sets"] == list(sets)
    assert "`fsw.drag_model=fixed`" in mc_report.stats_markdown(res)
    cmd = reflight_command(res.base, res.steering, SEED, 1, dset, res.sets)
    args = build_parser().parse_args(shlex.split(cmd)[1:])
    scn = montecarlo_scenario(args)
    assert scn["fsw.drag_model"] == "fixed" and scn["fsw.mass_flow"] == "thesis"
    from rt_sim.run.flight import fly_batch
    again = mc_records.deterministic_summary(fly_batch(scn).summary)
    assert again == res.records[1].summary


def test_a_campaign_whose_runs_end_before_burnout_says_so_and_does_not_crash(tmp_path):
    """Runs without a Q_err (stopped before burnout; a flight into the ground likewise) are
    failures with their reason, and the statistics, the ranking and the report go on with the
    runs that reached burnout (there were none here: a KeyError used to end the campaign)."""
    import rt_sim
    from rt_sim.studies.montecarlo_report import write_outputs
    from rt_sim.studies.montecarlo_stats import measured
    res = rt_sim.montecarlo(runs=2, seed=1, set=["run.stop_s=5"])
    assert [r.failure for r in res.records] == ["no burnout: the flight ended first "
                                                "(run.stop_s), so no Q_err"] * 2
    assert measured(res.records) == [] and res.stats["to_burnout"] == 0
    assert res.stats["failures"] == 2
    paths = write_outputs(res, tmp_path)
    assert "no burnout" in paths["stats"].read_text()
