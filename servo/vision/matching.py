"""Keypoint matching against a reference that holds each model point several times.

The references of the tray picture and of the box and can hold every physical point at several
scales and simulated viewpoints, so Lowe's ratio test (best distance < ratio × second best) would
reject true matches whose second neighbour is the *same point* seen in another reference view.
Here the second neighbour is the nearest one whose model point lies farther than `same_point`
from the best one's (a "distinct second"), as in the ratio test of Lowe 2004, § 7.1, applied to
points rather than descriptors.
"""

from __future__ import annotations

import cv2
import numpy as np

#: Seed of OpenCV's random generator, set before building FLANN's randomised kd-trees and before
#: each search (the robust fits that follow draw from it too): a run is reproducible.
RNG_SEED = 0


def ratio_matches(matcher, descriptors: np.ndarray, ref_points: np.ndarray, *, ratio: float = 0.8,
                  same_point: float = 0.004, k: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """(query indices (M,), reference indices (M,)) of the matches passing the distinct-second ratio test.

    descriptors: (N, D) of the image; ref_points: (R, 2 or 3) model point of each reference
    descriptor (metres); a match with no distinct second among the k nearest is kept (every
    near neighbour is the same point).
    """
    q, t = [], []
    cv2.setRNGSeed(RNG_SEED)
    for ms in matcher.knnMatch(descriptors, k=k):
        if not ms:
            continue
        best = ms[0]
        p0 = ref_points[best.trainIdx]
        second = next((m for m in ms[1:] if np.linalg.norm(ref_points[m.trainIdx] - p0) > same_point), None)
        if second is None or best.distance < ratio * second.distance:
            q.append(best.queryIdx)
            t.append(best.trainIdx)
    return np.asarray(q, int), np.asarray(t, int)
