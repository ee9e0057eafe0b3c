"""Face detection: the person to hand the box to (OpenCV's Viola–Jones frontal-face cascade).

`cv2.CascadeClassifier(cv2.data.haarcascades + "haarcascade_frontalface_default.xml")` over the
equalised grey image; the cascade's smallest window is 24 px, so for smaller `min_size_px`
the image is upscaled first. The most confident face is reported: `points` are its box's corners
(4, 2) TL, TR, BR, BL (pixels), `area_px` its area, `quality` = min(1, level weight / 4)
(OpenCV's confidence of the last cascade stage). No pose.
"""

from __future__ import annotations

import cv2
import numpy as np

from servo.camera import CameraIntrinsics
from servo.errors import ServoError
from servo.vision.detection import Detection, check_image, check_intrinsics

_CASCADE = "haarcascade_frontalface_default.xml"


class FaceDetector:
    """The most confident frontal face; `update` returns its box corners in `points` (4, 2), no pose.

    Parameters
    ----------
    min_size_px: smallest face side to find (pixels); typical 20 at 320×240 (≈ 0.2 m at 3 m).
    min_neighbors: detections that must agree (Viola–Jones); higher = fewer false faces; typical 4.
    scale_factor: step between scales, > 1; typical 1.1.
    """

    def __init__(self, *, min_size_px: int = 20, min_neighbors: int = 4, scale_factor: float = 1.1) -> None:
        if min_size_px < 8:
            raise ServoError(f"min_size_px must be >= 8, got {min_size_px}")
        if scale_factor <= 1.0:
            raise ServoError(f"scale_factor must be > 1, got {scale_factor}")
        self._cascade = cv2.CascadeClassifier(cv2.data.haarcascades + _CASCADE)
        if self._cascade.empty():
            raise ServoError(f"OpenCV's {_CASCADE} could not be loaded from {cv2.data.haarcascades}")
        self.min_size_px = int(min_size_px)
        self.min_neighbors = int(min_neighbors)
        self.scale_factor = float(scale_factor)

    def reset(self) -> None:
        """No state: each frame is detected afresh."""

    def update(self, image: np.ndarray, intrinsics: CameraIntrinsics, stamp: float = 0.0) -> Detection:
        """The most confident face in `image` (H, W, 3) BGR or (H, W) gray uint8."""
        check_intrinsics(intrinsics)
        gray, _ = check_image(image, intrinsics)
        up = max(1.0, 24.0 / self.min_size_px)
        if up > 1.0:
            gray = cv2.resize(gray, None, fx=up, fy=up, interpolation=cv2.INTER_LINEAR)
        gray = cv2.equalizeHist(gray)
        boxes, _, weights = self._cascade.detectMultiScale3(
            gray, scaleFactor=self.scale_factor, minNeighbors=self.min_neighbors,
            minSize=(24, 24), outputRejectLevels=True)
        if len(boxes) == 0:
            return Detection.not_found(stamp=stamp)
        k = int(np.argmax(np.ravel(weights)))  # the most confident face
        x, y, w, h = (float(v) / up for v in boxes[k])
        corners = np.array([[x, y], [x + w, y], [x + w, y + h], [x, y + h]])
        quality = float(np.clip(np.ravel(weights)[k] / 4.0, 0.0, 1.0))
        return Detection(found=True, status="detected", stamp=stamp, points=corners, quality=quality, area_px=w * h)


__all__ = ["FaceDetector"]
