"""Issue 18: the typed flight summary (rt_sim/run/summary.py ``FlightSummary``).

Its fields cover every key a batch, a lockstep and a faulted flight write with
``rtsim fly --summary``; it reads as a read-only mapping over its present fields; ``as_dict()``
is the JSON, strictly."""
import dataclasses
import json
import math

import pytest

from rt_sim import strict_json
from rt_sim.cli import main as cli
from rt_sim.run.summary import Fault, FlightSummary

FIELDS = {f.name for f in dataclasses.fields(FlightSummary)}
# no flight below produces these: Ctrl-C, an external flight software, a recorded linked flight
# (door, second_writer: only behind an open door, tests/links/test_hostile_peer.py)
# (fsw_scheduling: realtime only)
NOT_FLOWN_HERE = {"interrupted", "fsw", "recording", "door", "second_writer", "fsw_scheduling",
                  "after_run_messages",   # a peer after the run (tests/links/test_closed_door.py)
                  "viewer_start"}   # the last: a live viewer (tests/record/test_viewer.py)


def _no_constants(name):
    raise ValueError(f"not strict JSON: {name}")


def _strict_loads(text: str):
    return json.loads(text, parse_constant=_no_constants)


def _fly_cli(tmp_path, monkeypatch, name, argv):
    """``rtsim fly ... --summary``: (the FlightSummary of the flight, the JSON it wrote)."""
    flown = []
    real = cli.fly_scenario

    def spy(*args, **kwargs):
        rec = real(*args, **kwargs)
        flown.append(rec)
        return rec
    monkeypatch.setattr(cli, "fly_scenario", spy)
    path = tmp_path / f"{name}.json"
    cli.main(["fly", "nominal", "--no-record", *argv, "--summary", str(path)])
    assert len(flown) == 1
    return flown[0].summary, _strict_loads(path.read_text())


CLI_FLIGHTS = {
    "batch": ["--mode", "batch"],
    "lockstep": ["--mode", "lockstep"],
    "fault": ["--mode", "lockstep", "--set", "fault.kill_fsw_at_s=1", "--set", "run.stop_s=2",
              "--set", "fault.fsw_loss=abort"],
    "impact": ["--mode", "batch", "--set", "launch.angle_deg=170"],     # into the ground
    "overload": ["--mode", "batch", "--set", "launch.angle_deg=20", "--set", "run.stop_s=10"],
    # a sounding the flight software's check finds reversed (flight_sw/sounding_check.py)
    "sounding": ["--mode", "batch", "--set", "fsw.wind_dol=thesis99", "--set",
                 "wind.profile=thesis99", "--set", "wind.direction=tail"],
}


@pytest.fixture(scope="module")
def cli_flights(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    try:
        return {name: _fly_cli(tmp_path_factory.mktemp(name), mp, name, argv)
                for name, argv in CLI_FLIGHTS.items()}
    finally:
        mp.undo()


@pytest.mark.parametrize("name", sorted(CLI_FLIGHTS))
def test_fields_cover_every_key_the_cli_writes(cli_flights, name):
    summ, written = cli_flights[name]
    assert isinstance(summ, FlightSummary)
    assert set(written) <= FIELDS
    assert set(summ.as_dict()) == set(written)
    assert strict_json.finite_or_null(summ.as_dict()) == written      # value for value
    assert _strict_loads(strict_json.dumps(summ, sort_keys=True)) == written


def test_the_flights_use_every_field_but_the_ones_they_cannot(cli_flights):
    seen = set().union(*(set(written) for _summ, written in cli_flights.values()))
    assert FIELDS - seen == NOT_FLOWN_HERE
    batch = cli_flights["batch"][1]
    assert "run_id" not in batch and "fault" not in batch and "t_reached_s" not in batch
    summ, fault = cli_flights["fault"]
    assert fault["outcome"] == "aborted" and fault["aborted"] is True
    assert set(fault["fault"]) == {"reason", "frame", "t_s", "policy"}
    assert isinstance(summ.fault, Fault) and summ["fault"] == summ.fault.as_dict()
    assert "q_err_psf" not in fault and fault["t_reached_s"] == pytest.approx(1.0)


def _summary(**kw) -> FlightSummary:
    kw = {"wall_s": 0.5, "realtime_factor": 10.0, "frames": 500, "late_commands": 0, **kw}
    return FlightSummary(scenario="nominal", steering="predictive", mode="batch", **kw)


def test_optional_fields_are_absent_when_none():
    s = _summary(t_reached_s=5.0)
    s.decide_outcome(None)
    for key in ("fault", "interrupted", "aborted", "q_err_psf", "t_burnout_s", "run_id",
                "rtt_us", "fsw_exit_status", "recording"):
        assert key not in s and s.get(key) is None
        with pytest.raises(KeyError):
            s[key]
    assert list(s) == ["scenario", "steering", "mode", "wall_s", "realtime_factor", "frames",
                       "late_commands", "t_reached_s", "outcome"]
    assert len(s) == 9 and dict(s) == s.as_dict() and s == dict(s)
    assert s["outcome"] == "ok" and s.outcome == "ok"
    with pytest.raises(KeyError):
        s["not_a_field"]
    with pytest.raises(KeyError):
        s["as_dict"]                               # methods are no keys


def test_the_fault_reads_as_a_dict_and_decides_the_outcome():
    s = _summary(fault=Fault("flight software lost (liveliness)", 100, 1.0, "hold"))
    assert s.decide_outcome(0) == "fault"
    assert "fault" in s
    assert s["fault"] == {"reason": "flight software lost (liveliness)", "frame": 100,
                          "t_s": 1.0, "policy": "hold"}
    assert list(s["fault"]) == ["reason", "frame", "t_s", "policy"]
    assert Fault.of(s["fault"]) == s.fault
    s.aborted = True
    assert s.decide_outcome(0) == "aborted"
    s.interrupted = True
    assert s.decide_outcome(0) == "interrupted" and s["interrupted"] is True
    late = _summary(late_commands=3)
    assert late.decide_outcome(2) == "late" and late.decide_outcome(None) == "ok"


def test_as_dict_round_trips_through_strict_json():
    s = _summary(q_err_psf=-1.5, thrust_est_max_err_pct=math.nan,
                 fault=Fault("plant state not finite", 7, 0.08, "none"),
                 rtt_us={"p50": math.nan, "p99": math.nan, "max": math.nan},
                 dropped_frames={})
    s.realtime_factor = math.inf
    s.decide_outcome(None)
    d = s.as_dict()
    assert type(d) is dict and type(d["fault"]) is dict and d["rtt_us"] is not s.rtt_us
    text = strict_json.dumps(d, sort_keys=True)
    back = _strict_loads(text)
    assert back == strict_json.finite_or_null(d)
    assert back["thrust_est_max_err_pct"] is None and back["realtime_factor"] is None
    assert back["rtt_us"] == {"p50": None, "p99": None, "max": None}
    assert back["fault"] == {"reason": "plant state not finite", "frame": 7, "t_s": 0.08,
                             "policy": "none"}
    assert strict_json.dumps(s, sort_keys=True) == text          # the summary itself, too
    finite = _summary(q_err_psf=-1.5)
    finite.decide_outcome(None)
    assert _strict_loads(strict_json.dumps(finite)) == finite.as_dict()


def test_the_mapping_is_read_only():
    s = _summary()
    with pytest.raises(TypeError):
        s["q_err_psf"] = 1.0
    with pytest.raises(TypeError):
        s["frames"] = 1
    with pytest.raises(TypeError):
        del s["frames"]
    assert not hasattr(s, "update") and not hasattr(s, "pop")
    assert s["frames"] == 500


def test_nozzle_at_limit_counts_stops_and_full_rate_frames_on_either_axis():
    """A frame counts when the nozzle ends it on its 6 deg stop, or moved 40 deg/s for all of
    it (0.4 deg in 10 ms), pitch or yaw; 0.39 deg in a frame and 5.9 deg do not."""
    import math

    import numpy as np

    from rt_sim.plant import kernel as plant
    from rt_sim.run.metrics import nozzle_at_limit
    truth = np.zeros((6, plant.N_TRUTH))
    deg = math.radians
    truth[:, plant.T_NOZ_P] = [deg(5.5), deg(5.89), deg(5.9), deg(6.0), deg(6.0), -deg(6.0)]
    truth[:, plant.T_NOZ_Y] = [0.0, deg(0.4), deg(0.4), deg(0.4), deg(0.4), deg(0.4)]
    # frame 1: pitch 0.39 deg (no), yaw 0.4 deg (rate); 2: 5.9 deg, still (no); 3-5: stops
    assert nozzle_at_limit(truth).tolist() == [False, True, False, True, True, True]


def test_the_summary_counts_nozzle_limit_frames_after_the_launch_maneuver(flight):
    """Nominal flies clear of the nozzle's limits after 12 s; the head wind with the thesis's
    phase changes does not (issue 14's limit cycles). The count is of the truth's own frames,
    12 s to burnout."""
    import numpy as np

    from rt_sim.run.metrics import NOZZLE_LIMIT_FROM_S, nozzle_at_limit
    counts = {}
    for name, sets in (("nominal", ()), ("headwind", ("fsw.transitions=thesis",))):
        rec = flight(name, *sets)
        t = rec.truth_t_s
        steered = (t > NOZZLE_LIMIT_FROM_S + 1e-9) & (t <= rec.summary["t_burnout_s"] + 1e-9)
        counts[name] = rec.summary["nozzle_at_limit_frames"]
        assert counts[name] == int(np.count_nonzero(nozzle_at_limit(rec.truth)[steered]))
    assert counts["nominal"] == 0 < counts["headwind"], counts
