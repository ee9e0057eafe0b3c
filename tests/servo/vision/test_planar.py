"""The tray picture: detection from scratch, drift-free tracking, partial views, loss and re-detection."""

import numpy as np
import pinocchio as pin
import pytest

from servo.vision.planar import PlanarTracker
from servo.vision.pose import pose_error, project
from servo.vision.render import TexturedPlane, look_at

from .conftest import EYE, empty_views, render_view, view_pose


@pytest.fixture(scope="module")
def tracker(tray_texture):
    return PlanarTracker(tray_texture)


def visible_fraction(cMo) -> float:
    g = np.stack(np.meshgrid(np.linspace(-0.12, 0.12, 48), np.linspace(-0.09, 0.09, 36)), -1).reshape(-1, 2)
    q = project(cMo, np.c_[g, np.zeros(len(g))], EYE)
    return float(np.mean((q[:, 0] >= 0) & (q[:, 0] < EYE.width) & (q[:, 1] >= 0) & (q[:, 1] < EYE.height)))


def test_tray_picture_pose_is_within_3mm_and_1_5deg_at_0_3_to_0_5m_and_40_to_60deg(tracker, tray_plane):
    rng = np.random.default_rng(21)
    errors = []
    for _ in range(8):
        cMo = view_pose(rng, distance=(0.3, 0.5), tilt_deg=(40, 60), spread=0.02, facing_azimuth=np.pi / 2)
        tracker.reset()
        det = tracker.update(render_view([(cMo, tray_plane)], rng), EYE)
        assert det.found and det.status == "detected"
        errors.append(pose_error(det.cMo, cMo))
    e = np.array(errors)
    assert np.max(e[:, 0]) < 0.003
    assert np.degrees(np.max(e[:, 1])) < 1.5


def test_tray_tracking_survives_a_sweep_where_two_thirds_of_the_picture_leaves_the_image(tracker, tray_plane):
    rng = np.random.default_rng(2)
    tracker.reset()
    a, d = np.radians(45), 0.35
    fractions = []
    for k in range(31):
        target = np.array([0.26 * k / 30, 0.0, 0.0])
        cMo = look_at(target + d * np.array([0, np.sin(a), -np.cos(a)]), target)
        det = tracker.update(render_view([(cMo, tray_plane)], rng), EYE, k / 15)
        fractions.append(visible_fraction(cMo))
        if fractions[-1] >= 0.3:
            assert det.found and det.status == ("detected" if k == 0 else "tracked"), (k, fractions[-1])
            dt, dr = pose_error(det.cMo, cMo)
            assert dt < 0.003 and np.degrees(dr) < 1.5, (k, dt, np.degrees(dr))
    assert min(fractions) < 1 / 3


def test_occluded_tray_is_lost_within_one_frame_and_redetected(tracker, tray_plane):
    rng = np.random.default_rng(4)
    tracker.reset()
    cMo = look_at(np.array([0.0, 0.28, -0.28]))
    seen = render_view([(cMo, tray_plane)], rng)
    hidden = render_view([], rng)
    statuses = [tracker.update(img, EYE, t).status for t, img in enumerate([seen, seen, hidden, hidden, seen, seen])]
    assert statuses == ["detected", "tracked", "lost", "not_found", "detected", "tracked"]


def test_no_tray_pose_on_empty_views(tracker):
    for img in empty_views(12):
        tracker.reset()
        det = tracker.update(img, EYE)
        assert not det.found and det.cMo is None


def test_tray_is_tracked_in_gray_images_too(tracker, tray_plane):
    import cv2

    rng = np.random.default_rng(8)
    tracker.reset()
    cMo = look_at(np.array([0.03, 0.25, -0.3]))
    gray = cv2.cvtColor(render_view([(cMo, tray_plane)], rng), cv2.COLOR_BGR2GRAY)
    det = tracker.update(gray, EYE)
    assert det.found and pose_error(det.cMo, cMo)[0] < 0.003


def test_biased_intrinsics_bias_the_pose_but_keep_the_track(tracker, tray_plane):
    rng = np.random.default_rng(9)
    tracker.reset()
    cMo = look_at(np.array([0.0, 0.28, -0.28]))
    img = render_view([(cMo, tray_plane)], rng)
    det = tracker.update(img, EYE.with_bias(d_focal=20.0, d_principal=5.0))
    assert det.found
    assert 0.003 < pose_error(det.cMo, cMo)[0] < 0.05  # wrong calibration → a consistently wrong pose


def test_tray_tracking_ignores_a_hand_passing_over_the_picture(tracker, tray_plane):
    rng = np.random.default_rng(12)
    tracker.reset()
    hand = TexturedPlane.centred(np.full((40, 60, 3), (200, 205, 215), np.uint8), 0.09, 0.06)
    cMo = look_at(np.array([0.0, 0.25, -0.3]))
    for k in range(10):
        # a pale hand 3 cm above the picture, sliding over a quarter of it
        oMhand = pin.SE3(np.eye(3), np.array([-0.12 + 0.02 * k, 0.03, -0.03]))
        det = tracker.update(render_view([(cMo, tray_plane), (cMo * oMhand, hand)], rng), EYE, k / 15)
        assert det.found and det.status == ("detected" if k == 0 else "tracked")
        dt, dr = pose_error(det.cMo, cMo)
        assert dt < 0.003 and np.degrees(dr) < 1.5
        assert det.quality < 1.0 or k == 0  # the covered points are outliers or dropped


def test_tray_tracking_follows_the_tray_tilting_as_in_the_game(tracker, tray_plane):
    rng = np.random.default_rng(13)
    tracker.reset()
    cMo0 = look_at(np.array([0.0, 0.27, -0.28]))
    for k in range(20):
        tilt = pin.SE3(pin.exp3(np.radians([8 * np.sin(k / 3), 6 * np.cos(k / 4), 0.0])), np.zeros(3))
        cMo = cMo0 * tilt
        det = tracker.update(render_view([(cMo, tray_plane)], rng), EYE, k / 15)
        assert det.found
        dt, dr = pose_error(det.cMo, cMo)
        assert dt < 0.002 and np.degrees(dr) < 0.5


def test_tray_is_detected_from_scratch_with_only_a_third_in_view(tracker, tray_plane):
    rng = np.random.default_rng(0)
    a, d = np.radians(45), 0.35
    target = np.array([0.22, 0.0, 0.0])
    cMo = look_at(target + d * np.array([0, np.sin(a), -np.cos(a)]), target)
    assert visible_fraction(cMo) < 0.34
    tracker.reset()
    det = tracker.update(render_view([(cMo, tray_plane)], rng), EYE)
    assert det.found and det.status == "detected"
    dt, dr = pose_error(det.cMo, cMo)
    assert dt < 0.003 and np.degrees(dr) < 1.5
