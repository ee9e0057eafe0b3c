"""Fixtures of the simulation tests: one simulated Romeo per preset, shared by a module."""

import pytest

from app.robot.sim import SimConfig, SimRobot


@pytest.fixture(scope="module")
def maze_sim():
    """Romeo holding the tray (maze preset), seed 0."""
    sim = SimRobot(SimConfig(seed=0, preset="maze"))
    yield sim
    sim.shutdown()


@pytest.fixture
def fresh_maze_sim():
    """A new maze-preset simulation for a test that changes it."""
    sim = SimRobot(SimConfig(seed=0, preset="maze"))
    yield sim
    sim.shutdown()


@pytest.fixture(scope="module")
def grasp_sim():
    """Romeo with free arms (grasp preset), seed 0."""
    sim = SimRobot(SimConfig(seed=0, preset="grasp"))
    yield sim
    sim.shutdown()
