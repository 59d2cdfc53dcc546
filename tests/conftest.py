"""Shared fixtures: batch flights are cached per test session (each costs ~0.3 s)."""
import functools

import pytest

from rt_sim.run.flight import fly_batch
from rt_sim.scenario import load_scenario


@functools.lru_cache(maxsize=None)
def _flight(name: str, sets: tuple[str, ...]):
    return fly_batch(load_scenario(name, list(sets)))


@pytest.fixture(scope="session")
def flight():
    """flight(name, *sets) -> FlightRecord, flown once per session."""
    return lambda name, *sets: _flight(name, tuple(sets))
