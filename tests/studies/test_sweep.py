"""The off-matrix sweep (rt_sim/studies/sweep.py): every thrust profile x launch angle x wind
once, each flight the scenario it names."""
import itertools

from rt_sim.scenario import builtin_names, load_scenario
from rt_sim.studies import sweep
from rt_sim.studies.thesis_tables import WINDS


def test_the_sweep_is_the_whole_grid_once():
    flights = sweep.sweep_flights()
    grid = set(itertools.product(sweep.THRUST_PROFILES, sweep.LAUNCH_ANGLES_DEG, WINDS))
    assert {(f.thrust, f.launch_deg, f.wind) for f in flights} == grid
    assert len(flights) == len(grid)


def test_each_flight_flies_what_it_names():
    assert set(sweep.THRUST_PROFILES) <= set(builtin_names())
    f = sweep.SweepFlight("thrust110", 62.0, "head")
    scn = load_scenario(f.thrust, f.overrides({"fsw.launch_maneuver": "vertical"}))
    assert scn["launch.angle_deg"] == 62.0
    assert scn["wind.profile"] == "thesis99" and scn["wind.direction"] == "head"
    assert scn["fsw.launch_maneuver"] == "vertical"
    assert scn["propulsion.kburn2"] == load_scenario("thrust110")["propulsion.kburn2"]
    calm = load_scenario("nominal", sweep.SweepFlight("nominal", 90.0, "none").overrides({}))
    assert calm["wind.profile"] == load_scenario("nominal")["wind.profile"]


def test_a_set_is_typed_as_rtsim_fly_types_it_and_a_bad_one_refused(capsys):
    """``--set fsw.nsteer=12`` is the integer 12 (not the string, which every flight would
    refuse); a bad key is one line and exit status 2, before anything flies."""
    assert sweep.main(["--set", "fsw.nsteer=banana"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "fsw.nsteer" in err[0]
    assert sweep.main(["--set", "fsw.no_such_key=1"]) == 2
    assert "fsw.no_such_key" in capsys.readouterr().err
    f = sweep.SweepFlight("nominal", 90.0, "none")
    from flight_sw.options import parse_assignment
    scn = load_scenario(f.thrust, f.overrides(dict([parse_assignment("fsw.nsteer=12")])))
    assert scn["fsw.nsteer"] == 12
