"""A circle of known radius from its image ellipse: its centre and plane normal in c (two solutions).

`disc_ellipses` finds the image ellipses of a plain disc of known colour (a can's lid) by colour;
`circle_poses` gives, for an ellipse, the circles of known radius it is the image of.

The ellipse's points x (pixels, homogeneous) satisfy xᵀ C x = 0; back-projected through K they
form the oblique cone Xᵀ Q X = 0, Q = Kᵀ C K, in the camera frame c. With Q's eigenvalues
λ1 ≥ λ2 > 0 > λ3 (Q's sign chosen so) and eigenvectors e1, e2, e3, a plane cuts the cone in a
circle exactly when its normal is ([Safaee-Rad92], [Kanatani93])

    n = ± √((λ1 − λ2)/(λ1 − λ3)) · e1 + √((λ2 − λ3)/(λ1 − λ3)) · e3,

two normals, one each side of the cone's axis: an image ellipse alone does not tell them apart
(a caller does, e.g. by what else it sees). For each normal, the cone's intersection with the
plane nᵀX = 1 is a circle; scaled to the known radius, its centre is the circle's centre in c.

>>> import numpy as np
>>> from servo.camera import CameraIntrinsics
>>> K = CameraIntrinsics(px=340.0, py=340.0, u0=160.0, v0=120.0, width=320, height=240)
>>> centre, normal = np.array([0.02, 0.05, 0.45]), np.array([0.0, -np.sin(1.0), -np.cos(1.0)])
>>> a = np.cross(normal, [1.0, 0, 0]); a /= np.linalg.norm(a); b = np.cross(normal, a)
>>> t = np.linspace(0, 2 * np.pi, 90, endpoint=False)
>>> rim = centre + 0.033 * (np.cos(t)[:, None] * a + np.sin(t)[:, None] * b)
>>> ellipse = ellipse_of_points(K.project(rim))
>>> found = circle_poses(ellipse, 0.033, K)
>>> min(float(np.linalg.norm(c - centre)) for c, _ in found) < 1e-4
True
>>> max(float(abs(n @ normal)) for _, n in found) > 1 - 1e-6
True
"""

from __future__ import annotations

from typing import NamedTuple

import cv2
import numpy as np
import numpy.typing as npt

from servo.camera import CameraIntrinsics
from servo.errors import ServoError


class Ellipse(NamedTuple):
    """An image ellipse: centre (u, v), semi-axes (a, b) and the first axis's angle (rad), in pixels."""

    centre: tuple[float, float]
    axes: tuple[float, float]
    angle: float

    def conic(self) -> npt.NDArray[np.float64]:
        """C (3, 3): the homogeneous pixels x of the ellipse satisfy xᵀ C x = 0."""
        (cu, cv), (a, b), th = self.centre, self.axes, self.angle
        c, s = np.cos(th), np.sin(th)
        T = np.array([[c, s, -(c * cu + s * cv)], [-s, c, s * cu - c * cv], [0.0, 0.0, 1.0]])  # pixel → ellipse frame
        return T.T @ np.diag([1.0 / a**2, 1.0 / b**2, -1.0]) @ T

    def points(self, n: int = 64) -> npt.NDArray[np.float64]:
        """n points (n, 2) on the ellipse, evenly in its parameter."""
        (cu, cv), (a, b), th = self.centre, self.axes, self.angle
        t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
        x, y = a * np.cos(t), b * np.sin(t)
        return np.column_stack([cu + np.cos(th) * x - np.sin(th) * y, cv + np.sin(th) * x + np.cos(th) * y])


def ellipse_of_points(uv: npt.ArrayLike) -> Ellipse:
    """The ellipse fitted to ≥ 5 image points (N, 2) (`cv2.fitEllipse`, least squares)."""
    uv = np.asarray(uv, dtype=np.float32).reshape(-1, 2)
    if len(uv) < 5:
        raise ServoError(f"an ellipse needs at least 5 points, got {len(uv)}")
    (cu, cv), (w, h), deg = cv2.fitEllipse(uv)
    return Ellipse((float(cu), float(cv)), (float(w) / 2.0, float(h) / 2.0), float(np.radians(deg)))


def disc_ellipses(bgr: np.ndarray, colour_bgr: tuple[float, float, float], *, min_area_px: float = 40.0,
                  max_residual_px: float = 1.0, max_candidates: int = 3) -> list[Ellipse]:
    """Image ellipses (largest first, at most `max_candidates`) of a plain disc of colour `colour_bgr`
    (0-255) in `bgr` (H, W, 3) uint8: its pixels by colour (HSV: saturation within 45 of the
    colour's, value at least 0.3 of its — shading darkens it —, and hue within 12 where the colour
    is saturated), opened by 3×3, each outer contour of ≥ `min_area_px` pixels fitted by an
    ellipse and kept where its points lie within `max_residual_px` of it (median; a region that
    other things cut or join is not an ellipse). The contour runs on the region's edge pixels, half a
    pixel inside its edge: the axes are grown by 0.5 px."""
    hsv = cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV)
    ref = cv2.cvtColor(np.uint8([[colour_bgr]]), cv2.COLOR_BGR2HSV)[0, 0].astype(int)
    s, v = hsv[..., 1].astype(np.int16), hsv[..., 2].astype(np.int16)
    mask = (np.abs(s - ref[1]) <= 45) & (v >= 0.3 * ref[2])
    if ref[1] > 60:
        dh = np.abs(hsv[..., 0].astype(np.int16) - ref[0])
        mask &= np.minimum(dh, 180 - dh) <= 12
    mask = cv2.morphologyEx(mask.astype(np.uint8) * 255, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    out = []
    for c in sorted(contours, key=cv2.contourArea, reverse=True)[:max_candidates]:
        if cv2.contourArea(c) < min_area_px or len(c) < 8:
            break
        e = ellipse_of_points(c.reshape(-1, 2))
        if min(e.axes) < 2.0:
            continue
        (cu, cv_), (a, b), th = e.centre, e.axes, e.angle
        d = c.reshape(-1, 2).astype(float) - [cu, cv_]
        x = d[:, 0] * np.cos(th) + d[:, 1] * np.sin(th)
        y = -d[:, 0] * np.sin(th) + d[:, 1] * np.cos(th)
        residual = np.abs(np.hypot(x / a, y / b) - 1.0) * np.sqrt(a * b)  # ≈ distance to the ellipse (px)
        if float(np.median(residual)) <= max_residual_px:
            out.append(Ellipse(e.centre, (a + 0.5, b + 0.5), th))
    return out


def circle_normals(ellipse: Ellipse, intrinsics: CameraIntrinsics) -> list[npt.NDArray[np.float64]]:
    """The two unit normals (3,) in c of the planes that cut the ellipse's cone in a circle, each
    pointing toward the camera (n · X < 0 for the circle's points X); one if the view is head-on."""
    K = intrinsics.K
    Q = K.T @ ellipse.conic() @ K
    w, V = np.linalg.eigh(Q)
    if (w > 0).sum() == 1:  # the sign that gives two positive eigenvalues
        w, V = -w[::-1], V[:, ::-1]
    l3, l2, l1 = w  # ascending: λ3 < 0 < λ2 ≤ λ1
    if not (l3 < 0.0 < l2 <= l1):
        raise ServoError(f"not the image of a circle in front of the camera (cone eigenvalues {w.tolist()})")
    e1, e3 = V[:, 2], V[:, 0]
    p, q = np.sqrt((l1 - l2) / (l1 - l3)), np.sqrt((l2 - l3) / (l1 - l3))
    normals = []
    for sign in ((1.0,) if p < 1e-9 else (1.0, -1.0)):
        n = sign * p * e1 + q * e3
        n /= np.linalg.norm(n)
        ray = np.linalg.solve(K, [*ellipse.centre, 1.0])  # a ray through the ellipse: the plane faces the camera
        normals.append(-n if n @ ray > 0 else n)
    return normals


def circle_poses(ellipse: Ellipse, radius: float, intrinsics: CameraIntrinsics
                 ) -> list[tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]]:
    """(centre (3,), normal (3,)) in c of the circles of `radius` (m) whose image is `ellipse`: one
    per `circle_normals`, the centre from the cone cut by the plane nᵀX = d, d set by the radius."""
    if not radius > 0:
        raise ServoError(f"radius must be > 0 (m), got {radius!r}")
    K = intrinsics.K
    rays = np.linalg.solve(K, np.column_stack([ellipse.points(), np.ones(64)]).T).T  # (64, 3)
    out = []
    for n in circle_normals(ellipse, intrinsics):
        X = rays / (rays @ n)[:, None] * -1.0  # on the plane nᵀX = -1 (n points to the camera: nᵀX < 0)
        u = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
        u /= np.linalg.norm(u)
        v = np.cross(n, u)
        P = np.column_stack([X @ u, X @ v])  # in the plane: a circle (Kåsa's algebraic fit)
        A = np.column_stack([2.0 * P, np.ones(len(P))])
        (cx, cy, k), *_ = np.linalg.lstsq(A, (P**2).sum(axis=1), rcond=None)
        rho = float(np.sqrt(k + cx * cx + cy * cy))
        centre = (cx * u + cy * v - n) * (radius / rho)  # the plane's point -n, scaled with the circle
        out.append((centre, n))
    return out


__all__ = ["Ellipse", "circle_normals", "circle_poses", "disc_ellipses", "ellipse_of_points"]
