import numpy as np
import pytest

from game.engine import tilted_pose
from game.errors import GameError
from game.gravity import (
    G,
    ROLLING_FACTOR,
    Tilt,
    gravity_from_tilt,
    gravity_in_maze,
    tilt_for_acceleration,
    tilt_from_gravity,
    tilt_rotation,
    tRm_FLAT,
)


def test_flat_tray_has_gravity_along_the_maze_normal():
    np.testing.assert_allclose(gravity_in_maze(tRm_FLAT), [0.0, 0.0, G], atol=1e-12)


def test_flat_tray_frame_points_right_toward_romeo_and_down():
    x_m, y_m, z_m = tRm_FLAT.T
    np.testing.assert_array_equal(x_m, [0, -1, 0])  # Romeo's right: −y of the torso
    np.testing.assert_array_equal(y_m, [-1, 0, 0])  # toward Romeo: −x of the torso
    np.testing.assert_array_equal(z_m, [0, 0, -1])  # into the tray: down
    np.testing.assert_allclose(np.cross(x_m, y_m), z_m)


def test_positive_about_x_rolls_toward_plus_y_and_positive_about_y_toward_minus_x():
    assert gravity_from_tilt(Tilt(0.1, 0.0))[1] > 0
    assert gravity_from_tilt(Tilt(0.0, 0.1))[0] < 0
    np.testing.assert_allclose(gravity_from_tilt(Tilt(0.2, 0.0))[:2], [0.0, G * np.sin(0.2)], atol=1e-12)


def test_gravity_of_a_tilted_pose_matches_gravity_from_tilt(rng):
    for _ in range(20):
        tilt = Tilt(*rng.uniform(-0.4, 0.4, 2))
        np.testing.assert_allclose(gravity_in_maze(tilted_pose(tilt)), gravity_from_tilt(tilt), atol=1e-12)


def test_tilt_rotation_is_rx_then_ry():
    R = tilt_rotation(Tilt(0.3, 0.0)) @ tilt_rotation(Tilt(0.0, -0.2))
    np.testing.assert_allclose(tilt_rotation(Tilt(0.3, -0.2)), R, atol=1e-12)


def test_tilt_for_acceleration_inverts_gravity_from_tilt(rng):
    for _ in range(50):
        tilt = Tilt(*rng.uniform(-0.3, 0.3, 2))
        a = ROLLING_FACTOR * gravity_from_tilt(tilt)[:2]
        np.testing.assert_allclose(tilt_for_acceleration(a, limit=0.3), tilt, atol=1e-9)
        np.testing.assert_allclose(tilt_from_gravity(gravity_from_tilt(tilt)), tilt, atol=1e-9)


def test_tilt_for_acceleration_respects_the_limit():
    tilt = tilt_for_acceleration(np.array([50.0, -50.0]), limit=0.25)
    assert tilt == pytest.approx((-0.25, -0.25))  # +x needs −about_y, −y needs −about_x


def test_a_non_rotation_is_refused():
    with pytest.raises(GameError, match="rotation"):
        gravity_in_maze(2 * np.eye(3))
    with pytest.raises(GameError, match="shape"):
        gravity_in_maze(np.eye(2))
