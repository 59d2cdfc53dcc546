"""Shared fixtures: batch flights are cached per test session (each costs ~0.3 s); the
prerequisite check that skips a test locally but fails it in CI."""
import functools
import os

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


def in_ci() -> bool:
    """``CI=true`` (or 1/yes) in the environment, as CI services set it."""
    return os.environ.get("CI", "").strip().lower() in ("true", "1", "yes")


def require_tool(ok: bool, what: str) -> None:
    """Skip the test when a prerequisite (a browser, openssl) is missing; under CI=true fail
    it instead, with ``what`` as the message: a CI run that skipped the browser or security
    tests would pass without having checked them."""
    if ok:
        return
    if in_ci():
        pytest.fail(f"{what}; CI=true: a missing prerequisite fails the run instead of "
                    "skipping the test", pytrace=False)
    pytest.skip(what)


@pytest.fixture(scope="session")
def require():
    """``require(ok, what)``: see ``require_tool``."""
    return require_tool
