"""ArUco hand targets: detection with sub-pixel corners, pose by planar PnP, tracking in a window.

Detection: `cv2.aruco.ArucoDetector` (dictionary of the target), keeping only the target's id;
corners refined from the marker's four straight outer edges (`servo.vision.edges`, ≈ 0.05 px
instead of ≈ 0.5 px for OpenCV's corner refinement at this size); cMh from the four corners by
`cv2.SOLVEPNP_IPPE` (both planar solutions), refined by LM (`cv2.solvePnPRefineLM`), then by
aligning the whole plate's texture to the image (ECC, `servo.vision.refine`; on rendered views
0.4 mm / 0.23° median instead of 0.7 mm / 0.44° from the corners alone).
Tracking: the detector runs only in a window around the previous corners (cheaper), and of the
two IPPE solutions the one nearest the previous pose is kept (planar flip ambiguity).
Quality = 1 − rms / max_rms_px in [0, 1]; a marker not decoded in the window is lost.
"""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pinocchio as pin

from servo.camera import CameraIntrinsics
from servo.vision.detection import Detection, check_image, check_intrinsics
from servo.vision.edges import refine_quad_corners
from servo.vision.plate_tracker import PlateTracker
from servo.vision.refine import refine_plate_pose
from servo.vision.pose import reprojection_rms, se3_from_rvec
from servo.vision.targets import ArucoTarget

_NO_DISTORTION = np.zeros(5)


def _detector(dictionary: int) -> cv2.aruco.ArucoDetector:
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_NONE
    params.minMarkerPerimeterRate = 0.02
    params.adaptiveThreshWinSizeMin = 5
    params.adaptiveThreshWinSizeMax = 25
    params.adaptiveThreshWinSizeStep = 10
    return cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(dictionary), params)


class ArucoTracker(PlateTracker):
    """Detects and tracks one `ArucoTarget` (one id); `update` returns cMh.

    Parameters
    ----------
    target: the marker (default id 1, the left hand; `ArucoTarget.for_hand("right")` for id 2).
    max_rms_px: reprojection RMS (pixels) above which a pose is refused; typical 1.5.
    min_quality: quality below which the track is lost, in [0, 1]; typical 0.05.
    dense: refine the pose by aligning the whole plate's texture (ECC, `servo.vision.refine`);
        ≈ 1 ms, more accurate than the four corners alone.
    """

    def __init__(self, target: ArucoTarget = ArucoTarget(), *, max_rms_px: float = 1.5,
                 min_quality: float = 0.05, dense: bool = True) -> None:
        super().__init__(target, max_rms_px=max_rms_px, min_quality=min_quality, dense=dense)
        self._detector = _detector(target.dictionary)
        self._cells = self._detector.getDictionary().markerSize + 2

    def update(self, image: np.ndarray, intrinsics: CameraIntrinsics, stamp: float = 0.0) -> Detection:
        """The marker in `image` (H, W, 3) BGR or (H, W) gray uint8."""
        check_intrinsics(intrinsics)
        gray, _ = check_image(image, intrinsics)
        full_gray = gray
        prev = self._last
        offset = np.zeros(2)
        if prev is not None:
            P = prev.points
            size = float(np.ptp(P, axis=0).max())
            m = max(16.0, 0.8 * size)
            x0, y0 = np.floor(P.min(axis=0) - m).astype(int).clip(0)
            x1, y1 = np.ceil(P.max(axis=0) + m).astype(int)
            gray = gray[y0:y1, x0:x1]
            offset = np.array([x0, y0], float)
        result = self._detect(gray, offset, intrinsics, prev.cMo if prev is not None else None, stamp,
                              prior=self._prior)
        if result is None:
            self._last = None
            return Detection.not_found(stamp=stamp, lost=prev is not None)
        if self.dense:
            cMh = refine_plate_pose(self._template, full_gray, intrinsics.K, result.cMo)
            if cMh is not None:
                result = replace(result, cMo=cMh)
        self._last = result
        return result

    def _detect(self, gray, offset, intrinsics, guess, stamp, prior=None) -> Detection | None:
        tracked = guess is not None
        guess = guess if guess is not None else prior
        if min(gray.shape) < 8:
            return None
        corners, ids, _ = self._detector.detectMarkers(gray)
        if ids is None:
            return None
        hits = [c.reshape(4, 2) for c, i in zip(corners, ids.ravel()) if i == self.target.marker_id]
        if len(hits) != 1:  # absent, or ambiguous (two markers with our id)
            return None
        uv = hits[0].astype(np.float64)
        cell_px = float(np.linalg.norm(uv - np.roll(uv, 1, axis=0), axis=1).mean()) / self._cells
        refined = refine_quad_corners(gray, uv, inner_px=float(np.clip(0.6 * cell_px, 1.0, 2.5)),
                                      outer_px=float(np.clip(0.6 * cell_px, 1.5, 3.0)))
        if refined is not None:
            uv = refined
        uv = uv + offset
        X = self.target.corners_h
        K = intrinsics.K
        ok, rvecs, tvecs, _ = cv2.solvePnPGeneric(X, uv, K, _NO_DISTORTION, flags=cv2.SOLVEPNP_IPPE)
        if not ok:
            return None
        best = None
        for rvec, tvec in zip(rvecs, tvecs):
            rvec, tvec = cv2.solvePnPRefineLM(X, uv, K, _NO_DISTORTION, rvec, tvec)
            cMh = se3_from_rvec(rvec, tvec)
            if cMh.translation[2] <= 0 or cMh.rotation[2, 2] <= 0.05:
                continue
            rms = reprojection_rms(cMh, X, uv, intrinsics)
            if rms > self.max_rms_px:
                continue
            score = rms if guess is None else float(np.linalg.norm(pin.log6(guess.inverse() * cMh).vector))
            if best is None or score < best[0]:
                best = (score, cMh, rms)
        if best is None:
            return None
        _, cMh, rms = best
        quality = float(np.clip(1 - rms / self.max_rms_px, 0, 1))
        if quality < self.min_quality:
            return None
        return Detection(found=True, status="tracked" if tracked else "detected", stamp=stamp,
                         cMo=cMh, points=uv, quality=quality, rms_px=rms)


__all__ = ["ArucoTracker"]
