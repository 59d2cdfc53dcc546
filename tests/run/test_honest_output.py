"""Issue 12, item 6 "Honest output": strict JSON, a printed summary that says n/a and shows
the link's numbers, --no-record in batch mode, and keys without effect refused."""
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from flight_sw.options import OptionError, to_toml
from rt_sim import strict_json
from rt_sim.cli.main import format_summary, main
from rt_sim.scenario import SCHEMA, builtin_names, load_scenario

ROOT = Path(__file__).resolve().parents[2]


def _strict_loads(text: str):
    """json.loads that refuses NaN / Infinity (RFC 8259 has neither)."""
    def refuse(name):
        raise ValueError(f"non-standard JSON constant {name}")
    return json.loads(text, parse_constant=refuse)


# ------------------------------------------------------------------ strict JSON
def test_non_finite_numbers_become_null():
    doc = {"a": math.nan, "b": [math.inf, 1.5, -math.inf], "c": np.float64("nan"),
           "d": {"e": np.array([1.0, np.nan])}, "f": (np.int64(3), True, None, "x")}
    back = _strict_loads(strict_json.dumps(doc))
    assert back == {"a": None, "b": [None, 1.5, None], "c": None, "d": {"e": [1.0, None]},
                    "f": [3, True, None, "x"]}


def test_the_encoder_itself_refuses_nan():
    """allow_nan=False stays on: what the conversion cannot see is an error, not NaN."""
    class Opaque:
        pass
    with pytest.raises(TypeError):
        strict_json.dumps({"x": Opaque()})
    with pytest.raises(ValueError):
        json.dumps(math.nan, allow_nan=False)


@pytest.fixture
def nan_estimator_record(flight):
    """A nominal flight as the lockstep path would finish it had its flight software sent no
    telemetry (killed early): every estimator column NaN."""
    from rt_sim.run.flight import finish_record
    from rt_sim.run.loop import LoopResult
    rec = flight("nominal")
    n = rec.truth.shape[0]
    res = LoopResult(rec.truth, rec.nozzle_cmd, {"thrust_est_lbf": np.full(n, np.nan),
                                                 "mass_est_slug": np.full(n, np.nan)},
                     np.zeros(n, dtype=bool), np.zeros(n, dtype=np.int64),
                     np.zeros(n, dtype=np.int64), n, wall_s=0.0)
    out = finish_record(rec.scenario, rec.model, res, [], mode="batch")
    assert math.isnan(out.summary["thrust_est_max_err_pct"])       # the case under test
    assert out.summary["realtime_factor"] == math.inf
    return out


def test_summary_with_nan_estimates_is_strict_json_and_prints_n_a(nan_estimator_record,
                                                                   tmp_path, monkeypatch,
                                                                   capsys):
    import rt_sim.run.wiring as ex           # the CLI flies through the mode's wiring
    monkeypatch.setattr(ex, "fly_batch", lambda scn, mission=None: nan_estimator_record)
    path = tmp_path / "s.json"
    assert main(["fly", "nominal", "--mode", "batch", "--no-record", "--summary",
                 str(path)]) == 0
    data = _strict_loads(path.read_text())
    assert data["thrust_est_max_err_pct"] is None and data["mass_est_max_err_pct"] is None
    assert data["realtime_factor"] is None
    assert data["q_burnout_psf"] == pytest.approx(nan_estimator_record.summary["q_burnout_psf"])
    out = capsys.readouterr().out
    assert "nan" not in out.lower() and "inf" not in out.lower()
    rows = {line[:30].strip(): line[30:].split() for line in out.splitlines()[2:]}
    assert rows["thrust est. max err (t>16 s)"] == ["n/a", "%"]
    assert rows["real-time factor"] == ["n/a", "x"]


def test_montecarlo_stats_json_is_strict_when_nothing_flew(tmp_path, monkeypatch):
    import rt_sim.run.flight as ex
    from rt_sim.studies import montecarlo as mc
    from rt_sim.studies import montecarlo_report as mc_report

    real = ex.fly_batch

    def boom(scn):                      # every Monte Carlo run fails (the warm-up flies)
        if "-mc" in scn.name:
            raise RuntimeError("no flight")
        return real(scn)
    monkeypatch.setattr(ex, "fly_batch", boom)
    res = mc.run_campaign(2, 5)
    assert math.isnan(res.stats["abs_q_err_psf_max"])
    paths = mc_report.write_outputs(res, tmp_path)
    data = _strict_loads(paths["json"].read_text())
    assert data["statistics"]["abs_q_err_psf_max"] is None
    assert data["statistics"]["exceptions"] == 2
    assert data["sensitivity"] == {"spearman": {}, "explained": {}, "worst": {}}
    assert data["requirement"]["failures"] == 2 and data["requirement"]["shown"] is False
    assert "No run flew: nothing to rank." in paths["stats"].read_text()


def test_json_files_in_the_repository_are_strict():
    files = sorted((ROOT / "recordings" / "golden").glob("**/*.json"))
    files.append(ROOT / "bench" / "results.json")
    assert len(files) >= 5
    for f in files:
        _strict_loads(f.read_text())


def test_one_json_writer():
    """Every JSON the project writes for users goes through rt_sim.strict_json."""
    offenders = []
    for src in [*(ROOT / "rt_sim").glob("*.py"), *(ROOT / "bench").glob("*.py")]:
        if src.name == "strict_json.py":
            continue
        if re.search(r"\bjson\.dumps?\(", src.read_text()):
            offenders.append(src.name)
    assert offenders == []


# ------------------------------------------------------------------ the printed summary
def _rows(text: str) -> dict[str, str]:
    return {line[:30].rstrip(): line[30:].strip() for line in text.splitlines()[2:]}


def test_linked_rows_lateness_round_trip_dropped_late_arrivals():
    s = {"scenario": "nominal", "steering": "predictive", "mode": "realtime",
         "q_err_psf": math.nan, "t_burnout_s": None, "frames": 4320, "late_commands": 2,
         "late_arrivals": 1, "dropped_frames": {"bad_crc": 3, "stale": 1},
         "frame_lateness_us": {"p50": 12.4, "p99": 85.0, "max": 1503.2},
         "rtt_us": {"p50": 210.0, "p99": 420.6, "max": 2100.0}}
    text = format_summary(s)
    rows = _rows(text)
    assert rows["Q_err"] == "n/a psf" and rows["burnout"] == "n/a s"
    assert rows[""].split() == ["p50", "p99", "max"]
    assert rows["frame lateness, us"].split() == ["12", "85", "1503"]
    assert rows["round trip, us"].split() == ["210", "421", "2100"]
    assert rows["dropped frames"] == "4 (bad_crc 3, stale 1)"
    assert rows["late arrivals"] == "1" and rows["late commands"] == "2"
    lines = text.splitlines()
    value_ends = {len(line) for line in lines if line.startswith(("frames", "late", "dropped"))
                  and "(" not in line}
    assert value_ends == {43}                  # right-aligned with the rows above
    p50_end = {line.index(line[30:].split()[0]) + len(line[30:].split()[0])
               for line in lines if line.startswith(("frame lateness", "round trip"))}
    assert p50_end == {43}


def test_lockstep_lateness_is_n_a_and_no_drops_is_zero():
    s = {"scenario": "nominal", "steering": "predictive", "mode": "lockstep",
         "frames": 10, "late_commands": 0, "late_arrivals": 0, "dropped_frames": {},
         "frame_lateness_us": {"p50": math.nan, "p99": math.nan, "max": math.nan},
         "rtt_us": {"p50": None, "p99": None, "max": None}}
    rows = _rows(format_summary(s))
    assert rows["frame lateness, us"].split() == ["n/a"] * 3
    assert rows["round trip, us"].split() == ["n/a"] * 3
    assert rows["dropped frames"] == "0"


def test_batch_summary_has_no_link_rows(flight):
    text = format_summary(flight("nominal").summary)
    for word in ("lateness", "round trip", "dropped", "late arrivals", "n/a", "nan"):
        assert word not in text
    assert "Q_err" in text


def _summary_block(text: str) -> str:
    """The printed summary: from its head line ``nominal / ...`` on."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("nominal / "))
    return "\n".join(lines[start:])


def test_a_lockstep_flight_prints_the_link_rows_and_writes_strict_json(tmp_path, capsys):
    """End to end: a short lockstep flight with the flight-software process, logarithmic
    steering (the plant passes every fsw option to that process, the predictive-only ones
    too: they must not be refused there)."""
    path = tmp_path / "lock.json"
    assert main(["fly", "nominal", "--mode", "lockstep", "--no-record", "--steering",
                 "logarithmic", "--set", "run.stop_s=2.0", "--summary", str(path)]) == 0
    rows = _rows(_summary_block(capsys.readouterr().out))
    data = _strict_loads(path.read_text())
    assert data["frame_lateness_us"] == {"p50": None, "p99": None, "max": None}   # unpaced
    assert rows["frame lateness, us"].split() == ["n/a"] * 3
    rtt = [float(v) for v in rows["round trip, us"].split()]
    assert rtt == [round(data["rtt_us"][k]) for k in ("p50", "p99", "max")]
    assert 0 < rtt[0] <= rtt[1] <= rtt[2]
    assert rows["dropped frames"].split()[0] == str(sum(data["dropped_frames"].values()))
    assert rows["late arrivals"] == str(data["late_arrivals"])
    assert rows["frames"] == "200"


# ------------------------------------------------------------------ --no-record in batch mode
def test_batch_no_record_writes_nothing(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["fly", "nominal", "--mode", "batch", "--no-record"]) == 0
    out = capsys.readouterr().out
    assert "Q_err" in out and "recording:" not in out
    assert list(tmp_path.iterdir()) == []              # no recordings/, no file at all
    # the same flight without it records into recordings/ (what the flag saves)
    assert main(["fly", "nominal", "--mode", "batch", "--viewer", "none"]) == 0
    assert [p.suffix for p in (tmp_path / "recordings").iterdir()] == [".rrd"]


@pytest.mark.parametrize("extra", [["--record", "x.rrd"], ["--viewer", "web"]])
def test_no_record_with_a_recording_or_viewer_is_refused(extra, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["fly", "nominal", "--mode", "batch", "--no-record", *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--no-record" in err and extra[0] in err
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------ keys without effect
# The declared dependencies (docs/REFERENCE.md's "Scenarios" documents them): key -> (the key
# it depends on, the values under which it has an effect)
PREDICTIVE = ("fsw.steering", ("predictive",))
DEPENDENCIES = {
    "seed": ("sensors.noise", ("realistic",)),
    "propulsion.kburn2": ("propulsion.profile", ("scaled",)),
    "propulsion.trace_file": ("propulsion.profile", ("trace",)),
    "propulsion.gradient_pct": ("propulsion.profile", ("gradient",)),
    "wind.direction": ("wind.profile", ("thesis99",)),
    "wind.scale": ("wind.profile", ("thesis99", "model")),
    **{f"wind.{k}": ("wind.profile", ("model",))
       for k in ("seed", "length_ft", "gust_fps", "gust_alt_ft", "gust_depth_ft",
                 "gust_direction_deg")},
    "fsw.nsteer": PREDICTIVE,
    "fsw.nsteer_relieved": PREDICTIVE,
    "fsw.kst_scale_relieved": PREDICTIVE,
    "fsw.terminal_s_relieved": PREDICTIVE,
    "fsw.count_delay": PREDICTIVE,
    "fsw.update_option": PREDICTIVE,
    "fsw.altitude_compensation": PREDICTIVE,
    "fsw.integrator": PREDICTIVE,
    "fsw.step_s": PREDICTIVE,
    "fsw.thrust_trend": PREDICTIVE,
    "fsw.wind_dol": PREDICTIVE,
    "fsw.wind_path": PREDICTIVE,
    "fsw.wind_dol_direction": ("fsw.wind_dol", ("thesis99",)),
    "fsw.wind_dol_scale": ("fsw.wind_dol", ("thesis99",)),
    **{f"mission.{k}": ("mission.load", ("vehicle",))
       for k in ("burnout_weight_error_pct", "propellant_weight_error_pct", "isp_error_pct",
                 "burn_rate_error_pct", "hump_sigma_pct", "residual_sigma_pct",
                 "residual_tau_s", "design_shear_per_kft", "trace")},
    "mission.sounding_change": ("mission.sounding", ("measured",)),
    "mission.sounding_seed": ("mission.sounding", ("measured",)),
    "mission.sounding_step_ft": ("mission.sounding", ("measured",)),
    "mission.sounding_pressure": ("mission.sounding", ("measured",)),
    "mission.sounding_pressure_error_pct": ("mission.sounding_pressure", ("measured",)),
}


def test_declared_dependencies():
    declared = {k: o.applies_when for k, o in SCHEMA.items() if o.applies_when is not None}
    assert declared == DEPENDENCIES


def _above(key: str) -> dict:
    """What the key ``key`` depends on needs in turn, so that only ``key``'s own condition is
    at stake (the sounding's pressure error: its pressure needs the sounding)."""
    out, other = {}, DEPENDENCIES[key][0]
    while other in DEPENDENCIES:
        other, allowed = DEPENDENCIES[other]
        out[other] = allowed[0]
    return out


def _off_value(key: str):
    """A value of ``key``'s condition key under which ``key`` has no effect."""
    other, allowed = DEPENDENCIES[key]
    return next(v for v in SCHEMA[other].choices if v not in allowed)


def _assignment(key, value) -> str:
    from flight_sw.options import format_assignment
    return format_assignment(key, value)


def _one_line_naming(capsys, key: str, other: str, off) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    from flight_sw.options import condition_text
    allowed = DEPENDENCIES[key][1]
    cond = (f"{other} = \"{allowed[0]}\"" if len(allowed) == 1 else
            f"{other} is " + " or ".join(f"\"{a}\"" for a in allowed))
    assert cond == condition_text(SCHEMA[key])
    assert err == (f"rtsim: error: {key}: has no effect unless {cond} (it is \"{off}\")"), err
    return err


@pytest.mark.parametrize("key", sorted(DEPENDENCIES))
def test_key_without_effect_refused_through_set(key, capsys):
    other, _ = DEPENDENCIES[key]
    off = _off_value(key)
    default = SCHEMA[key].default          # the default, written by the user: still "set"
    argv = ["fly", "nominal", "--mode", "batch", "--no-record",
            "--set", _assignment(key, default), "--set", _assignment(other, off)]
    for k, v in _above(key).items():
        argv += ["--set", _assignment(k, v)]
    assert main(argv) == 2
    _one_line_naming(capsys, key, other, off)


@pytest.mark.parametrize("key", sorted(DEPENDENCIES))
def test_key_without_effect_refused_in_a_user_file(key, tmp_path, capsys):
    other, _ = DEPENDENCIES[key]
    off = _off_value(key)
    f = tmp_path / "mine.toml"
    f.write_text(to_toml({key: SCHEMA[key].default, other: off, **_above(key)}))
    assert main(["fly", str(f), "--mode", "batch", "--no-record"]) == 2
    _one_line_naming(capsys, key, other, off)
    assert main(["show", str(f)]) == 2
    _one_line_naming(capsys, key, other, off)


@pytest.mark.parametrize("key", sorted(DEPENDENCIES))
def test_the_same_key_accepted_where_it_applies(key, tmp_path, capsys):
    other, allowed = DEPENDENCIES[key]
    value = SCHEMA[key].default
    if key == "propulsion.trace_file":        # a trace profile needs a trace: the nominal one
        from rt_sim.plant.thrust import nominal_profile
        trace = tmp_path / "motor.csv"
        rows = "".join(f"{t!r},{f!r}\n" for t, f, _m in nominal_profile().tolist())
        trace.write_text("t_s,thrust_vac_lbf\n" + rows)
        value = str(trace)
    f = tmp_path / "mine.toml"
    f.write_text(to_toml({key: value, other: allowed[0], **_above(key)}))
    assert main(["show", str(f)]) == 0
    shown = capsys.readouterr().out
    assert f"\n{key.split('.')[-1]} = " in shown or shown.startswith(f"{key} = ")
    scn = load_scenario("nominal", [*(_assignment(k, v) for k, v in _above(key).items()),
                                    _assignment(other, allowed[0]), _assignment(key, value)])
    assert scn[key] == value and key in scn.explicit


def test_the_readme_thrust_95_user_file(tmp_path, capsys, flight):
    """The issue's case: KBURN2 0.95 written without the profile flew nominal thrust."""
    f = tmp_path / "thrust95.toml"
    f.write_text('name = "thrust95"\n[propulsion]\nkburn2 = 0.95\n')
    assert main(["fly", str(f), "--mode", "batch", "--no-record"]) == 2
    assert "propulsion.kburn2: has no effect unless propulsion.profile = \"scaled\" (it is " \
           "\"nominal\")" in capsys.readouterr().err
    f.write_text('name = "thrust95"\n[propulsion]\nprofile = "scaled"\nkburn2 = 0.95\n')
    summary = tmp_path / "s.json"
    assert main(["fly", str(f), "--mode", "batch", "--no-record", "--summary",
                 str(summary)]) == 0
    flown = _strict_loads(summary.read_text())
    nominal = flight("nominal").summary
    assert flown["t_burnout_s"] > nominal["t_burnout_s"] + 1.0      # 5 % less thrust burns longer


def test_order_of_sets_does_not_matter_and_defaults_are_not_set():
    load_scenario("launch118", ["wind.direction=head", "wind.profile=thesis99"])
    scn = load_scenario("nominal")
    assert scn["propulsion.kburn2"] == 1.0 and "propulsion.kburn2" not in scn.explicit


def test_an_override_that_disables_a_file_key_is_refused_naming_it(capsys):
    assert main(["fly", "headwind", "--mode", "batch", "--no-record",
                 "--set", "wind.profile=none"]) == 2
    _one_line_naming(capsys, "wind.direction", "wind.profile", "none")


def test_show_output_flies_again_as_it_is(tmp_path):
    """``rtsim show`` writes every key; those without effect commented out, with the
    reason, so its output is a scenario that resolves to the same values."""
    for name in builtin_names():
        for steering in ("predictive", "logarithmic", "exponential"):
            scn = load_scenario(name, [f"fsw.steering={steering}"])
            f = tmp_path / f"{name}-{steering}.toml"
            f.write_text(scn.to_toml())
            again = load_scenario(str(f))
            assert again.values == scn.values, (name, steering)
            for key, why in scn.inactive().items():
                assert f"# {key.split('.')[-1]} = " in f.read_text() and "has no effect" in why


# ------------------------------------------------------------------ what must keep resolving
def test_builtins_campaign_and_montecarlo_resolve_without_refusal():
    from rt_sim.studies.dispersions import load_dispersions
    from rt_sim.studies.draws import mc_scenario
    from rt_sim.studies.thesis_tables import all_tables
    for name in builtin_names():
        for steering in ("predictive", "logarithmic", "exponential"):
            load_scenario(name, [f"fsw.steering={steering}"])
    cases = [c for tab in all_tables() for row in tab.rows for c in row.cases.values()]
    assert len(cases) > 100
    for case in cases:
        case.scenario_obj()
    from rt_sim.studies.dispersions import default_dispersions_path
    thesis_set = default_dispersions_path().with_name("dispersions_thesis.toml")
    stress_set = default_dispersions_path().with_name("dispersions_stress.toml")
    for dset, winds in ((load_dispersions(stress_set), ("model",)),
                        (load_dispersions(thesis_set), ("none", "thesis99"))):
        profiles = set()
        for base in ("nominal", "headwind", "thrust110", "gradient10"):
            for steering in ("predictive", "logarithmic"):
                for index in range(25):
                    scn = mc_scenario(base, 3, index, dset, steering=steering)
                    profiles.add((scn["propulsion.profile"], scn["wind.profile"]))
        # the draws reach every profile pairing, including no wind on a windy base (the
        # thesis's set; the default's wind is the model's in every run)
        assert profiles == {(p, w) for p in ("scaled", "gradient") for w in winds}
    # the program's set (the default) on every base: the data load and its sounding
    for base in ("nominal", "headwind", "thrust110", "gradient10", "sawtooth"):
        for index in range(10):
            scn = mc_scenario(base, 3, index, load_dispersions(), steering="predictive")
            assert scn["mission.load"] == "vehicle" and scn["mission.sounding"] == "measured"


def test_montecarlo_refuses_a_dispersion_without_effect(tmp_path, capsys):
    bad = tmp_path / "d.toml"
    bad.write_text('[wind.profile]\ndist = "choice"\nvalues = ["none", "thesis99"]\n'
                   '[wind.scale]\ndist = "uniform"\nmin = 0.0\nmax = 1.0\n')
    argv = ["montecarlo", "--runs", "2", "--seed", "1", "--scheduler", "inprocess",
            "--no-progress", "--dispersions", str(bad), "--out", str(tmp_path / "o")]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err == ('rtsim: error: dispersion wind.scale: has no effect unless wind.profile is '
                   '"thesis99" or "model", which the draws of wind.profile can miss: add when = '
                   '{ "wind.profile" = "thesis99" }')
    bad.write_text('[propulsion.kburn2]\ndist = "uniform"\nmin = 0.9\nmax = 1.1\n')
    assert main(argv) == 2
    assert capsys.readouterr().err.strip() == (
        'rtsim: error: dispersion propulsion.kburn2: has no effect unless propulsion.profile '
        '= "scaled" (the base scenario has "nominal")')
    assert main([*argv[:-2], "--scenario", "thrust110", "--out", str(tmp_path / "o")]) == 0


def test_a_set_the_draws_would_override_is_refused(tmp_path, capsys):
    """``--set`` of a key the dispersion file draws in every run would change nothing (the
    draw wins): refused in one line, before any run, naming the key and the file, for a
    campaign and for one run re-flown. A key drawn only ``when`` its condition holds keeps
    the setting in the other runs and flies."""
    disp = tmp_path / "d.toml"
    disp.write_text('[aero.ca_scale]\ndist = "uniform"\nmin = 0.95\nmax = 1.05\n'
                    '[propulsion.profile]\ndist = "choice"\nvalues = ["nominal", "scaled"]\n'
                    '[aero.cn_alpha_scale]\ndist = "uniform"\nmin = 0.95\nmax = 1.05\n'
                    'when = { "propulsion.profile" = "scaled" }\n')
    out = tmp_path / "o"
    base = ["montecarlo", "--runs", "2", "--seed", "1", "--scheduler", "inprocess",
            "--no-progress", "--dispersions", str(disp), "--out", str(out)]
    want = (f"rtsim: error: --set aero.ca_scale: the dispersion file ({disp}) draws it in every "
            "run, and the draw wins; change it in a copy of the file (--dispersions PATH)")
    assert main([*base, "--set", "aero.ca_scale=1.1"]) == 2
    assert capsys.readouterr().err.strip() == want
    assert not out.exists()
    assert main(["fly", "nominal", "--mode", "batch", "--no-record", "--montecarlo",
                 f"1:0:{disp}", "--set", "aero.ca_scale=1.1"]) == 2
    assert capsys.readouterr().err.strip() == want
    # a run's --set is judged on the run: the program's set draws the sounding (the base
    # scenario has none), and its levels in every run
    assert main(["fly", "nominal", "--mode", "batch", "--no-record", "--montecarlo", "11:3",
                 "--set", "mission.sounding_step_ft=1000"]) == 2
    assert capsys.readouterr().err.strip().startswith(
        "rtsim: error: --set mission.sounding_step_ft: the dispersion file (")
    assert main([*base, "--set", "aero.cn_alpha_scale=1.02"]) == 0


def test_montecarlo_noise_seed_only_where_there_is_noise():
    from rt_sim.studies.dispersions import parse_dispersions
    from rt_sim.studies.draws import mc_scenario, noise_seed
    quiet = parse_dispersions({"launch": {"angle_deg": {"dist": "uniform", "min": 80.0,
                                                           "max": 100.0}}})
    scn = mc_scenario("nominal", 4, 2, quiet)
    assert scn["seed"] == 0 and "seed" not in scn.explicit
    noisy = mc_scenario("nominal", 4, 2, quiet, ["sensors.noise=realistic"])
    assert noisy["seed"] == noise_seed(4, 2)


def test_fsw_process_options_are_not_refused():
    """The plant passes every fsw option to ``python -m flight_sw`` (predictive-only ones
    under logarithmic steering too); that side does not refuse them."""
    from flight_sw.config import FswConfig
    from flight_sw.options import parse_assignment
    from rt_sim.run.fsw_process import fsw_command as _fsw_command
    scn = load_scenario("nominal", ["fsw.steering=logarithmic"])
    argv = _fsw_command("builtin", scn, "r1", "tcp/127.0.0.1:1", "id")
    sets = [argv[i + 1] for i, a in enumerate(argv) if a == "--set"]
    assert any(s.startswith("fsw.nsteer=") for s in sets)
    cfg = FswConfig.from_options(dict(parse_assignment(s) for s in sets))
    assert cfg.steering == "logarithmic"


def test_golden_scenarios_fly_as_user_files():
    """A golden's scenario.toml (rtsim's own to_toml) resolves with the check on, to the
    values the regression flies it with."""
    import tomllib

    from flight_sw.options import flatten, validate
    from rt_sim.studies.regress import GOLDEN_RUNS
    files = sorted((ROOT / "recordings" / "golden").glob("*/scenario.toml"))
    assert [f.parent.name for f in files] == sorted(name for name, _, _ in GOLDEN_RUNS)
    for f in files:
        text = f.read_text()
        assert load_scenario(str(f)).values == validate(SCHEMA, flatten(tomllib.loads(text)))


def test_an_override_without_effect_is_refused_by_with_overrides_too():
    """Campaigns and Monte Carlo add their keys with Scenario.with_overrides: the same rule."""
    base = load_scenario("nominal")
    with pytest.raises(OptionError, match=r"propulsion.kburn2: has no effect unless "
                                          r"propulsion.profile = \"scaled\""):
        base.with_overrides({"propulsion.kburn2": 0.9})
    scaled = base.with_overrides({"propulsion.profile": "scaled", "propulsion.kburn2": 0.9})
    assert scaled["propulsion.kburn2"] == 0.9


@pytest.mark.parametrize("flag,value", [("--viewer-wait", "-1"), ("--viewer-settle", "nan"),
                                        ("--viewer-wait", "1e9")])
def test_a_viewer_hold_out_of_range_is_refused(flag, value, capsys):
    """The clock's hold for a live viewer (--viewer-wait, --viewer-settle): 0-3600 s, else one
    line naming the flag, exit 2, before anything flies."""
    assert main(["fly", "nominal", "--mode", "batch", "--no-record", flag, value]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and flag in err and "0-3600 s" in err
