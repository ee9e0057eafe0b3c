"""Dense refinement of a planar target's homography against its texture (ECC image alignment).

A few feature points (4 blob centres, 4 marker corners) fix a pose only as well as each point is
located; a small target at 320×240 spans ≈ 25 px, where 0.1 px on one corner is 1–2° of
rotation. Aligning the whole plate's texture to the image uses every pixel instead:

1. the plate texture is warped into the image with the current homography H (plate metres →
   pixels), from a copy pre-shrunk near the imaged scale (no aliasing);
2. `cv2.findTransformECC` (Evangelidis & Psarakis, 2008: enhanced correlation coefficient,
   invariant to brightness and contrast) finds the homography G with image(G·x) ≈ template(x)
   over the plate's pixels, first on smoothed images (a wider basin), then on sharp ones;
3. the refined homography is G·H.
"""

from __future__ import annotations

import cv2
import numpy as np


class PlateTemplate:
    """A planar texture of known size ready for ECC refinement (built once per target).

    texture: (H, W, 3) BGR or (H, W) uint8, covering the plate `width_m` × `height_m`, frame at
    its centre, x along columns, y along rows.
    """

    def __init__(self, texture: np.ndarray, width_m: float, height_m: float) -> None:
        gray = cv2.cvtColor(texture, cv2.COLOR_BGR2GRAY) if texture.ndim == 3 else texture
        self.width_m, self.height_m = float(width_m), float(height_m)
        self._levels: list[tuple[np.ndarray, np.ndarray]] = []  # (image, plate m ← level px)
        img = gray.astype(np.float32)
        while True:
            h, w = img.shape
            S = np.array([[self.width_m / w, 0, -self.width_m / 2 + 0.5 * self.width_m / w],
                          [0, self.height_m / h, -self.height_m / 2 + 0.5 * self.height_m / h], [0, 0, 1]])
            self._levels.append((img, S))
            if min(h, w) < 24:
                break
            img = cv2.resize(img, (w // 2, h // 2), interpolation=cv2.INTER_AREA)

    def refine(self, gray: np.ndarray, H: np.ndarray, *, iterations: int = 40, eps: float = 1e-4,
               margin_px: int = 3) -> np.ndarray | None:
        """The refined homography (3×3, plate metres → pixels) of the plate in `gray`, or None.

        None when the plate is not fully inside the image or ECC does not converge (the caller
        then keeps its own estimate).
        """
        h, w = gray.shape
        c = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * [self.width_m / 2, self.height_m / 2]
        q = np.c_[c, np.ones(4)] @ H.T
        if np.any(q[:, 2] <= 0):
            return None
        q = q[:, :2] / q[:, 2:3]
        x0, y0 = np.floor(q.min(axis=0)).astype(int) - margin_px
        x1, y1 = np.ceil(q.max(axis=0)).astype(int) + margin_px + 1
        if x0 < 0 or y0 < 0 or x1 > w or y1 > h or min(x1 - x0, y1 - y0) < 10:
            return None
        side_px = float(np.linalg.norm(q[1] - q[0]))
        level = 0
        for k, (img, _) in enumerate(self._levels):
            if img.shape[1] >= 1.0 * side_px:  # the coarsest level still finer than the image
                level = k
        tex, S = self._levels[level]
        T = np.array([[1, 0, -x0], [0, 1, -y0], [0, 0, 1]], float)  # image → patch
        Hp = T @ H @ S  # patch px ← level px
        size = (x1 - x0, y1 - y0)
        template = cv2.warpPerspective(tex, Hp, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                                       borderValue=-1.0)
        mask = cv2.erode((template >= 0).astype(np.uint8), np.ones((3, 3), np.uint8))
        if mask.sum() < 50:
            return None
        template[template < 0] = 0
        patch = gray[y0:y1, x0:x1].astype(np.float32)
        G = np.eye(3, dtype=np.float32)
        try:
            for gauss in (3, 1):  # smoothed first (wider basin), then sharp (no bias)
                _, G = cv2.findTransformECC(template, patch, G, cv2.MOTION_HOMOGRAPHY,
                                            (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, iterations, eps),
                                            mask, gauss)
        except cv2.error:
            return None
        if not np.all(np.isfinite(G)):
            return None
        Hn = np.linalg.inv(T) @ G.astype(np.float64) @ T @ H
        qn = np.c_[c, np.ones(4)] @ Hn.T
        if np.any(qn[:, 2] <= 0):
            return None
        qn = qn[:, :2] / qn[:, 2:3]
        if np.max(np.linalg.norm(qn - q, axis=1)) > max(2.0, 0.1 * side_px):
            return None  # moved too far: not a refinement
        return Hn


def homography_from_pose(K: np.ndarray, R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """H = K [r1 r2 t]: plate metres (x, y, 1) on z = 0 of the target frame → pixels."""
    return K @ np.column_stack([R[:, 0], R[:, 1], t])


def refine_plate_pose(template: PlateTemplate, gray: np.ndarray, K: np.ndarray, cMh):
    """cMh refined by ECC alignment of the plate's texture, or None (then keep cMh).

    The refined homography is turned back into a pose by planar PnP (IPPE) on a 3×3 grid of plate
    points; of the two IPPE solutions the one nearest the given cMh is kept, then LM-refined.
    """
    import pinocchio as pin

    from servo.vision.pose import se3_from_rvec

    H = homography_from_pose(K, cMh.rotation, cMh.translation)
    Hn = template.refine(gray, H)
    if Hn is None:
        return None
    g = np.array([(x, y) for y in (-0.4, 0.0, 0.4) for x in (-0.4, 0.0, 0.4)]) * [template.width_m, template.height_m]
    X = np.c_[g, np.zeros(len(g))]
    uv = np.c_[g, np.ones(len(g))] @ Hn.T
    uv = np.ascontiguousarray(uv[:, :2] / uv[:, 2:3])
    ok, rvecs, tvecs, _ = cv2.solvePnPGeneric(X, uv, K, np.zeros(5), flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        return None
    best = None
    for rvec, tvec in zip(rvecs, tvecs):
        rvec, tvec = cv2.solvePnPRefineLM(X, uv, K, np.zeros(5), rvec, tvec)
        M = se3_from_rvec(rvec, tvec)
        dist = float(np.linalg.norm(pin.log6(cMh.inverse() * M).vector))
        if best is None or dist < best[0]:
            best = (dist, M)
    return best[1]
