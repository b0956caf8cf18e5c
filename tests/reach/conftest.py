"""Shared small reach maps (serial executor: no process start-up in the fast tests)."""

import pytest

from foilpath.campaign.executors import SerialExecutor
from foilpath.reach import reach_map
from foilpath.scenario import build, load_scenario


@pytest.fixture(scope="session")
def nominal_setup():
    return build(load_scenario("paper-nominal"))


@pytest.fixture(scope="session")
def nominal_map(nominal_setup):
    """7 x 7 positions x 4 headings at the scenario's altitude (152.4 m) on flat ground."""
    return reach_map(nominal_setup, grid=7, headings=4, executor=SerialExecutor())


@pytest.fixture(scope="session")
def decision_map(nominal_setup):
    """5 x 5 positions (600 m square) x 3 headings x 4 altitudes."""
    return reach_map(nominal_setup, grid=5, headings=3, altitudes=[100.0, 120.0, 152.4, 250.0],
                     half_width_m=300.0, executor=SerialExecutor())
