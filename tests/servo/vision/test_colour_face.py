"""Colour blob (object centre for the gaze) and face detection (the person to hand the box to)."""

import cv2
import numpy as np
import pytest
import skimage.data

from servo.errors import ServoError
from servo.vision.colour import ColourBlobDetector
from servo.vision.face import FaceDetector
from servo.vision.pose import project
from servo.vision.render import TexturedPlane, look_at, render

from .conftest import EYE, empty_views, render_view


def test_colour_blob_centre_is_the_projected_centre_of_a_red_disc():
    rng = np.random.default_rng(0)
    tex = np.full((200, 200, 3), 255, np.uint8)
    cv2.circle(tex, (100, 100), 90, (30, 30, 220), -1, cv2.LINE_AA)
    cMo = look_at(np.array([0.1, 0.05, -0.6]))
    # a grey table (the seeded clutter may hold red things of its own)
    img = render(EYE, [(cMo, TexturedPlane.centred(tex, 0.06, 0.06))], noise_std=2.0, rng=rng)
    det = ColourBlobDetector((170, 10)).update(img, EYE)
    assert det.found
    np.testing.assert_allclose(det.centre_uv, project(cMo, np.zeros((1, 3)), EYE)[0], atol=1.0)
    expected_area = np.pi * (0.027 * EYE.px / 0.61) ** 2
    assert 0.6 < det.area_px / expected_area < 1.4


def test_colour_blob_is_not_found_when_too_small_or_absent():
    img = np.full((240, 320, 3), 200, np.uint8)
    det = ColourBlobDetector((170, 10), min_area_px=30).update(img, EYE)
    assert not det.found
    cv2.circle(img, (50, 50), 2, (0, 0, 255), -1)
    assert not ColourBlobDetector((170, 10), min_area_px=30).update(img, EYE).found


def test_colour_blob_needs_a_colour_image_and_a_valid_hue_range():
    with pytest.raises(ServoError, match="BGR"):
        ColourBlobDetector((170, 10)).update(np.zeros((240, 320), np.uint8), EYE)
    with pytest.raises(ServoError, match="hue"):
        ColourBlobDetector((0, 200))


def astronaut_view(billboard_m: float, rng) -> np.ndarray:
    """The astronaut photo on a square billboard of that size, 1.5 m away to the side-front."""
    photo = cv2.cvtColor(skimage.data.astronaut(), cv2.COLOR_RGB2BGR)
    return render_view([(look_at(np.array([0.3, 0.0, -1.5])), TexturedPlane.centred(photo, billboard_m, billboard_m))], rng)


@pytest.mark.parametrize("billboard_m, face_px", [(1.2, 55), (0.8, 38), (0.65, 31)])
def test_astronaut_face_is_found_down_to_about_32_pixels(billboard_m, face_px):
    det = FaceDetector().update(astronaut_view(billboard_m, np.random.default_rng(1)), EYE)
    assert det.found
    side = np.sqrt(det.area_px)
    assert 0.6 * face_px < side < 1.5 * face_px
    # the astronaut's face is in the photo's upper middle: (cols 180–300, rows 60–200) of 512
    u, v = det.centre_uv
    cMo = look_at(np.array([0.3, 0.0, -1.5]))
    s = billboard_m / 512
    face_o = np.array([[(240 - 256) * s, (130 - 256) * s, 0.0]])
    np.testing.assert_allclose([u, v], project(cMo, face_o, EYE)[0], atol=0.5 * face_px)


def test_no_face_on_empty_views():
    fd = FaceDetector()
    assert sum(fd.update(img, EYE).found for img in empty_views(12)) == 0
