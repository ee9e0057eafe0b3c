import numpy as np
import pinocchio as pin
import pytest

from game.errors import GameError
from game.level import cell_to_maze
from game.overlay import GOAL_BGR, HOLE_BGR, draw_maze, maze_to_image, wall_boxes
from servo.camera import CameraIntrinsics

CAM = CameraIntrinsics(px=342.643, py=342.729, u0=167.266, v0=122.068, width=320, height=240)
BLANK = np.full((240, 320, 3), 255, np.uint8)


def _looking_down(d: float = 0.4) -> np.ndarray:
    cMm = np.eye(4)
    cMm[2, 3] = d
    return cMm


def test_projected_corner_lands_at_the_pixel_the_intrinsics_predict(first_steps, rng):
    for _ in range(20):
        cMm = pin.SE3(pin.exp3(rng.normal(0, 0.4, 3)), np.array([0.0, 0.0, 0.4]) + rng.normal(0, 0.02, 3))
        x0, y0, _, _ = wall_boxes(first_steps)[0]
        corner_m = np.array([x0, y0, -0.01])  # a wall's top corner, 10 mm above the picture
        X_c = cMm.act(corner_m)
        expected = [CAM.u0 + CAM.px * X_c[0] / X_c[2], CAM.v0 + CAM.py * X_c[1] / X_c[2]]
        np.testing.assert_allclose(maze_to_image(cMm, CAM, corner_m)[0], expected, atol=1e-9)


def test_top_down_view_draws_goal_hole_wall_and_ball_where_they_project(first_steps):
    cMm = _looking_down()
    ball_m = cell_to_maze(first_steps, (1, 2))
    out = draw_maze(BLANK, cMm, CAM, first_steps, ball_m)

    def pixel(cell, z=0.0):
        x, y = cell_to_maze(first_steps, cell)
        u, v = maze_to_image(cMm, CAM, np.array([x, y, z]))[0]
        return out[int(round(v)), int(round(u))].astype(int)

    goal = pixel((1, 7))
    assert goal[1] > goal[0] + 60 and goal[1] > goal[2] + 60  # green
    assert np.all(pixel((3, 7)) == HOLE_BGR)
    wall = pixel((0, 4), z=-0.01)
    assert np.all(wall < 250) and not np.array_equal(wall, GOAL_BGR)
    floor = pixel((3, 4))
    assert np.all(floor == 255)  # the picture shows through
    ball = pixel((1, 2), z=-first_steps.ball_radius)
    assert np.all(ball < 250) and abs(int(ball[0]) - int(ball[2])) < 30  # grey
    assert not np.array_equal(out, BLANK) and np.array_equal(BLANK, np.full_like(BLANK, 255))


def test_walls_stand_toward_the_camera_in_an_oblique_view(first_steps):
    """Seen from the near side (+y), a wall's top hides floor beyond it: it is drawn above the plane."""
    R = pin.rpy.rpyToMatrix(0.9, 0.0, 0.0)
    cMm = np.eye(4)
    cMm[:3, :3] = R
    cMm[:3, 3] = (0.0, 0.0, 0.4)
    out = draw_maze(BLANK, cMm, CAM, first_steps)
    top = np.array(wall_boxes(first_steps)[0][:2] + (-0.01,))
    assert not np.array_equal(maze_to_image(cMm, CAM, top), maze_to_image(cMm, CAM, top * (1, 1, 0)))
    assert (out != 255).any(axis=2).sum() > 500


def test_camera_behind_the_tray_draws_nothing(first_steps):
    cMm = _looking_down()
    cMm[:3, :3] = pin.rpy.rpyToMatrix(np.pi, 0.0, 0.0)
    np.testing.assert_array_equal(draw_maze(BLANK, cMm, CAM, first_steps, np.zeros(2)), BLANK)


def test_maze_partly_behind_the_camera_and_off_the_image_is_drawn_without_error(first_steps):
    cMm = np.eye(4)
    cMm[:3, :3] = pin.rpy.rpyToMatrix(-1.5, 0.0, 0.0)  # grazing: the near rows are behind the camera
    cMm[:3, 3] = (0.3, 0.0, 0.02)
    out = draw_maze(BLANK, cMm, CAM, first_steps, np.zeros(2))
    assert out.shape == BLANK.shape and out.dtype == np.uint8
    behind = maze_to_image(cMm, CAM, np.array([[0.0, 0.1, 0.0], [0.0, -0.1, 0.0]]))
    assert np.isnan(behind).any()


def test_overlay_refuses_an_image_of_the_wrong_size(first_steps):
    with pytest.raises(GameError, match="scaled"):
        draw_maze(np.zeros((480, 640, 3), np.uint8), _looking_down(), CAM, first_steps)
    with pytest.raises(GameError, match="uint8"):
        draw_maze(np.zeros((240, 320, 3)), _looking_down(), CAM, first_steps)
