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


def _covered(image: np.ndarray, cMo: pin.SE3, extent_o: np.ndarray) -> np.ndarray:
    """The view with the object's upper half (z_o > 0) and a margin painted over in flat white: a hand
    holding it from the top."""
    import cv2

    from servo.vision.pose import project

    top = extent_o[extent_o[:, 2] > 0]
    middle = top * np.array([1.0, 1.0, 0.0])
    uv = project(cMo, np.vstack([top, middle]), EYE)
    out = image.copy()
    cv2.fillConvexPoly(out, cv2.convexHull(np.round(uv).astype(np.int32)), (235, 235, 235))
    return out


def test_a_box_held_from_the_top_is_tracked_from_a_known_pose_with_its_covered_half_left_out(box):
    """Its upper half under a white "hand", the box rises 1 cm a frame: tracked from where it starts
    (`track_from`) with that half left out of the template (`hidden_above = 0`), it is followed within
    3 mm all the way up; a track started 6 cm off (the box not where the hand is) is lost at once."""
    tracker, prims = box
    rng = np.random.default_rng(23)
    cMo0 = object_view(0.32, 45, 0.6)
    up_c = cMo0.rotation[:, 2]
    try:
        tracker.reset()
        tracker.hidden_above = 0.0
        tracker.track_from(cMo0)
        for k in range(8):
            cMo = pin.SE3(cMo0.rotation, cMo0.translation + 0.01 * k * up_c)
            image = _covered(render_view([(cMo, p) for p in prims], rng), cMo, tracker.extent_o)
            det = tracker.update(image, EYE)
            assert det.found and det.status == "tracked", k
            assert pose_error(det.cMo, cMo)[0] < 0.003, (k, pose_error(det.cMo, cMo))
        tracker.track_from(pin.SE3(cMo0.rotation, cMo0.translation + 0.06 * up_c))
        image = _covered(render_view([(cMo0, p) for p in prims], rng), cMo0, tracker.extent_o)
        det = tracker.update(image, EYE)
        assert not det.found or pose_error(det.cMo, cMo0)[0] < 0.003  # lost, or it found the box where it is
    finally:
        tracker.hidden_above = None
        tracker.reset()


STEEP_VIEWS = [(0.36, 70, 0.3), (0.34, 72, 2.2), (0.40, 74, 4.0), (0.32, 71, 5.4)]  # axis 16-20° from the ray


def _on_the_table(items, rng: np.random.Generator) -> np.ndarray:
    """A view of `items` on a plain brown table (the simulation's), with the sensor's noise."""
    table = np.empty((2 * EYE.height, 2 * EYE.width, 3), np.uint8)
    table[:] = (89, 118, 147)
    from servo.vision.render import render

    return render(EYE, items, background=table, noise_std=2.0, blur_sigma_px=0.5, rng=rng)


def test_a_can_seen_from_high_above_is_detected_by_its_lid_where_its_label_is_too_squeezed():
    """Looked at from 70-74° above the table, the label shows only at grazing angles: SIFT finds no
    pose on it (the tracker without the lid's colour detects none of the views). With the lid's
    colour the lid's ellipse gives the axis, the label's correlation the turn about it, and the
    tracking step verifies, on every view: within 6 mm, the axis within 2° (the lid alone is within
    0.5 mm, but the label's squeezed texture holds the pose weakly along the axis: 2-5 mm there),
    then tracked within 4 mm (1.5-2.8 mm)."""
    lab = texture("can_label.png")
    cyl = TexturedCylinder(lab, CanModel().radius, CanModel().height)
    plain = ModelTracker.can(lab)
    lidded = ModelTracker.can(lab, lid_bgr=cyl.cap_bgr)
    rng = np.random.default_rng(29)
    plain_found = 0
    for view in STEEP_VIEWS:
        cMo = object_view(*view) * pin.SE3(pin.utils.rotate("z", rng.uniform(0, 2 * np.pi)), np.zeros(3))
        image = _on_the_table([(cMo, cyl)], rng)
        plain.reset()
        plain_found += plain.update(image, EYE).found
        lidded.reset()
        for status in ("detected", "tracked"):
            det = lidded.update(image, EYE)
            assert det.found and det.status == status, (view, status)
            dt, _ = pose_error(det.cMo, cMo)
            axis = np.degrees(np.arccos(np.clip(axis_c(det.cMo)[1] @ axis_c(cMo)[1], -1, 1)))
            assert dt < (0.006 if status == "detected" else 0.004) and axis < 2.0, (view, status, dt, axis)
    assert plain_found == 0


@pytest.mark.parametrize("elevation", [58, 62, 64, 66, 68])
def test_the_can_is_tracked_at_every_steepness_from_its_label_seen_flat_to_squeezed(elevation):
    """From 58° to 68° above the table (the can's axis 32° to 22° from the ray) the template's pixels
    change from the label's seen at cosines over 0.35 to those over 0.1 (`STEEP_FRACTION` of the side
    passing 0.35): tracked from its true pose, three frames, within 2 mm on each of three views. At
    64° 30-45 % of the side passes 0.35, and a template of those alone lost the track on every view."""
    lab = texture("can_label.png")
    cyl = TexturedCylinder(lab, CanModel().radius, CanModel().height)
    tracker = ModelTracker.can(lab)
    rng = np.random.default_rng(31)
    for distance, azimuth in ((0.40, 0.5), (0.45, 2.5), (0.42, 4.4)):
        cMo = object_view(distance, elevation, azimuth)
        image = _on_the_table([(cMo, cyl)], rng)
        tracker.track_from(cMo)
        for k in range(3):
            det = tracker.update(image, EYE)
            assert det.found, (distance, azimuth, k)
            assert pose_error(det.cMo, cMo)[0] < 0.002, (distance, azimuth, k, pose_error(det.cMo, cMo))
    tracker.reset()
