"""The 4-blob hand target: detection, sub-pixel blob centres, pose, and tracking in a window.

Detection (from scratch, whole image):
1. dark regions of an adaptive threshold of the grey image; keep compact ones (fill ratio,
   aspect) that sit on a bright surround (the white plate);
2. each centre refined as the darkness-weighted centroid in a window around it (sub-pixel);
3. its colour tells the red blob (R − max(G, B) large) from the black ones;
4. around each red candidate, triples of black neighbours of similar size forming a convex
   quadrilateral; red first, then clockwise in the image, as `FourBlobTarget.points_h`;
5. cMh by `cv2.SOLVEPNP_IPPE` (both planar solutions kept), refined by LM; a solution is kept
   only if its reprojection RMS is below `max_rms_px` and the blob sizes it predicts match the
   measured ones (a square of dark dots of the wrong size is not the target).

Tracking: the same steps inside a window around the previous blobs (cheaper), and the IPPE
solution nearest to the previous pose (this resolves the planar flip ambiguity along a track).
Quality = 1 − rms / max_rms_px, in [0, 1]; below `min_quality` the track is lost.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from itertools import combinations

import cv2
import numpy as np
import pinocchio as pin

from servo.camera import CameraIntrinsics
from servo.vision.detection import Detection, check_image, check_intrinsics
from servo.vision.plate_tracker import PlateTracker
from servo.vision.refine import refine_plate_pose
from servo.vision.pose import reprojection_rms, se3_from_rvec
from servo.vision.targets import FourBlobTarget

_NO_DISTORTION = np.zeros(5)


@dataclass(frozen=True, slots=True)
class _Blob:
    uv: np.ndarray  # (2,) pixels
    diameter: float  # equivalent diameter (px)
    redness: float  # R − max(G, B) over the blob (grey levels)


def find_dark_blobs(gray: np.ndarray, bgr: np.ndarray | None, *, min_area: float = 5.0,
                    max_area: float = 2500.0) -> list[_Blob]:
    """Compact dark blobs on a bright surround in `gray` (H, W) uint8, with sub-pixel centres."""
    h, w = gray.shape
    thr = cv2.adaptiveThreshold(gray, 255, cv2.ADAPTIVE_THRESH_MEAN_C, cv2.THRESH_BINARY_INV, 21, 25)
    n, labels, stats, cents = cv2.connectedComponentsWithStats(thr, connectivity=8)
    blobs = []
    for i in range(1, n):
        x, y, bw, bh, area = stats[i]
        if not (min_area <= area <= max_area):
            continue
        if max(bw, bh) > 3 * min(bw, bh) or area < 0.45 * bw * bh:
            continue
        # surround: a ring of one blob-size around must be bright and the blob dark
        m = max(2, int(0.6 * max(bw, bh)))
        x0, y0, x1, y1 = max(0, x - m), max(0, y - m), min(w, x + bw + m), min(h, y + bh + m)
        win = gray[y0:y1, x0:x1].astype(np.float32)
        lab = labels[y0:y1, x0:x1]
        inside = lab == i
        outside = lab == 0
        if outside.sum() < 4:
            continue
        k3 = np.ones((3, 3), np.uint8)
        core = cv2.dilate(inside.astype(np.uint8), k3)
        ring = cv2.dilate(core, k3, iterations=2).astype(bool) & ~core.astype(bool) & outside
        if ring.sum() < 4:
            continue
        bright = float(np.percentile(win[ring], 75))
        dark = float(win[inside].min())
        if bright - dark < 50:
            continue
        # darkness-weighted centroid over the blob and a one-pixel rim (sub-pixel, threshold-free)
        wgt = np.clip(bright - win, 0, None) * core
        s = wgt.sum()
        if s <= 0:
            continue
        yy, xx = np.mgrid[y0:y1, x0:x1]
        uv = np.array([(wgt * xx).sum() / s, (wgt * yy).sum() / s])
        if bgr is not None:
            pix = bgr[y0:y1, x0:x1][inside].astype(np.float32)
            b, g, r = pix.mean(axis=0)
            redness = float(r - max(g, b))
        else:
            redness = 0.0
        blobs.append(_Blob(uv, float(2 * np.sqrt(area / np.pi)), redness))
    return blobs


def _signed_area(P: np.ndarray) -> float:
    x, y = P[:, 0], P[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _quads(blobs: list[_Blob], red_threshold: float, max_neighbours: int = 7):
    """Candidate (4, 2) pixel quads, red first then clockwise, and their blob diameters (4,)."""
    reds = [b for b in blobs if b.redness > red_threshold]
    blacks = [b for b in blobs if b.redness <= red_threshold]
    for r in reds:
        near = [b for b in blacks
                if 0.45 < b.diameter / r.diameter < 2.2 and np.linalg.norm(b.uv - r.uv) < 8 * r.diameter]
        near.sort(key=lambda b: np.linalg.norm(b.uv - r.uv))
        for tri in combinations(near[:max_neighbours], 3):
            P = np.array([r.uv] + [b.uv for b in tri])
            hull = cv2.convexHull(P.astype(np.float32), returnPoints=False).ravel()
            if len(hull) != 4:
                continue
            Q = P[hull]
            if _signed_area(Q) < 0:
                Q = Q[::-1]
                hull = hull[::-1]
            k = int(np.where(hull == 0)[0][0])
            order = np.roll(hull, -k)
            Q = P[order]
            sides = np.linalg.norm(Q - np.roll(Q, -1, axis=0), axis=1)
            if sides.min() < 0.25 * sides.max():
                continue
            diam = np.array([r.diameter] + [b.diameter for b in tri])[order]
            if not (1.5 < sides.mean() / diam.mean() < 6.5):
                continue
            yield Q, diam


class FourBlobTracker(PlateTracker):
    """Detects and tracks a `FourBlobTarget`; `update` returns cMh (frame h of the target).

    Parameters
    ----------
    target: the geometry (default: 25 mm square, 8 mm blobs).
    max_rms_px: reprojection RMS (pixels) above which a pose is refused; typical 1.5.
    min_quality: quality below which the track is lost, in [0, 1]; typical 0.05.
    red_threshold: R − max(G, B) (grey levels) above which a blob is the red one; typical 40.
    dense: refine the pose by aligning the whole plate's texture (ECC, `servo.vision.refine`);
        off by default: the sub-pixel blob centres are already better (0.1° vs 0.4° on rendered views).
    """

    def __init__(self, target: FourBlobTarget = FourBlobTarget(), *, max_rms_px: float = 1.5,
                 min_quality: float = 0.05, red_threshold: float = 40.0, dense: bool = False) -> None:
        super().__init__(target, max_rms_px=max_rms_px, min_quality=min_quality, dense=dense)
        self.red_threshold = red_threshold

    def update(self, image: np.ndarray, intrinsics: CameraIntrinsics, stamp: float = 0.0) -> Detection:
        """The target in `image` (H, W, 3) BGR uint8.

        A gray (H, W) image works too, but without the red cue the turn about the plate normal is
        ambiguous by 90° steps: only a track or `set_prior` then tells them apart.
        """
        check_intrinsics(intrinsics)
        gray, bgr = check_image(image, intrinsics)
        full_gray = gray
        prev = self._last
        offset = np.zeros(2)
        if prev is not None:
            P = prev.points
            size = float(np.ptp(P, axis=0).max())
            m = max(12.0, 0.8 * size)
            x0, y0 = (np.floor(P.min(axis=0) - m)).astype(int).clip(0)
            x1, y1 = (np.ceil(P.max(axis=0) + m)).astype(int)
            gray = gray[y0:y1, x0:x1]
            bgr = bgr[y0:y1, x0:x1] if bgr is not None else None
            offset = np.array([x0, y0], float)
        result = self._detect(gray, bgr, offset, intrinsics, prev.cMo if prev is not None else None, stamp,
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

    def _detect(self, gray, bgr, offset, intrinsics, guess, stamp, prior=None) -> Detection | None:
        tracked = guess is not None
        guess = guess if guess is not None else prior
        blobs = find_dark_blobs(gray, bgr)
        if bgr is None and blobs:
            # no colour: the red blob is dark in grey too; try each blob as the first
            blobs = [_Blob(b.uv, b.diameter, self.red_threshold + 1) for b in blobs]
        X = self.target.points_h
        K = intrinsics.K
        best = None
        for Q, diam in _quads(blobs, self.red_threshold):
            uv = Q + offset
            ok, rvecs, tvecs, _ = cv2.solvePnPGeneric(X, uv, K, _NO_DISTORTION, flags=cv2.SOLVEPNP_IPPE)
            if not ok:
                continue
            for rvec, tvec in zip(rvecs, tvecs):
                rvec, tvec = cv2.solvePnPRefineLM(X, uv, K, _NO_DISTORTION, rvec, tvec)
                cMh = se3_from_rvec(rvec, tvec)
                if cMh.translation[2] <= 0 or cMh.rotation[2, 2] <= 0.05:  # plate must face the camera
                    continue
                rms = reprojection_rms(cMh, X, uv, intrinsics)
                if rms > self.max_rms_px:
                    continue
                # blob sizes predicted by the pose vs measured (equivalent diameters, px)
                Z = (X @ cMh.rotation.T + cMh.translation)[:, 2]
                pred = intrinsics.px * self.target.blob_diameter / Z * np.sqrt(max(cMh.rotation[2, 2], 0.1))
                ratio = float(np.median(diam / pred))
                if not (0.55 < ratio < 1.8):
                    continue
                if guess is not None:
                    score = float(np.linalg.norm(pin.log6(guess.inverse() * cMh).vector))
                else:
                    score = rms + abs(np.log(ratio))
                if best is None or score < best[0]:
                    best = (score, cMh, uv, rms)
        if best is None:
            return None
        _, cMh, uv, rms = best
        quality = float(np.clip(1 - rms / self.max_rms_px, 0, 1))
        if quality < self.min_quality:
            return None
        return Detection(found=True, status="tracked" if tracked else "detected", stamp=stamp,
                         cMo=cMh, points=uv, quality=quality, rms_px=rms)


__all__ = ["FourBlobTracker", "find_dark_blobs"]

