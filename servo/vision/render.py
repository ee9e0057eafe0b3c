"""A small synthetic renderer for tests and benchmarks: textured planes and cylinders, exact truth.

Each output pixel casts a ray through the pinhole (K of the given intrinsics); the nearest
textured primitive it meets gives its colour (a z-buffer over primitives), sampled bilinearly
from a texture pre-filtered to the imaged scale, at `supersample`× resolution then averaged down
(area filter) — so edges are anti-aliased like a real camera's. Optional Gaussian blur and noise.

>>> import numpy as np, pinocchio as pin
>>> from servo.camera import CameraIntrinsics
>>> cam = CameraIntrinsics(px=342.643, py=342.729, u0=167.266, v0=122.068, width=320, height=240)
>>> tex = np.full((90, 120, 3), 200, np.uint8)
>>> plane = TexturedPlane.centred(tex, 0.24, 0.18)
>>> img = render(cam, [(pin.SE3(np.eye(3), np.array([0, 0, 0.4])), plane)])
>>> img.shape, int(img[120, 160, 0])
((240, 320, 3), 200)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import cv2
import numpy as np
import pinocchio as pin

from servo.camera import CameraIntrinsics
from servo.errors import ServoError


@dataclass(frozen=True, slots=True)
class TexturedPlane:
    """A flat rectangle: texture (H, W, 3) BGR, corners_o (4, 3) TL, TR, BR, BL in its frame (m)."""

    texture: np.ndarray
    corners_o: np.ndarray

    @classmethod
    def centred(cls, texture: np.ndarray, width: float, height: float) -> TexturedPlane:
        """A width × height rectangle centred in its frame, x along columns, y along rows, z = 0."""
        w, h = width / 2, height / 2
        return cls(texture, np.array([[-w, -h, 0.0], [w, -h, 0.0], [w, h, 0.0], [-w, h, 0.0]]))


@dataclass(frozen=True, slots=True)
class TexturedCylinder:
    """A cylinder about z of its frame, label (H, W, 3) wrapped as in `CanModel`, grey caps."""

    texture: np.ndarray
    radius: float
    height: float
    cap_bgr: tuple[int, int, int] = (170, 170, 175)


Primitive = TexturedPlane | TexturedCylinder


def _prefilter(texture: np.ndarray, factor: float) -> np.ndarray:
    """The texture shrunk by `factor` (>1) with an area filter, to avoid aliasing."""
    if factor <= 1.25:
        return texture
    h, w = texture.shape[:2]
    return cv2.resize(texture, (max(2, int(w / factor)), max(2, int(h / factor))), interpolation=cv2.INTER_AREA)


def _rays(cam: CameraIntrinsics, ss: int) -> np.ndarray:
    """Ray directions (H·ss, W·ss, 3) with z = 1, through sub-pixel centres."""
    u = (np.arange(cam.width * ss) + 0.5) / ss - 0.5
    v = (np.arange(cam.height * ss) + 0.5) / ss - 0.5
    x = (u - cam.u0) / cam.px
    y = (v - cam.v0) / cam.py
    X, Y = np.meshgrid(x, y)
    return np.stack([X, Y, np.ones_like(X)], axis=-1)


def _plane_hits(cMo: pin.SE3, plane: TexturedPlane, d: np.ndarray, focal: float):
    P = plane.corners_o @ cMo.rotation.T + cMo.translation
    eu, ev = P[1] - P[0], P[3] - P[0]
    n = np.cross(eu, ev)
    denom = d @ n
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (P[0] @ n) / denom
    X = d * t[..., None] - P[0]
    s = X @ eu / (eu @ eu)
    r = X @ ev / (ev @ ev)
    valid = (t > 1e-6) & (s >= 0) & (s < 1) & (r >= 0) & (r < 1)
    depth = np.where(valid, t, np.inf)
    size = np.linalg.norm(eu)
    z = max(float(np.mean(P[:, 2])), 1e-3)
    tex = _prefilter(plane.texture, plane.texture.shape[1] / max(size * focal / z, 1.0))
    th, tw = tex.shape[:2]
    return depth, tex, (s * tw - 0.5).astype(np.float32), (r * th - 0.5).astype(np.float32)


def _cylinder_hits(cMo: pin.SE3, cyl: TexturedCylinder, d: np.ndarray, focal: float):
    R, p = cMo.rotation, cMo.translation
    do = d @ R  # rays in o: R^T d
    q = -R.T @ p  # camera centre in o
    a = do[..., 0] ** 2 + do[..., 1] ** 2
    b = 2 * (q[0] * do[..., 0] + q[1] * do[..., 1])
    c = q[0] ** 2 + q[1] ** 2 - cyl.radius**2
    disc = b * b - 4 * a * c
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (-b - np.sqrt(np.maximum(disc, 0))) / (2 * a)
    zo = q[2] + t * do[..., 2]
    h2 = cyl.height / 2
    side = (disc > 0) & (t > 1e-6) & (np.abs(zo) <= h2)
    depth = np.where(side, t, np.inf)
    theta = np.mod(np.arctan2(q[1] + t * do[..., 1], q[0] + t * do[..., 0]), 2 * np.pi)
    z = max(float(p[2]), 1e-3)
    tex = _prefilter(cyl.texture, cyl.texture.shape[0] / max(cyl.height * focal / z, 1.0))
    th, tw = tex.shape[:2]
    mx = (theta / (2 * np.pi) * tw - 0.5).astype(np.float32)
    my = ((h2 - zo) / cyl.height * th - 0.5).astype(np.float32)
    # caps: plane z = ±h/2, inside the disc
    cap_depth = np.full(d.shape[:2], np.inf)
    for zc in (h2, -h2):
        with np.errstate(divide="ignore", invalid="ignore"):
            tc = (zc - q[2]) / do[..., 2]
        xc, yc = q[0] + tc * do[..., 0], q[1] + tc * do[..., 1]
        ok = (tc > 1e-6) & (xc**2 + yc**2 <= cyl.radius**2)
        cap_depth = np.where(ok & (tc < cap_depth), tc, cap_depth)
    return depth, tex, mx, my, cap_depth


def clutter_background(cam: CameraIntrinsics, rng: np.random.Generator, *, supersample: int = 1) -> np.ndarray:
    """A plausible background (H·ss, W·ss, 3) BGR: a shaded table with blurred random clutter."""
    h, w = cam.height * supersample, cam.width * supersample
    base = rng.uniform(60, 160)
    gy = np.linspace(-1, 1, h)[:, None, None] * rng.uniform(-30, 30)
    gx = np.linspace(-1, 1, w)[None, :, None] * rng.uniform(-30, 30)
    tint = rng.uniform(-15, 15, 3)
    img = np.clip(base + gx + gy + tint, 0, 255).astype(np.uint8).copy()
    for _ in range(int(rng.integers(8, 25))):
        colour = tuple(int(c) for c in rng.integers(0, 256, 3))
        cx, cy = int(rng.uniform(0, w)), int(rng.uniform(0, h))
        s = int(rng.uniform(5, 60) * supersample)
        if rng.random() < 0.5:
            cv2.rectangle(img, (cx - s, cy - s // 2), (cx + s, cy + s // 2), colour, -1)
        else:
            cv2.circle(img, (cx, cy), s // 2, colour, -1)
    k = 2 * supersample + 1
    return cv2.GaussianBlur(img, (k, k), 0)


def render(
    cam: CameraIntrinsics,
    items: Sequence[tuple[pin.SE3, Primitive]],
    *,
    background: np.ndarray | None = None,
    supersample: int = 2,
    blur_sigma_px: float = 0.0,
    noise_std: float = 0.0,
    rng: np.random.Generator | None = None,
) -> np.ndarray:
    """The image (H, W, 3) BGR uint8 seen by `cam` of primitives placed at cMo in c.

    items: (cMo, primitive) pairs. background: (H, W, 3) or (H·ss, W·ss, 3) BGR uint8, default
    mid grey. blur_sigma_px: Gaussian optical blur (output pixels). noise_std: additive Gaussian
    noise (grey levels), drawn from `rng`.
    """
    if supersample < 1:
        raise ServoError(f"supersample must be >= 1, got {supersample}")
    ss = int(supersample)
    H, W = cam.height * ss, cam.width * ss
    if background is None:
        out = np.full((H, W, 3), 128, np.uint8)
    elif background.shape[:2] == (H, W):
        out = background.copy()
    elif background.shape[:2] == (cam.height, cam.width):
        out = cv2.resize(background, (W, H), interpolation=cv2.INTER_LINEAR)
    else:
        raise ServoError(f"background must be {cam.width}×{cam.height} or {W}×{H}, got {background.shape}")
    d = _rays(cam, ss)
    focal = cam.px * ss
    zbuf = np.full((H, W), np.inf)
    for cMo, prim in items:
        if isinstance(prim, TexturedPlane):
            depth, tex, mx, my = _plane_hits(cMo, prim, d, focal)
        elif isinstance(prim, TexturedCylinder):
            depth, tex, mx, my, cap = _cylinder_hits(cMo, prim, d, focal)
            capm = cap < np.minimum(zbuf, depth)
            out[capm] = prim.cap_bgr
            zbuf = np.where(capm, cap, zbuf)
        else:
            raise ServoError(f"cannot render {type(prim).__name__}")
        m = depth < zbuf
        if not m.any():
            continue
        mode = cv2.BORDER_WRAP if isinstance(prim, TexturedCylinder) else cv2.BORDER_REPLICATE
        sample = cv2.remap(tex, mx, my, cv2.INTER_LINEAR, borderMode=mode)
        out[m] = sample[m]
        zbuf = np.where(m, depth, zbuf)
    if ss > 1:
        out = cv2.resize(out, (cam.width, cam.height), interpolation=cv2.INTER_AREA)
    if blur_sigma_px > 0:
        out = cv2.GaussianBlur(out, (0, 0), blur_sigma_px)
    if noise_std > 0:
        rng = rng if rng is not None else np.random.default_rng(0)
        out = np.clip(out + rng.normal(0, noise_std, out.shape), 0, 255).astype(np.uint8)
    return out


def look_at(eye_o: np.ndarray, target_o: np.ndarray = np.zeros(3), up_o: np.ndarray = np.array([0.0, -1.0, 0.0])) -> pin.SE3:
    """cMo of a camera at eye_o looking at target_o (both in o), image "up" toward up_o.

    Handy to place views: z_c points from the eye to the target, y_c (down) opposite to up_o.
    """
    eye_o, target_o, up_o = (np.asarray(a, dtype=float) for a in (eye_o, target_o, up_o))
    z = target_o - eye_o
    z /= np.linalg.norm(z)
    x = np.cross(-up_o, z)
    if np.linalg.norm(x) < 1e-9:
        raise ServoError("look_at: up_o is parallel to the viewing direction")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    oRc = np.stack([x, y, z], axis=1)
    oMc = pin.SE3(oRc, eye_o)
    return oMc.inverse()
