"""4-blob and ArUco hand targets on rendered 320×240 views with exact ground truth."""

import numpy as np
import pinocchio as pin
import pytest

from servo.vision.blobs import FourBlobTracker
from servo.vision.detection import Tracker
from servo.vision.fiducial import ArucoTracker
from servo.vision.pose import pose_error
from servo.vision.render import TexturedPlane, look_at
from servo.vision.targets import ArucoTarget, FourBlobTarget

from .conftest import EYE, empty_views, render_view, view_pose

KINDS = {
    "blobs": (lambda: FourBlobTracker(), FourBlobTarget().texture(400)),
    "aruco": (lambda: ArucoTracker(ArucoTarget.for_hand("left")), ArucoTarget.for_hand("left").texture(400)),
}


def plate(kind):
    return TexturedPlane.centred(KINDS[kind][1], 0.04, 0.04)


@pytest.mark.parametrize("kind", KINDS)
def test_hand_target_pose_is_within_3mm_and_1_5deg_median_at_0_3_to_0_5m(kind):
    rng = np.random.default_rng(7)
    errors, found = [], 0
    for _ in range(16):
        cMh = view_pose(rng, distance=(0.3, 0.5), tilt_deg=(15, 55))
        det = KINDS[kind][0]().update(render_view([(cMh, plate(kind))], rng), EYE)
        if det.found:
            found += 1
            errors.append(pose_error(det.cMo, cMh))
    e = np.array(errors)
    assert found >= 15
    assert np.median(e[:, 0]) < 0.003
    assert np.degrees(np.median(e[:, 1])) < 1.5


@pytest.mark.parametrize("turn_deg", [0, 90, 180, 270])
def test_blob_order_follows_the_red_blob_whatever_the_turn(turn_deg):
    rng = np.random.default_rng(1)
    turn = pin.SE3(pin.exp3(np.array([0, 0, np.radians(turn_deg)])), np.zeros(3))
    cMh = look_at(np.array([0.08, 0.12, -0.35])) * turn
    det = FourBlobTracker().update(render_view([(cMh, plate("blobs"))], rng), EYE)
    assert det.found
    dt, dr = pose_error(det.cMo, cMh)
    assert dt < 0.003 and np.degrees(dr) < 2.0


@pytest.mark.parametrize("kind", KINDS)
def test_occluded_hand_target_is_lost_within_one_frame_and_redetected(kind):
    rng = np.random.default_rng(3)
    tracker = KINDS[kind][0]()
    cMh = look_at(np.array([0.05, 0.1, -0.35]))
    seen = render_view([(cMh, plate(kind))], rng)
    hidden = render_view([], rng)
    statuses = [tracker.update(img, EYE, t).status for t, img in enumerate([seen, seen, hidden, hidden, seen, seen])]
    assert statuses == ["detected", "tracked", "lost", "not_found", "detected", "tracked"]


@pytest.mark.parametrize("kind", KINDS)
def test_no_hand_target_pose_on_empty_views(kind):
    tracker = KINDS[kind][0]()
    for img in empty_views(12):
        tracker.reset()
        det = tracker.update(img, EYE)
        assert not det.found and det.cMo is None


def test_aruco_tracker_ignores_the_other_hands_marker():
    rng = np.random.default_rng(5)
    right = TexturedPlane.centred(ArucoTarget.for_hand("right").texture(400), 0.04, 0.04)
    img = render_view([(look_at(np.array([0.0, 0.1, -0.35])), right)], rng)
    assert not ArucoTracker(ArucoTarget.for_hand("left")).update(img, EYE).found
    assert ArucoTracker(ArucoTarget.for_hand("right")).update(img, EYE).found


def test_tracking_follows_a_moving_hand_target_with_the_right_ipe_solution():
    rng = np.random.default_rng(11)
    tracker = FourBlobTracker()
    worst = 0.0
    for k in range(12):
        cMh = look_at(np.array([0.02 * k - 0.1, 0.1, -0.38]))
        det = tracker.update(render_view([(cMh, plate("blobs"))], rng), EYE, k / 15)
        assert det.found and det.status == ("detected" if k == 0 else "tracked")
        worst = max(worst, np.degrees(pose_error(det.cMo, cMh)[1]))
    assert worst < 3.0


@pytest.mark.parametrize("kind", KINDS)
def test_hand_trackers_follow_the_tracker_protocol(kind):
    assert isinstance(KINDS[kind][0](), Tracker)


def test_a_kinematic_prior_picks_the_right_one_of_the_two_planar_poses():
    # a far, nearly frontal view where the lower reprojection error picks the mirror pose
    rng = np.random.default_rng(20)
    cMh = view_pose(rng, distance=(0.45, 0.6), tilt_deg=(5, 25))
    img = render_view([(cMh, plate("aruco"))], rng)
    tracker = KINDS["aruco"][0]()
    assert np.degrees(pose_error(tracker.update(img, EYE).cMo, cMh)[1]) > 10
    prior = cMh * pin.exp6(pin.Motion(np.array([0.01, -0.01, 0.02, 0.05, -0.05, 0.03])))  # 2 cm, 4° off
    tracker.reset()
    tracker.set_prior(prior)
    det = tracker.update(img, EYE)
    assert det.status == "detected" and np.degrees(pose_error(det.cMo, cMh)[1]) < 2.0
