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
