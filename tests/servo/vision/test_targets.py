import cv2
import numpy as np
import pytest

from servo.errors import ServoError
from servo.vision.targets import BOX_FACES, ArucoTarget, BoxModel, CanModel, FourBlobTarget, PlanarPicture, hand_target

from .conftest import texture


def test_blob_texture_puts_the_red_blob_at_the_first_point():
    t = FourBlobTarget()
    img = t.texture(400)
    px = 400 / t.plate_size
    for i, (x, y, _) in enumerate(t.points_h):
        b, g, r = img[int((y + t.plate_size / 2) * px), int((x + t.plate_size / 2) * px)].astype(int)
        assert (r - max(g, b) > 100) == (i == 0)
        assert max(b, g, r) < 240  # a blob, not the plate


def test_blob_points_are_a_25mm_square_in_clockwise_image_order():
    P = FourBlobTarget().points_h
    sides = np.linalg.norm(P - np.roll(P, -1, axis=0), axis=1)
    np.testing.assert_allclose(sides, 0.025)
    assert np.cross(P[1] - P[0], P[2] - P[1])[2] > 0  # x right, y down: clockwise


@pytest.mark.parametrize("side, marker_id", [("left", 1), ("right", 2)])
def test_aruco_texture_decodes_to_the_hand_id(side, marker_id):
    target = ArucoTarget.for_hand(side)
    img = target.texture(400)
    det = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50))
    corners, ids, _ = det.detectMarkers(cv2.cvtColor(img, cv2.COLOR_BGR2GRAY))
    assert ids is not None and ids.ravel().tolist() == [marker_id]
    # the black square is 30 mm of the 40 mm plate
    side_px = np.linalg.norm(corners[0][0][1] - corners[0][0][0])
    assert abs(side_px / 400 * 0.040 - 0.030) < 0.001


@pytest.mark.parametrize("face", BOX_FACES)
def test_box_face_frames_are_image_like_with_outward_normals(face):
    box = BoxModel()
    P = box.face_corners_o(face)
    n = box.face_normal_o(face)
    assert n @ P.mean(axis=0) > 0  # outward
    cols, rows = P[1] - P[0], P[3] - P[0]
    np.testing.assert_allclose(np.cross(cols, rows) / np.linalg.norm(np.cross(cols, rows)), -n)  # z into the box
    np.testing.assert_allclose(np.abs(P).max(axis=0), np.array(box.size) / 2)


def test_can_label_points_lie_on_the_cylinder():
    can = CanModel()
    uv = np.array([[0, 0], [100, 300], [1036, 599]])
    X = can.label_point_o(uv, (600, 1037))
    np.testing.assert_allclose(np.hypot(X[:, 0], X[:, 1]), can.radius)
    assert np.all(np.abs(X[:, 2]) <= can.height / 2)


def test_shipped_textures_have_the_documented_shapes():
    assert texture("tray_picture.png").shape == (720, 960, 3)
    for face in ("front", "back", "left", "right"):
        assert texture(f"box_{face}.png").shape == (240, 120, 3)
    assert texture("box_top.png").shape == texture("box_bottom.png").shape == (120, 120, 3)
    assert texture("can_label.png").shape[1] / texture("can_label.png").shape[0] == pytest.approx(
        CanModel().circumference / CanModel().height, rel=0.01)
    np.testing.assert_array_equal(texture("target_blobs.png"), FourBlobTarget().texture(400))
    np.testing.assert_array_equal(texture("target_aruco_right.png"), ArucoTarget.for_hand("right").texture(400))


def test_bad_geometry_and_names_are_refused_with_the_value():
    with pytest.raises(ServoError, match="marker_id"):
        ArucoTarget(marker_id=77)
    with pytest.raises(ServoError, match="'middle'"):
        hand_target("aruco", "middle")
    with pytest.raises(ServoError, match="size"):
        PlanarPicture(width=-1.0)
    with pytest.raises(ServoError, match="size_px"):
        FourBlobTarget().texture(3)
    with pytest.raises(ServoError, match="'side'"):
        BoxModel().face_corners_o("side")
