"""Every detector and tracker refuses bad images and intrinsics with a ServoError naming the problem."""

import numpy as np
import pytest

from servo.errors import ServoError, TargetLost
from servo.vision.blobs import FourBlobTracker
from servo.vision.colour import ColourBlobDetector
from servo.vision.detection import Detection, Tracker
from servo.vision.face import FaceDetector
from servo.vision.fiducial import ArucoTracker
from servo.vision.model_based import ModelTracker
from servo.vision.planar import PlanarTracker

from .conftest import EYE, texture

MAKERS = {
    "blobs": FourBlobTracker,
    "aruco": ArucoTracker,
    "tray": lambda: PlanarTracker(texture("tray_picture.png")),
    "can": lambda: ModelTracker.can(texture("can_label.png")),
    "colour": lambda: ColourBlobDetector((170, 10)),
    "face": FaceDetector,
}

BAD = [
    ([[0, 1], [2, 3]], "numpy uint8 array"),
    (np.zeros((240, 320, 3), np.float32), "dtype uint8"),
    (np.zeros((240, 320, 4), np.uint8), r"shape \(H, W, 3\)"),
    (np.zeros((0, 320, 3), np.uint8), "empty"),
    (np.zeros((480, 640, 3), np.uint8), "640×480 but the intrinsics are for 320×240"),
]


@pytest.fixture(scope="module", params=list(MAKERS))
def tracker(request):
    return MAKERS[request.param]()


@pytest.mark.parametrize("image, message", BAD, ids=["list", "float", "rgba", "empty", "wrong-size"])
def test_bad_images_are_refused_with_a_clear_message(tracker, image, message):
    with pytest.raises(ServoError, match=message):
        tracker.update(image, EYE)


def test_intrinsics_of_the_wrong_type_are_refused(tracker):
    with pytest.raises(ServoError, match="CameraIntrinsics"):
        tracker.update(np.zeros((240, 320, 3), np.uint8), K := np.eye(3))  # noqa: F841


def test_every_detector_follows_the_tracker_protocol_and_returns_not_found_on_black(tracker):
    assert isinstance(tracker, Tracker)
    det = tracker.update(np.zeros((240, 320, 3), np.uint8), EYE, 1.25)
    assert isinstance(det, Detection) and not det.found and det.stamp == 1.25 and det.cMo is None


def test_a_missing_target_raises_target_lost_only_when_required():
    det = Detection.not_found(stamp=2.0, lost=True)
    assert det.lost
    with pytest.raises(TargetLost, match="lost"):
        det.require()
