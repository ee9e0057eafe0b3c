"""The closed loop: Romeo plays the maze in simulation, vision in the loop, with the paper's bias."""

import ast
from pathlib import Path

import pytest

from app.control.run import MazeRunConfig, default_level, run_maze
from app.robot.sim.grasp import SLIP_FORCE

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


@pytest.fixture(scope="module")
def paper_run():
    """The default level, paper bias, master/slave: stops at the goal."""
    return run_maze(MazeRunConfig(level=default_level(), bias="paper", seed=1, stop_when_won=True,
                                  max_sim_time_s=120.0))


def test_default_level_is_solved_with_the_paper_bias(paper_run):
    assert paper_run.failure is None
    assert paper_run.solved, paper_run
    assert paper_run.game_time_s < 120.0


def test_tray_reaches_the_start_pose_within_6mm_and_2deg(paper_run):
    assert paper_run.start_pose_error_mm is not None
    assert paper_run.start_pose_error_mm < 6.0
    assert paper_run.start_pose_error_deg < 2.0


def test_no_joint_reaches_a_limit(paper_run):
    assert paper_run.min_joint_limit_margin_rad > 0.0


def test_internal_force_stays_under_the_slip_limit(paper_run):
    assert not paper_run.tray_dropped
    assert paper_run.max_internal_force_n < SLIP_FORCE


def test_a_one_second_occlusion_is_survived():
    res = run_maze(MazeRunConfig(level=default_level(), bias="paper", seed=1, stop_when_won=True,
                                 max_sim_time_s=120.0, occlusion=(2.0, 1.0)))
    assert res.track_losses >= 1
    assert res.solved and not res.tray_dropped, res


def test_the_same_seed_gives_the_same_run():
    config = MazeRunConfig(level=default_level(), bias="paper", seed=7, max_sim_time_s=4.0, image_noise_std=2.0)
    a, b = run_maze(config).as_dict(), run_maze(config).as_dict()
    for key in ("wall_time_s", "setup_s", "loop_hz", "files"):
        a.pop(key), b.pop(key)
    assert a == b


def test_without_the_master_slave_coupling_the_tray_is_squeezed(paper_run):
    """The slave servoing its own hand (its believed kinematics) instead of eq. (16): the closed
    chain sees the calibration errors as internal force, and the tray slips."""
    res = run_maze(MazeRunConfig(level=default_level(), bias="paper", seed=1, scheme="independent",
                                 max_sim_time_s=20.0, stop_when_won=True))
    assert res.tray_dropped or res.max_internal_force_n > 3 * paper_run.max_internal_force_n, res


def test_the_controller_never_imports_the_simulator():
    """Vision in the loop: the control modules get images, encoders and the believed model only."""
    control = Path(__file__).resolve().parents[2] / "app" / "control"
    for name in ("maze_demo.py", "perception.py", "game_thread.py"):
        tree = ast.parse((control / name).read_text())
        imported = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
        imported |= {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
        assert not any(m.startswith(("app.robot.sim", "pybullet")) for m in imported), (name, imported)
