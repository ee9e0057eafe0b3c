"""Box and can: model-based detection against their textures, tracking, loss, empty views."""

import numpy as np
import pinocchio as pin
import pytest

from servo.vision.model_based import ModelTracker, axis_c
from servo.vision.pose import pose_error
from servo.vision.render import TexturedCylinder, TexturedPlane, look_at
from servo.vision.targets import BOX_FACES, BoxModel, CanModel

from .conftest import EYE, empty_views, render_view, texture


@pytest.fixture(scope="module")
def box():
    tex = {f: texture(f"box_{f}.png") for f in BOX_FACES}
    prims = [TexturedPlane(tex[f], BoxModel().face_corners_o(f)) for f in BOX_FACES]
    return ModelTracker.box(tex), prims


@pytest.fixture(scope="module")
def can():
    lab = texture("can_label.png")
    return ModelTracker.can(lab), [TexturedCylinder(lab, CanModel().radius, CanModel().height)]


def object_view(distance, elevation_deg, azimuth_rad) -> pin.SE3:
    e = np.radians(elevation_deg)
    eye = distance * np.array([np.cos(e) * np.cos(azimuth_rad), np.cos(e) * np.sin(azimuth_rad), np.sin(e)])
    return look_at(eye, up_o=np.array([0.0, 0.0, 1.0]))


VIEWS = [(0.3, 20, 0.4), (0.35, 30, 2.0), (0.4, 15, 3.0), (0.3, 35, 5.5), (0.45, 25, 0.2)]


@pytest.mark.parametrize("which", ["box", "can"])
def test_object_is_found_on_most_single_views_within_3mm_and_2deg_median(which, request):
    tracker, prims = request.getfixturevalue(which)
    rng = np.random.default_rng(13)
    errors = []
    for view in VIEWS:
        cMo = object_view(*view)
        tracker.reset()
        det = tracker.update(render_view([(cMo, p) for p in prims], rng), EYE)
        if not det.found:
            continue
        dt, dr = pose_error(det.cMo, cMo)
        if which == "can":  # rotation about the axis is not needed: compare axes
            dr = np.arccos(np.clip(axis_c(det.cMo)[1] @ axis_c(cMo)[1], -1, 1))
        errors.append((dt, dr))
    e = np.array(errors)
    assert len(e) >= 4  # from scratch on a single small view (≈ 40 px wide faces) some views fail
    assert np.median(e[:, 0]) < 0.003 and np.degrees(np.median(e[:, 1])) < 2.0


@pytest.mark.parametrize("which", ["box", "can"])
def test_object_is_detected_within_three_frames_then_tracked_then_lost_when_hidden_then_redetected(which, request):
    tracker, prims = request.getfixturevalue(which)
    rng = np.random.default_rng(17)
    tracker.reset()
    statuses = []
    for k in range(10):
        cMo = object_view(0.35, 25, 0.3 + 0.05 * k)
        det = tracker.update(render_view([(cMo, p) for p in prims], rng), EYE, k / 15)
        statuses.append(det.status)
        assert det.found or k < 2
        if det.found:
            assert pose_error(det.cMo, cMo)[0] < 0.004
    first = statuses.index("detected")
    assert statuses[first + 1:] == ["tracked"] * (9 - first)
    assert tracker.update(render_view([], rng), EYE).status == "lost"
    assert tracker.update(render_view([(cMo, p) for p in prims], rng), EYE).status == "detected"


@pytest.mark.parametrize("which", ["box", "can"])
def test_no_object_pose_on_empty_views(which, request):
    tracker, _ = request.getfixturevalue(which)
    for img in empty_views(10):
        tracker.reset()
        assert not tracker.update(img, EYE).found


def test_box_tracker_needs_all_six_faces():
    from servo.errors import ServoError

    with pytest.raises(ServoError, match="missing"):
        ModelTracker.box({"front": texture("box_front.png")})
