"""Model-based pose of the box and the can: keypoints against the textured model, then template tracking.

The model is a set of textured surfaces in the object frame o: the box's six planar faces
(`BoxModel`), the can's label wrapped on its cylinder (`CanModel`).

Detection (no track): SIFT keypoints of the image matched (ratio test against a distinct second
point, `servo.vision.matching`) to reference keypoints — of every texture (flat and with
simulated tilts) and of views of the model ray-cast from 36 viewpoints — each carrying its 3-D
point on the model (X_o, metres); cMo by `cv2.solvePnPRansac` (EPnP, 3 px) on these 2-D/3-D
matches, refined by LM on the inliers; then one tracking step, which must reach
`min_detect_quality` for the detection to be accepted.

Tracking: the model is ray-cast at the previous pose in the object's image window — each
pixel gets the texture it sees and the 3-D model point X_o it sees (exact) — giving a template
image; its corners are followed to the current image by pyramidal Lucas–Kanade with a
forward–backward check, and cMo is re-estimated from (X_o, pixel) pairs by RANSAC PnP started
from the previous pose. Registering to the model each frame means no drift.

Quality = inlier fraction × min(1, inliers / (2·min_inliers)); the track is lost below
`min_quality` or with fewer than `min_inliers` inliers.

For the can the rotation about its axis is defined by the label here but not needed downstream:
`axis_c(cMo)` gives the axis (a point and a direction in c). Looked at from high above (its axis
within ≈ 22° of the ray), the can shows its label only at grazing angles, too squeezed for SIFT:
there a can built with its lid's colour (`ModelTracker.can(..., lid_bgr=…)`) is detected by its
lid — the lid's image ellipse gives the axis (`servo.vision.circle`: two mirror solutions, each
tried), the label's correlation along the angle about it gives the rotation, and the tracking step
verifies — and the template keeps the label's grazing pixels (`STEEP_COS`) when too few of its
pixels are seen otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import pinocchio as pin

from servo.camera import CameraIntrinsics
from servo.errors import ServoError
from servo.vision.circle import circle_poses, disc_ellipses
from servo.vision.detection import Detection, check_image, check_intrinsics
from servo.vision.matching import RNG_SEED, ratio_matches
from servo.vision.pose import project, solve_pnp_ransac
from servo.vision.targets import BOX_FACES, BoxModel, CanModel
from servo.vision.template import follow_corners

_SIMULATED_TILTS = ((1.0, 1.0), (0.6, 1.0), (0.4, 1.0), (1.0, 0.6))
GRAZING_COS = 0.35
"""The label's pixels seen at a smaller cosine between the ray and the side's normal are left out of
the template: near the silhouette its texture is too squeezed to track."""
STEEP_COS = 0.1
"""… unless less than `STEEP_FRACTION` of the side's visible pixels pass (the can looked at from high
above, its axis within ≈ 27° of the ray): then down to this cosine. Measured on the eye's images
with the true pose: the can at x = 0.30 (axis 21° from the ray) 0 of 1299 pixels pass 0.35, and
x = 0.33 (25°) 16 %, neither tracks at 0.35 and both at 0.1 (quality 0.96, 1.0); at x = 0.36 (29°)
52 % pass, at its rest place (32°) 68 %, and both track at 0.35 as at 0.1. On rendered views 64°
above the can (26° from its axis) 30-45 % pass and 0.35 loses the track (`test_model_based`)."""
STEEP_FRACTION = 0.45
LABEL_TURN_MAX_PX = 4000
"""The label's turn about the axis (`ModelTracker._label_turn`) is correlated over at most this many
of the side's pixels (1300-2000 from the eye at 0.35-0.5 m)."""
_LK = dict(winSize=(11, 11), maxLevel=2, criteria=(cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 20, 0.03))


@dataclass(frozen=True, slots=True)
class _Surface:
    """One textured surface: a rectangle (corners_o (4, 3) TL TR BR BL) or a cylinder (radius, height)."""

    pyramid: tuple[np.ndarray, ...]  # gray textures, level k = 2^-k scale
    corners_o: np.ndarray | None = None
    radius: float = 0.0
    height: float = 0.0

    @property
    def size_m(self) -> float:
        if self.corners_o is not None:
            return float(np.linalg.norm(self.corners_o[1] - self.corners_o[0]))
        return 2 * np.pi * self.radius


def _pyramid(gray: np.ndarray, smallest: int = 24) -> tuple[np.ndarray, ...]:
    levels = [gray]
    while min(levels[-1].shape) > 2 * smallest:
        levels.append(cv2.pyrDown(levels[-1]))
    return tuple(levels)


def _label_texel(s: _Surface, theta: np.ndarray, z: np.ndarray, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """The full-resolution texture pixel (col, row) a cylinder's label shows at angle θ ∈ [0, 2π)
    about z_o and height z (m), for a texture of that (rows, cols) shape (inverse of `_uv_to_o`)."""
    rows, cols = shape
    return theta / (2 * np.pi) * cols - 0.5, (s.height / 2 - z) / s.height * rows - 0.5


def _uv_to_o(s: _Surface, uv: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Model points (N, 3) of texture pixels uv (N, 2) of a texture of that (rows, cols) shape."""
    rows, cols = shape
    a = (uv[:, 0:1] + 0.5) / cols
    b = (uv[:, 1:2] + 0.5) / rows
    if s.corners_o is not None:
        P = s.corners_o
        return P[0] + a * (P[1] - P[0]) + b * (P[3] - P[0])
    th = 2 * np.pi * a[:, 0]
    z = s.height / 2 - b[:, 0] * s.height
    return np.stack([s.radius * np.cos(th), s.radius * np.sin(th), z], axis=1)


class ModelTracker:
    """Detects and tracks a rigid textured model (box faces, can label); `update` returns cMo.

    Build it with `ModelTracker.box(textures)` or `ModelTracker.can(label)`.

    Parameters
    ----------
    surfaces: the textured surfaces of the model (built by the class methods).
    extent_o: points (N, 3) bounding the model in o (its image window is their projection).
    min_inliers: fewest inlier matches to accept a pose; typical 10.
    min_quality: quality below which the track is lost, in [0, 1]; typical 0.3.
    min_detect_quality: quality the verifying tracking step must reach for a detection from
        scratch to be accepted; typical 0.6 (wrong keypoint poses verify at ≈ 0.4–0.5, right
        ones at ≥ 0.85 on rendered views).
    n_track: corners followed per frame; typical 80.
    view_keypoints: also take reference keypoints from views of the model ray-cast from 36
        viewpoints on the upper half-sphere about z_o at 0.35 m (seen as at 320×240): they hold
        the corner-on and curved appearances the flat textures miss (≈ 0.5 s at construction).
    lid_bgr: a cylinder's top lid's colour (BGR, 0-255), a plain disc: where the keypoints find no
        pose, the lid's ellipse does (the module docstring); None: keypoints only.
    """

    def __init__(self, surfaces: list[_Surface], extent_o: np.ndarray, *, min_inliers: int = 10,
                 min_quality: float = 0.3, min_detect_quality: float = 0.6, n_track: int = 80,
                 view_keypoints: bool = True, lid_bgr: tuple[float, float, float] | None = None) -> None:
        self.surfaces = surfaces
        self.lid_bgr = lid_bgr
        self.extent_o = np.asarray(extent_o, float)
        self.min_inliers = min_inliers
        self.min_quality = min_quality
        self.min_detect_quality = min_detect_quality
        self.n_track = n_track
        self.hidden_above: float | None = None
        """z_o (m) above which the model is taken as hidden (a hand holding it from the top covers
        that part: its template pixels, and so the corners followed and the quality's count, leave
        it out); None: all of it is seen."""
        ref_sift = cv2.SIFT_create(nfeatures=400, contrastThreshold=0.02)
        pts, descs = [], []
        for s in surfaces:
            for k in (0, 1, 2):
                lvl = s.pyramid[min(k, len(s.pyramid) - 1)]
                for sx, sy in _SIMULATED_TILTS:  # foreshortened views (ASIFT-like)
                    view = lvl if (sx, sy) == (1.0, 1.0) else cv2.resize(lvl, None, fx=sx, fy=sy,
                                                                         interpolation=cv2.INTER_AREA)
                    if min(view.shape) < 16:
                        continue
                    kps, d = ref_sift.detectAndCompute(view, None)
                    if d is None:
                        continue
                    # level pixel → full texture pixel (cv2.pyrDown: level pixel i sits on full pixel 2^k·i)
                    # cv2.resize maps pixel centres (x_view = (x + ½)·s − ½); level → full: × 2^k
                    uv = ((np.array([kp.pt for kp in kps]) + 0.5) / [sx, sy] - 0.5) * 2 ** min(k, len(s.pyramid) - 1)
                    pts.append(_uv_to_o(s, uv, s.pyramid[0].shape[:2]))
                    descs.append(d)
        if view_keypoints:
            vp, vd = self._view_keypoints(ref_sift)
            pts += vp
            descs += vd
        if not descs:
            raise ServoError("the model's textures have no keypoints: it cannot be detected")
        self._ref_X = np.vstack(pts)
        self._matcher = cv2.FlannBasedMatcher(dict(algorithm=1, trees=4), dict(checks=32))
        self._matcher.add([np.vstack(descs)])
        cv2.setRNGSeed(RNG_SEED)  # FLANN's randomised kd-trees: the same trees every run
        self._matcher.train()
        self._sift = cv2.SIFT_create(nfeatures=500, contrastThreshold=0.02)
        self._cMo: pin.SE3 | None = None

    @classmethod
    def box(cls, textures: dict[str, np.ndarray], model: BoxModel = BoxModel(), **kw) -> ModelTracker:
        """A box tracker from its face textures {face name: (H, W, 3) BGR}, faces as in `BoxModel`."""
        missing = [f for f in BOX_FACES if f not in textures]
        if missing:
            raise ServoError(f"box textures missing for faces {missing}; expected {BOX_FACES}")
        surfaces = [_Surface(_pyramid(check_image(textures[f])[0]), corners_o=model.face_corners_o(f)) for f in BOX_FACES]
        a, b, c = (s / 2 for s in model.size)
        extent = np.array([[x, y, z] for x in (-a, a) for y in (-b, b) for z in (-c, c)])
        return cls(surfaces, extent, **kw)

    @classmethod
    def can(cls, label: np.ndarray, model: CanModel = CanModel(), **kw) -> ModelTracker:
        """A can tracker from its unwrapped label (H, W, 3) BGR, wrapped as in `CanModel` (`lid_bgr`:
        its lid's colour, to detect it from high above)."""
        surfaces = [_Surface(_pyramid(check_image(label)[0]), radius=model.radius, height=model.height)]
        r, h = model.radius, model.height / 2
        ang = np.linspace(0, 2 * np.pi, 8, endpoint=False)
        extent = np.array([[r * np.cos(t), r * np.sin(t), z] for t in ang for z in (-h, h)])
        return cls(surfaces, extent, **kw)

    @property
    def tracking(self) -> bool:
        """Whether `update` will track (a pose from the last frame) rather than detect from scratch."""
        return self._cMo is not None

    def reset(self) -> None:
        """Forget the track."""
        self._cMo = None

    def track_from(self, cMo: pin.SE3) -> None:
        """Track from cMo on the next `update` (a pose known otherwise: the object where a hand that
        just closed on it says it is), instead of detecting it from scratch."""
        self._cMo = cMo

    def update(self, image: np.ndarray, intrinsics: CameraIntrinsics, stamp: float = 0.0) -> Detection:
        """The object in `image` (H, W, 3) BGR or (H, W) gray uint8."""
        check_intrinsics(intrinsics)
        gray, _ = check_image(image, intrinsics)
        if self._cMo is not None:
            det = self._track(gray, intrinsics, stamp, "tracked")
            if det is None:
                self.reset()
                return Detection.not_found(stamp=stamp, lost=True)
            return det
        return self.detect(image, intrinsics, stamp)

    def detect(self, image: np.ndarray, intrinsics: CameraIntrinsics, stamp: float = 0.0, *,
               min_quality: float | None = None) -> Detection:
        """The object detected from scratch in `image` (the track forgotten first): keypoint matches
        and PnP, verified by one tracking step whose quality must reach `min_quality` (None:
        `min_detect_quality`; a caller that confirms detections itself, e.g. over several frames, may
        accept down to `min_quality`'s tracking bar, as for an object partly hidden)."""
        check_intrinsics(intrinsics)
        gray, bgr = check_image(image, intrinsics)
        bar = self.min_detect_quality if min_quality is None else min_quality
        self.reset()
        cMo = self._detect_pose(gray, intrinsics)
        det = None if cMo is None else self._verify(gray, intrinsics, stamp, cMo, bar)
        if det is None and self.lid_bgr is not None and bgr is not None:
            for cMo in self._lid_poses(bgr, gray, intrinsics):
                det = self._verify(gray, intrinsics, stamp, cMo, bar)
                if det is not None:
                    break
        return Detection.not_found(stamp=stamp) if det is None else det

    def _verify(self, gray: np.ndarray, intrinsics: CameraIntrinsics, stamp: float, cMo: pin.SE3,
                bar: float) -> Detection | None:
        """One tracking step from cMo: its detection if its quality reaches `bar`, else None (no track)."""
        self._cMo = cMo
        det = self._track(gray, intrinsics, stamp, "detected")
        if det is None or det.quality < bar:
            self.reset()
            return None
        return det

    def _lid_poses(self, bgr: np.ndarray, gray: np.ndarray, intrinsics: CameraIntrinsics) -> list[pin.SE3]:
        """Candidate cMo of a cylinder from its lid's image ellipses (`disc_ellipses`), best first:
        each of the two circles an ellipse is the image of (`circle_poses`; the lid's centre, the
        axis its normal, o's centre half the height below), turned about the axis to where the
        label's texture correlates best with the image (`_label_turn`)."""
        s = self.surfaces[0]
        scored = []
        for ellipse in disc_ellipses(bgr, self.lid_bgr):
            for centre, n in circle_poses(ellipse, s.radius, intrinsics):
                x = np.cross([0.0, 1.0, 0.0] if abs(n[1]) < 0.9 else [1.0, 0.0, 0.0], n)
                x /= np.linalg.norm(x)
                cMo = pin.SE3(np.column_stack([x, np.cross(n, x), n]), centre - n * s.height / 2)
                if not 0.05 < cMo.translation[2] < 5.0:
                    continue
                turn = self._label_turn(gray, cMo, intrinsics)
                if turn is not None:
                    scored.append((turn[1], cMo * pin.SE3(pin.utils.rotate("z", turn[0]), np.zeros(3))))
        return [cMo for _, cMo in sorted(scored, key=lambda sc: -sc[0])]

    def _label_turn(self, gray: np.ndarray, cMo: pin.SE3, intrinsics: CameraIntrinsics) -> tuple[float, float] | None:
        """(angle (rad) about o's z, its correlation) turning the cylinder at cMo to where its label
        best matches the image: the image's pixels on the side at that pose, against the label
        sampled at their (θ + δ, z) for every other column δ of the texture (normalised correlation)."""
        out = self._template(gray, cMo, intrinsics, normalise=False)
        if out is None:
            return None
        _, mask, Xfull = out
        seen = mask > 0
        X, g = Xfull[seen], gray[seen].astype(np.float32)
        if len(g) > LABEL_TURN_MAX_PX:  # every k-th: the cost bounded, and cv2.remap's maps under 32767 wide
            step = -(-len(g) // LABEL_TURN_MAX_PX)
            X, g = X[::step], g[::step]
        s = self.surfaces[0]
        tex = s.pyramid[0]
        cols = tex.shape[1]
        shifts = np.arange(0, cols, 2)
        col, row = _label_texel(s, np.mod(np.arctan2(X[:, 1], X[:, 0]), 2 * np.pi), X[:, 2], tex.shape)
        mx = np.mod(col[None, :] + shifts[:, None], cols).astype(np.float32)
        my = np.broadcast_to(row.astype(np.float32)[None, :], mx.shape).copy()
        S = cv2.remap(tex, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP).astype(np.float32)
        gc = (g - g.mean()) / (g.std() + 1e-6)
        S = (S - S.mean(axis=1, keepdims=True)) / (S.std(axis=1, keepdims=True) + 1e-6)
        ncc = S @ gc / len(g)
        k = int(np.argmax(ncc))
        # the pixel seen at angle θ shows the label's column of θ + δ: o turned by −δ about z
        return -2 * np.pi * shifts[k] / cols, float(ncc[k])

    def _view_keypoints(self, ref_sift) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """Keypoints (model points, descriptors) of the model ray-cast from viewpoints around it."""
        cam = CameraIntrinsics(px=340.0, py=340.0, u0=160.0, v0=120.0, width=320, height=240)
        blank = np.full((cam.height, cam.width), 128, np.uint8)
        centre = self.extent_o.mean(axis=0)
        pts, descs = [], []
        for el in np.radians([10.0, 35.0, 60.0]):
            for az in np.radians(np.arange(0.0, 360.0, 30.0)):
                eye = centre + 0.35 * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
                cMo = _look_at(eye, centre, np.array([0.0, 0.0, 1.0]))
                out = self._template(blank, cMo, cam, normalise=False)
                if out is None:
                    continue
                tpl, mask, Xfull = out
                x, y, bw, bh = cv2.boundingRect(mask)
                x0, y0 = max(0, x - 8), max(0, y - 8)
                x1, y1 = min(cam.width, x + bw + 8), min(cam.height, y + bh + 8)
                kps, d = ref_sift.detectAndCompute(tpl[y0:y1, x0:x1], mask[y0:y1, x0:x1])
                if d is None:
                    continue
                ij = np.rint(np.array([k.pt for k in kps]) + [x0, y0]).astype(int)
                ij[:, 0] = ij[:, 0].clip(0, cam.width - 1)
                ij[:, 1] = ij[:, 1].clip(0, cam.height - 1)
                X = Xfull[ij[:, 1], ij[:, 0]]
                keep = mask[ij[:, 1], ij[:, 0]] > 0
                if keep.any():
                    pts.append(X[keep])
                    descs.append(d[keep])
        return pts, descs

    # -- detection ----------------------------------------------------------------------------
    def _detect_pose(self, gray: np.ndarray, intrinsics: CameraIntrinsics) -> pin.SE3 | None:
        kps, desc = self._sift.detectAndCompute(gray, None)
        if desc is None or len(kps) < self.min_inliers:
            return None
        qi, ti = ratio_matches(self._matcher, desc, self._ref_X, ratio=0.85)
        if len(qi) < self.min_inliers:
            return None
        uv = np.array([kps[i].pt for i in qi])
        X = self._ref_X[ti]
        # fewer inliers suffice here: the tracking step that follows verifies the pose densely
        sol = solve_pnp_ransac(X, uv, intrinsics, threshold_px=3.0, min_inliers=max(6, self.min_inliers - 2))
        if sol is None:
            return None
        cMo, _, _ = sol
        z = (self.extent_o @ cMo.rotation.T + cMo.translation)[:, 2]
        if np.any(z < 0.05) or np.any(z > 5.0):  # implausible: behind or absurdly far
            return None
        return cMo

    # -- tracking -----------------------------------------------------------------------------
    def _template(self, gray: np.ndarray, cMo: pin.SE3, intrinsics: CameraIntrinsics, normalise: bool = True):
        """Template (H, W) uint8, its valid mask, and model points map (H, W, 3) in the window."""
        h, w = gray.shape
        q = project(cMo, self.extent_o, intrinsics)
        if not np.all(np.isfinite(q)):
            return None
        x0, y0 = np.floor(q.min(axis=0)).astype(int) - 2
        x1, y1 = np.ceil(q.max(axis=0)).astype(int) + 3
        x0, y0, x1, y1 = max(0, x0), max(0, y0), min(w, x1), min(h, y1)
        if x1 - x0 < 8 or y1 - y0 < 8:
            return None
        us, vs = np.meshgrid(np.arange(x0, x1, dtype=float), np.arange(y0, y1, dtype=float))
        d = np.stack([(us - intrinsics.u0) / intrinsics.px, (vs - intrinsics.v0) / intrinsics.py, np.ones_like(us)], -1)
        R, p = cMo.rotation, cMo.translation
        zbuf = np.full(us.shape, np.inf)
        colour = np.zeros(us.shape, np.float32)
        Xmap = np.zeros(us.shape + (3,))
        focal = intrinsics.px
        depth_c = float(np.mean((self.extent_o @ R.T + p)[:, 2]))
        for s in self.surfaces:
            factor = s.pyramid[0].shape[1] / max(s.size_m * focal / depth_c, 1.0)
            k = int(np.clip(np.floor(np.log2(max(factor, 1.0))), 0, len(s.pyramid) - 1))
            tex = s.pyramid[k]
            th, tw = s.pyramid[0].shape  # full-resolution sizes; level coordinates = full / 2^k
            lk = 2.0**k
            if s.corners_o is not None:
                P = s.corners_o @ R.T + p
                eu, ev = P[1] - P[0], P[3] - P[0]
                n = np.cross(eu, ev)  # = -(outward) × … : outward is -n for image-like faces
                if -n @ P[0] >= 0:  # back face: the camera is not on its outward side
                    continue
                with np.errstate(divide="ignore", invalid="ignore"):
                    t = (P[0] @ n) / (d @ n)
                X = d * t[..., None] - P[0]
                a = X @ eu / (eu @ eu)
                b = X @ ev / (ev @ ev)
                ok = (t > 0) & (a >= 0) & (a < 1) & (b >= 0) & (b < 1) & (t < zbuf)
                if not ok.any():
                    continue
                mx, my = (a * tw - 0.5) / lk, (b * th - 0.5) / lk
                Xo = s.corners_o[0] + a[..., None] * (s.corners_o[1] - s.corners_o[0]) + b[..., None] * (
                    s.corners_o[3] - s.corners_o[0])
            else:
                do = d @ R
                qo = -R.T @ p
                A = do[..., 0] ** 2 + do[..., 1] ** 2
                B = 2 * (qo[0] * do[..., 0] + qo[1] * do[..., 1])
                C = qo[0] ** 2 + qo[1] ** 2 - s.radius**2
                disc = B * B - 4 * A * C
                with np.errstate(divide="ignore", invalid="ignore"):
                    t = (-B - np.sqrt(np.maximum(disc, 0))) / (2 * A)
                zo = qo[2] + t * do[..., 2]
                ok = (disc > 0) & (t > 0) & (np.abs(zo) <= s.height / 2) & (t < zbuf)
                if not ok.any():
                    continue
                xo, yo = qo[0] + t * do[..., 0], qo[1] + t * do[..., 1]
                # avoid grazing angles near the silhouette (texture too distorted to track)
                cosang = -(xo * do[..., 0] + yo * do[..., 1]) / (s.radius * np.linalg.norm(do, axis=-1))
                seen = ok & (cosang > GRAZING_COS)
                steep = np.count_nonzero(seen) < STEEP_FRACTION * np.count_nonzero(ok)
                ok = ok & (cosang > STEEP_COS) if steep else seen
                mx, my = _label_texel(s, np.mod(np.arctan2(yo, xo), 2 * np.pi), zo, (th, tw))
                mx, my = mx / lk, my / lk
                Xo = np.stack([xo, yo, zo], -1)
            mode = cv2.BORDER_WRAP if s.corners_o is None else cv2.BORDER_REPLICATE
            sample = cv2.remap(tex, mx.astype(np.float32), my.astype(np.float32), cv2.INTER_LINEAR, borderMode=mode)
            colour[ok] = sample[ok]
            Xmap[ok] = Xo[ok]
            zbuf = np.where(ok, t, zbuf)
        valid = np.isfinite(zbuf)
        if self.hidden_above is not None:
            valid &= Xmap[..., 2] <= self.hidden_above
        if valid.sum() < 100:
            return None
        roi = gray[y0:y1, x0:x1]
        tpl = gray.copy()
        patch = roi.astype(np.float32).copy()
        if normalise:  # the template's brightness and contrast to the image's
            mu_a, sd_a = float(colour[valid].mean()), float(colour[valid].std()) + 1e-6
            mu_b, sd_b = float(roi[valid].mean()), float(roi[valid].std()) + 1e-6
            patch[valid] = (colour[valid] - mu_a) * (sd_b / sd_a) + mu_b
        else:
            patch[valid] = colour[valid]
        tpl[y0:y1, x0:x1] = np.clip(patch, 0, 255).astype(np.uint8)
        mask = np.zeros((h, w), np.uint8)
        mask[y0:y1, x0:x1][valid] = 255
        mask = cv2.erode(mask, np.ones((5, 5), np.uint8))
        Xfull = np.zeros((h, w, 3))
        Xfull[y0:y1, x0:x1] = Xmap
        return tpl, mask, Xfull

    def _track(self, gray: np.ndarray, intrinsics: CameraIntrinsics, stamp: float, status: str) -> Detection | None:
        out = self._template(gray, self._cMo, intrinsics)
        if out is None:
            return None
        tpl, mask, Xfull = out
        followed = follow_corners(tpl, gray, mask, n_track=self.n_track, min_points=self.min_inliers, min_distance=4,
                                  block_size=3, lk=_LK)
        if followed is None:
            return None
        p0, p1, ok = followed
        ij = np.rint(p0.reshape(-1, 2)[ok]).astype(int)
        X = Xfull[ij[:, 1], ij[:, 0]]
        uv = p1.reshape(-1, 2)[ok].astype(np.float64) + (ij - p0.reshape(-1, 2)[ok])  # shift to the pixel centre
        sol = solve_pnp_ransac(X, uv, intrinsics, threshold_px=2.0, min_inliers=self.min_inliers, guess=self._cMo)
        if sol is None:
            return None
        cMo, inl, rms = sol
        n_inl = int(inl.sum())
        quality = (n_inl / len(p0)) * min(1.0, n_inl / (2.0 * self.min_inliers))
        if quality < self.min_quality:
            return None
        self._cMo = cMo
        return Detection(found=True, status=status, stamp=stamp, cMo=cMo,  # type: ignore[arg-type]
                         points=project(cMo, self.extent_o, intrinsics), quality=float(quality), rms_px=rms)


def _look_at(eye_o: np.ndarray, target_o: np.ndarray, up_o: np.ndarray) -> pin.SE3:
    """cMo of a camera at eye_o looking at target_o, image up toward up_o (all in o)."""
    z = target_o - eye_o
    z = z / np.linalg.norm(z)
    x = np.cross(-up_o, z)
    x = x / np.linalg.norm(x)
    return pin.SE3(np.column_stack([x, np.cross(z, x), z]), eye_o).inverse()


def axis_c(cMo: pin.SE3) -> tuple[np.ndarray, np.ndarray]:
    """The can's axis in c: (centre (3,), unit direction (3,) of o's z), from its cMo."""
    return cMo.translation.copy(), cMo.rotation[:, 2].copy()


__all__ = ["ModelTracker", "axis_c"]
