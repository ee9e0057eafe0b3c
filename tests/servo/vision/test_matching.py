import cv2
import numpy as np

from servo.vision.matching import ratio_matches


def matcher_with(ref: np.ndarray) -> cv2.BFMatcher:
    m = cv2.BFMatcher(cv2.NORM_L2)
    m.add([ref.astype(np.float32)])
    return m


def test_a_point_held_twice_in_the_reference_is_still_matched(rng):
    a = rng.normal(0, 1, 128)
    b = rng.normal(0, 1, 128)
    ref = np.stack([a, a + rng.normal(0, 0.01, 128), b])  # a seen in two reference views, b once
    points = np.array([[0.0, 0.0], [0.001, 0.0], [0.05, 0.05]])  # metres on the model
    query = (a + rng.normal(0, 0.05, 128))[None].astype(np.float32)
    q, t = ratio_matches(matcher_with(ref), query, points, ratio=0.8)
    assert q.tolist() == [0] and t[0] in (0, 1)
    # Lowe's plain test (second neighbour = the duplicate) would have refused it
    best, second = matcher_with(ref).knnMatch(query, k=2)[0]
    assert best.distance > 0.8 * second.distance


def test_an_ambiguous_descriptor_between_two_distinct_points_is_refused(rng):
    a = rng.normal(0, 1, 128)
    ref = np.stack([a, a + rng.normal(0, 0.01, 128)])
    points = np.array([[0.0, 0.0], [0.1, 0.0]])  # two different model points look alike
    query = (a + rng.normal(0, 0.05, 128))[None].astype(np.float32)
    q, _ = ratio_matches(matcher_with(ref), query, points, ratio=0.8)
    assert len(q) == 0
