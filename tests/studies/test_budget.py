"""The one-at-a-time error budget (rt_sim/studies/budget.py, ``rtsim budget``)."""
import tomllib

import pytest

from rt_sim.studies.budget import budget_markdown, data_load, extras_for, range_ends, run_budget
from rt_sim.studies.dispersions import default_dispersions_path, load_dispersions, parse_dispersions

SMALL = """
[mass.dry_scale]
dist = "truncnormal"
mean = 1.0
std = 0.00333
min = 0.99
max = 1.01

[propulsion.profile]
dist = "choice"
values = ["scaled", "gradient"]

[propulsion.kburn2]
dist = "normal"
mean = 1.0
std = 0.0333
when = { "propulsion.profile" = "scaled" }

[propulsion.shape_pct]
dist = "constant"
value = 1.0

[propulsion.shape_seed]
dist = "uniform"
min = 0
max = 1000

[actuator.wn_scale]
dist = "uniform"
min = 0.9
max = 1.1
"""


def _by_key(dset):
    return {d.key: d for d in dset.dispersions}


def test_each_dispersion_is_flown_at_the_ends_of_its_range_with_what_it_needs():
    d = _by_key(load_dispersions())
    assert range_ends(d["mass.dry_scale"]) == (0.99, 1.01)           # truncnormal: its bounds
    assert range_ends(d["wind.gust_fps"]) == (0.0, 30.0)             # uniform
    assert range_ends(d["wind.profile"]) is None                     # constant: not a row
    small = _by_key(parse_dispersions(tomllib.loads(SMALL)))
    lo, hi = range_ends(small["propulsion.kburn2"])                  # normal: mean +- 3 std
    assert (lo, hi) == (pytest.approx(0.9001), pytest.approx(1.0999))
    dset = load_dispersions()
    # a when condition (the stress set's thrust cases); the constant the key's effect depends
    # on; a seeded process's section
    stress = load_dispersions(default_dispersions_path().with_name("dispersions_stress.toml"))
    assert extras_for(_by_key(stress)["propulsion.kburn2"], stress) == {
        "propulsion.profile": "scaled"}
    # every row flies with the program's data load and its sounding, the sounding's change by
    # launch time at 0 but in its own row's flights
    load = data_load(dset)
    assert load["mission.load"] == "vehicle" and load["mission.residual_sigma_pct"] == 0.3
    assert load["mission.sounding"] == "measured" and load["mission.sounding_pressure"] == \
        "measured" and load["mission.sounding_change"] == 0.0
    change = extras_for(d["mission.sounding_seed"], dset)
    assert change == {**load, "mission.sounding_change": 0.15}
    assert extras_for(d["wind.gust_fps"], dset) == {**load, "wind.profile": "model"}
    assert extras_for(d["propulsion.shape_seed"], dset) == {
        **load, "propulsion.shape_pct": 0.3, "propulsion.shape_tau_s": 4.0}
    assert extras_for(d["mass.dry_scale"], dset) == load
    # a key of the sounding whose condition has one of its own: the sounding's pressure
    # error flies with the pressure and, for that, the sounding, both of the data load
    assert extras_for(d["mission.sounding_pressure_error_pct"], dset) == load
    text = SMALL + "".join(f'\n[{k}]\ndist = "constant"\nvalue = "measured"\n' for k in (
        "mission.sounding", "mission.sounding_pressure")) + (
        '\n[mission.sounding_pressure_error_pct]\ndist = "uniform"\nmin = -0.5\nmax = 0.5\n')
    small = parse_dispersions(tomllib.loads(text), "small")
    assert extras_for(_by_key(small)["mission.sounding_pressure_error_pct"], small) == {
        "mission.sounding": "measured", "mission.sounding_pressure": "measured",
        "mission.sounding_change": 0.0}
    assert data_load(stress) == {}


def test_a_budget_flies_each_key_alone_against_its_own_reference():
    b = run_budget(parse_dispersions(tomllib.loads(SMALL), "small"), seeds=2)
    rows = {r.key: r for r in b.rows}
    assert set(rows) == {"mass.dry_scale", "propulsion.kburn2", "propulsion.shape_seed",
                         "actuator.wn_scale"}
    assert {k for k, _ in b.skipped} == {"propulsion.profile", "propulsion.shape_pct"}
    dry = rows["mass.dry_scale"]
    lo, hi = (f.q_err_psf - dry.reference.q_err_psf for f in dry.flights)
    # a heavier burnout mass than the flight software's lands high, a lighter one low, and
    # about as much (thrust and Isp are unchanged: only the mass bookkeeping is off)
    assert lo < -5.0 and hi > 5.0 and abs(lo + hi) < 0.3 * abs(hi - lo)
    assert dry.worst_dq_psf == pytest.approx(max(abs(lo), abs(hi)))
    # KBURN2 flies the scaled profile, its reference too (the base's KBURN2 of 1)
    kb = rows["propulsion.kburn2"]
    assert dict(kb.reference.values) == {"propulsion.profile": "scaled"}
    assert [dict(f.values)["propulsion.kburn2"] for f in kb.flights] == \
        [pytest.approx(0.9001), pytest.approx(1.0999)]
    # a seeded process: its reference is the flight without it, each seed flies with it on
    sh = rows["propulsion.shape_seed"]
    assert sh.kind == "seeds" and dict(sh.reference.values) == {}
    assert [dict(f.values)["propulsion.shape_seed"] for f in sh.flights] == [0, 1]
    assert all(dict(f.values)["propulsion.shape_pct"] == 1.0 for f in sh.flights)
    assert sh.worst_dq_psf > 1.0
    # the actuator's bandwidth barely moves Q at burnout
    assert rows["actuator.wn_scale"].worst_dq_psf < 0.5
    assert b.rss_psf == pytest.approx(sum(r.worst_dq_psf ** 2 for r in b.rows) ** 0.5)
    text = budget_markdown(b)
    assert text.index("`mass.dry_scale`") < text.index("`actuator.wn_scale`")   # worst first
    assert f"**{b.rss_psf:.1f} psf**" in text


def test_cli_budget(tmp_path, capsys):
    from rt_sim.cli.main import main
    path = tmp_path / "d.toml"
    path.write_text(SMALL.split("[propulsion.profile]")[0])      # the dry mass alone
    assert main(["budget", "--dispersions", str(path), "--out", str(tmp_path / "b")]) == 0
    text = (tmp_path / "b" / "budget.md").read_text()
    assert "`mass.dry_scale`" in text and text in capsys.readouterr().out
    assert main(["budget", "--seeds", "0", "--out", str(tmp_path / "b")]) == 2
    assert "--seeds 0" in capsys.readouterr().err


def _numbers(b):
    return [(r.key, r.kind, r.extras, r.reference, r.flights) for r in b.rows]


def test_a_budget_on_dask_gives_the_serial_numbers():
    """Issue 31 item 6: the same rows, flights and numbers on the embedded Dask cluster as
    serially; each distinct flight is flown once (the rows share their reference)."""
    from rt_sim.studies.budget import distinct_flights, plan_budget
    from rt_sim.studies.distributed import Engine
    dset = parse_dispersions(tomllib.loads(SMALL), "small")
    planned, _skipped = plan_budget(dset, seeds=2)
    todo = distinct_flights(planned)
    # dry mass, actuator (2 each) and their shared reference (the bare base: it is also the
    # shape's), KBURN2's 2 and its own reference, the shape's 2 seeds
    assert len(todo) == 2 + 2 + 1 + 2 + 1 + 2 == len(set(todo))
    serial = run_budget(dset, seeds=2)
    with Engine(None, n_workers=2, progress=False) as engine:
        dask = run_budget(dset, seeds=2, engine=engine)
    assert dask.engine.startswith("embedded local cluster tcp://127.0.0.1:")
    assert serial.engine == "in process (serial)"
    assert serial.flights == dask.flights == len(todo)
    assert _numbers(dask) == _numbers(serial) and dask.skipped == serial.skipped
    assert budget_markdown(dask) == budget_markdown(serial)


def test_cli_budget_engine_options(tmp_path, capsys):
    from rt_sim.cli.main import main
    path = tmp_path / "d.toml"
    path.write_text(SMALL.split("[propulsion.profile]")[0])      # the dry mass alone
    out = tmp_path / "b"
    assert main(["budget", "--dispersions", str(path), "--out", str(out), "--scheduler",
                 "inprocess", "--no-progress"]) == 0
    cap = capsys.readouterr()
    assert "3 flights in " in cap.out and "on in process (serial)" in cap.out
    assert main(["budget", "--dispersions", str(path), "--out", str(out), "--scheduler",
                 "0.0.0.0:8786"]) == 2
    assert "--scheduler '0.0.0.0:8786'" in capsys.readouterr().err
    assert main(["budget", "--dispersions", str(path), "--out", str(out), "--workers",
                 "0"]) == 2
    assert "--workers 0" in capsys.readouterr().err
