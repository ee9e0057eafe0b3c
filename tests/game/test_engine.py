import threading
import time

import numpy as np
import pinocchio as pin
import pytest

from game.engine import GameEngine, tMm_FLAT, tilted_pose
from game.errors import GameError
from game.gravity import G, Tilt
from game.level import cell_to_maze, parse_level
from tests.game.test_physics import HOLE_ROW

TOWARD_GOAL = tilted_pose(Tilt(0.0, -0.05))  # rolls toward +x


def test_flat_tray_leaves_the_ball_at_the_start():
    level = parse_level(HOLE_ROW)
    engine = GameEngine(level)
    state = engine.step(1.0)
    np.testing.assert_allclose(state.ball_m, cell_to_maze(level, level.start))
    np.testing.assert_allclose(state.g_m, [0.0, 0.0, G], atol=1e-12)
    assert state.status == "playing" and [e.kind for e in state.events] == ["start"]


def test_engine_uses_the_latest_pose_stamped_no_later_than_its_time():
    engine = GameEngine(parse_level(HOLE_ROW))
    engine.set_tray_pose(0.5, TOWARD_GOAL)
    engine.set_tray_pose(0.0, tMm_FLAT)  # out of order: kept sorted by stamp
    s = engine.step(0.5)
    assert s.ball_v_m[0] == 0.0  # the tilt stamped 0.5 s is not used before 0.5 s
    s = engine.step(0.1)
    assert s.ball_v_m[0] > 0.0
    assert s.g_m[0] > 0


def test_falling_in_a_hole_is_counted_and_the_level_restarts():
    level = parse_level(HOLE_ROW)  # S, floor, hole, floor, goal along row 2
    engine = GameEngine(level)
    engine.set_tray_pose(0.0, TOWARD_GOAL)
    state = engine.step(0.6)
    assert state.falls >= 1
    falls = [e for e in state.events if e.kind == "fall"]
    assert len(falls) == state.falls and falls[0].elapsed > 0
    assert state.status == "playing"


def test_reaching_the_goal_ends_the_level_and_records_the_time():
    level = parse_level(HOLE_ROW.replace("#S.O.G#", "#S...G#"))
    engine = GameEngine(level)
    engine.set_tray_pose(0.0, TOWARD_GOAL)
    state = engine.step(5.0)
    assert state.status == "won"
    goal = state.events[-1]
    assert goal.kind == "goal" and 0 < goal.elapsed < 5.0
    # From rest at the start's centre to the goal cell's edge (3.5 cells of 20 mm) at
    # a = (5/7)·g·(sin θ − μ_rr·cos θ): t = √(2d/a) ≈ 0.67 s
    a = 5 / 7 * G * (np.sin(0.05) - 0.005 * np.cos(0.05))
    assert goal.elapsed == pytest.approx(np.sqrt(2 * 3.5 * 0.02 / a), rel=0.02)
    later = engine.step(1.0)
    assert later.elapsed == goal.elapsed and np.array_equal(later.ball_m, state.ball_m)


def test_synchronous_stepping_is_deterministic():
    level = parse_level(HOLE_ROW)
    runs = []
    for _ in range(2):
        engine = GameEngine(level)
        for k in range(50):
            engine.set_tray_pose(k * 0.02, tilted_pose(Tilt(0.03 * np.sin(k / 5), -0.04 * np.cos(k / 7))))
            engine.step(0.02)
        runs.append(engine.state())
    np.testing.assert_array_equal(runs[0].ball_m, runs[1].ball_m)
    assert runs[0].events == runs[1].events


def test_step_sizes_do_not_change_the_result():
    level = parse_level(HOLE_ROW)
    a, b = GameEngine(level), GameEngine(level)
    for e in (a, b):
        e.set_tray_pose(0.0, tilted_pose(Tilt(0.02, -0.03)))
    for _ in range(100):
        a.step(0.01)
    b.step(1.0)
    np.testing.assert_allclose(a.state().ball_m, b.state().ball_m, atol=1e-12)
    assert a.time == pytest.approx(b.time)


def test_restart_puts_everything_back():
    level = parse_level(HOLE_ROW)
    engine = GameEngine(level)
    engine.set_tray_pose(0.0, TOWARD_GOAL)
    engine.step(1.0)
    engine.restart()
    state = engine.state()
    assert (state.status, state.falls, state.events) == ("ready", 0, ())
    np.testing.assert_allclose(state.ball_m, cell_to_maze(level, level.start))


def test_engine_accepts_a_pinocchio_pose():
    engine = GameEngine(parse_level(HOLE_ROW))
    engine.set_tray_pose(0.0, pin.SE3(TOWARD_GOAL))
    assert engine.step(0.2).ball_v_m[0] > 0


def test_a_bad_tray_pose_is_refused():
    engine = GameEngine(parse_level(HOLE_ROW))
    with pytest.raises(GameError, match="rotation"):
        engine.set_tray_pose(0.0, 3 * np.eye(4))
    with pytest.raises(GameError, match="stamp"):
        engine.set_tray_pose(np.nan, tMm_FLAT)
    with pytest.raises(GameError, match="dt"):
        engine.step(-1.0)


class SimClock:
    """A simulation clock that another thread advances."""

    def __init__(self):
        self.t = 10.0
        self.lock = threading.Lock()

    def __call__(self) -> float:
        with self.lock:
            return self.t

    def advance(self, dt: float) -> None:
        with self.lock:
            self.t += dt


def test_engine_thread_keeps_up_with_the_simulation_clock():
    level = parse_level(HOLE_ROW.replace("#S.O.G#", "#S...G#"))
    engine = GameEngine(level)
    clock = SimClock()
    engine.set_tray_pose(10.0, TOWARD_GOAL)
    with engine.start(clock) as handle:
        for _ in range(40):
            clock.advance(0.05)
            time.sleep(0.005)
        deadline = time.monotonic() + 5.0
        while engine.time < clock() - engine.physics.config.dt and time.monotonic() < deadline:
            time.sleep(0.01)
        assert handle.running
    assert not handle.running
    state = engine.state()
    assert state.stamp == pytest.approx(12.0, abs=2 * engine.physics.config.dt)
    assert state.status == "won" and state.events[0].stamp == pytest.approx(10.0)


def test_desired_tray_pose_tilts_the_picture_about_the_maze_centre():
    from game.engine import desired_tray_pose
    from game.gravity import gravity_in_maze

    tMo0 = tMm_FLAT.copy()
    oMm = np.eye(4)
    oMm[:2, 3] = (0.02, -0.01)
    tilt = Tilt(0.2, -0.1)
    tMod = desired_tray_pose(tMo0, tilt, oMm, level=False)
    tMmd = tMod @ oMm
    np.testing.assert_allclose(tMmd[:3, 3], (tMo0 @ oMm)[:3, 3], atol=1e-12)  # the maze centre stays put
    np.testing.assert_allclose(gravity_in_maze(tMmd), gravity_in_maze(tilted_pose(tilt)), atol=1e-12)


def test_desired_tray_pose_is_built_on_the_levelled_start_pose():
    from game.engine import desired_tray_pose
    from game.gravity import gravity_from_tilt, gravity_in_maze

    unlevel = tilted_pose(Tilt(0.03, -0.02))  # a measured start pose, 2° off level
    unlevel[:3, 3] += (0.01, 0.02, 0.0)
    for tilt in (Tilt(0.0, 0.0), Tilt(0.1, -0.05)):
        tMod = desired_tray_pose(unlevel, tilt)
        np.testing.assert_allclose(gravity_in_maze(tMod), gravity_from_tilt(tilt), atol=1e-12)
        np.testing.assert_allclose(tMod[:3, 3], unlevel[:3, 3], atol=1e-12)
    # The heading (x of m seen from above) is kept.
    x_t = unlevel[:3, 0]
    x_d = desired_tray_pose(unlevel, Tilt(0.0, 0.0))[:3, 0]
    assert x_t[0] * x_d[1] - x_t[1] * x_d[0] == pytest.approx(0.0, abs=1e-12) and x_t[:2] @ x_d[:2] > 0


def test_producer_thread_feeding_poses_while_the_engine_thread_runs():
    level = parse_level(HOLE_ROW.replace("#S.O.G#", "#S...G#"))
    engine = GameEngine(level)
    clock = SimClock()
    errors = []

    def produce():
        try:
            for k in range(200):
                engine.set_tray_pose(clock(), tilted_pose(Tilt(0.0, -0.02 - 0.0001 * k)))
                clock.advance(0.01)
                time.sleep(0.001)
        except Exception as exc:  # pragma: no cover - reported below
            errors.append(exc)

    with engine.start(clock):
        producer = threading.Thread(target=produce)
        producer.start()
        producer.join()
        deadline = time.monotonic() + 5.0
        while engine.time < clock() - engine.physics.config.dt and time.monotonic() < deadline:
            time.sleep(0.01)
    assert not errors
    state = engine.state()
    assert state.status == "won" and state.falls == 0
