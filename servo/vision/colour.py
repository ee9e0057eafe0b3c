"""Colour blob detection: the centre of an object of known colour (for the gaze, before its pose).

HSV threshold (OpenCV's hue in [0, 180); a range with h_low > h_high wraps through red), a small
morphological opening, then the largest connected component: its centroid (pixels) and area.
Quality = area of the largest component / area of all components passing the threshold
(1: a single clean blob; low: the colour is scattered). Found only if the area is at least
`min_area_px`.
"""

from __future__ import annotations

import cv2
import numpy as np

from servo.camera import CameraIntrinsics
from servo.errors import ServoError
from servo.vision.detection import Detection, check_image, check_intrinsics


class ColourBlobDetector:
    """Largest blob of a colour range; `update` returns its centroid in `points` (1, 2), no pose.

    Parameters
    ----------
    h_range: hue (low, high) in [0, 180); low > high wraps (e.g. (170, 10) for red).
    s_min, v_min: least saturation and value in [0, 255]; typical 100 and 60.
    min_area_px: smallest area to report (pixels²); typical 30 at 320×240.
    min_quality: least quality to report, in [0, 1]; typical 0.3.
    """

    def __init__(self, h_range: tuple[int, int], *, s_min: int = 100, v_min: int = 60,
                 min_area_px: float = 30.0, min_quality: float = 0.3) -> None:
        lo, hi = h_range
        if not (0 <= lo < 180 and 0 <= hi < 180):
            raise ServoError(f"hue range must be within [0, 180) (OpenCV's hue), got {h_range}")
        if not (0 <= s_min <= 255 and 0 <= v_min <= 255):
            raise ServoError(f"s_min and v_min must be in [0, 255], got {s_min}, {v_min}")
        self.h_range = (int(lo), int(hi))
        self.s_min, self.v_min = int(s_min), int(v_min)
        self.min_area_px = float(min_area_px)
        self.min_quality = float(min_quality)

    def reset(self) -> None:
        """No state: each frame is detected afresh."""

    def mask(self, bgr: np.ndarray) -> np.ndarray:
        """The thresholded mask (H, W) uint8 of a BGR image."""
        hsv = cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV)
        lo, hi = self.h_range
        if lo <= hi:
            m = cv2.inRange(hsv, (lo, self.s_min, self.v_min), (hi, 255, 255))
        else:
            m = cv2.inRange(hsv, (lo, self.s_min, self.v_min), (179, 255, 255)) | cv2.inRange(
                hsv, (0, self.s_min, self.v_min), (hi, 255, 255))
        return cv2.morphologyEx(m, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))

    def update(self, image: np.ndarray, intrinsics: CameraIntrinsics, stamp: float = 0.0) -> Detection:
        """The blob in `image` (H, W, 3) BGR uint8 (a colour image is required)."""
        check_intrinsics(intrinsics)
        _, bgr = check_image(image, intrinsics)
        if bgr is None:
            raise ServoError("colour blob detection needs a (H, W, 3) BGR image, got a gray one")
        n, _, stats, cents = cv2.connectedComponentsWithStats(self.mask(bgr), connectivity=8)
        if n <= 1:
            return Detection.not_found(stamp=stamp)
        areas = stats[1:, cv2.CC_STAT_AREA].astype(float)
        k = int(np.argmax(areas))
        quality = float(areas[k] / areas.sum())
        if areas[k] < self.min_area_px or quality < self.min_quality:
            return Detection.not_found(stamp=stamp)
        return Detection(found=True, status="detected", stamp=stamp, points=cents[1 + k].reshape(1, 2).astype(float),
                         quality=quality, area_px=float(areas[k]))


__all__ = ["ColourBlobDetector"]
