"""A disc of known colour found in the image (its ellipse), and the circles of known radius it shows."""

import cv2
import numpy as np
import pytest

from servo.errors import ServoError
from servo.vision.circle import circle_poses, disc_ellipses, ellipse_of_points

from .conftest import EYE

LID = (170, 170, 175)  # BGR: the test renderer's grey caps
TABLE = (89, 118, 147)  # BGR: the simulation's table, brown


def _table(rng: np.random.Generator) -> np.ndarray:
    img = np.empty((EYE.height, EYE.width, 3), np.uint8)
    img[:] = TABLE
    return np.clip(img + rng.normal(0, 3.0, img.shape), 0, 255).astype(np.uint8)


def test_a_grey_disc_on_the_table_is_found_and_a_grey_rectangle_beside_it_is_not():
    img = _table(np.random.default_rng(3))
    cv2.ellipse(img, (150, 120), (40, 22), 15.0, 0, 360, LID, -1, cv2.LINE_AA)
    cv2.rectangle(img, (230, 30), (300, 80), LID, -1)
    found = disc_ellipses(img, LID)
    assert len(found) == 1
    (cu, cv), (a, b), _ = found[0]
    assert abs(cu - 150) < 0.5 and abs(cv - 120) < 0.5
    assert sorted([a, b]) == pytest.approx([22, 40], abs=1.0)


def test_a_shaded_disc_is_still_found_and_a_grey_disc_on_a_grey_table_is_not():
    img = _table(np.random.default_rng(4))
    cv2.circle(img, (100, 100), 30, tuple(int(0.6 * c) for c in LID), -1)  # the lid in the shade
    assert len(disc_ellipses(img, LID)) == 1
    grey = np.full((EYE.height, EYE.width, 3), 150, np.uint8)  # the limit: a table of the lid's colour
    cv2.circle(grey, (100, 100), 30, LID, -1)
    assert disc_ellipses(grey, LID) == []


def test_the_circle_of_a_known_radius_is_one_of_the_two_poses_an_ellipse_allows():
    centre, normal = np.array([-0.03, 0.08, 0.40]), np.array([0.0, -np.sin(1.2), -np.cos(1.2)])
    a = np.cross(normal, [1.0, 0, 0])
    a /= np.linalg.norm(a)
    b = np.cross(normal, a)
    t = np.linspace(0, 2 * np.pi, 120, endpoint=False)
    rim = centre + 0.033 * (np.cos(t)[:, None] * a + np.sin(t)[:, None] * b)
    found = circle_poses(ellipse_of_points(EYE.project(rim)), 0.033, EYE)
    assert len(found) == 2
    errors = sorted((float(np.linalg.norm(c - centre)), float(np.degrees(np.arccos(min(1.0, n @ normal)))))
                    for c, n in found)
    assert errors[0][0] < 2e-4 and errors[0][1] < 0.1  # one is the circle …
    assert errors[1][1] > 10.0  # … the other its mirror about the line of sight


def test_bad_ellipse_input_is_refused_in_one_sentence():
    with pytest.raises(ServoError, match="at least 5 points"):
        ellipse_of_points([[0, 0], [1, 0], [0, 1], [1, 1]])
    e = ellipse_of_points([[10 * np.cos(t) + 100, 5 * np.sin(t) + 100] for t in np.linspace(0, 6, 20)])
    with pytest.raises(ServoError, match="radius must be > 0"):
        circle_poses(e, 0.0, EYE)
