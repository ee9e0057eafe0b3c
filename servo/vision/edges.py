"""Sub-pixel corners of a dark quadrilateral on a bright surround, from its four straight edges.

Corner detectors are biased by blur and by the corner's angle (≈ 0.5 px at 320×240 on a 30 mm
marker). Edges are better: along each side, intensity profiles across the edge are sampled
(bilinear), the point where each crosses the mid-level between its dark and bright ends is
found by linear interpolation, a line is fitted to these points (total least squares), and the
corners are the intersections of neighbouring lines. Straight edges stay straight under
perspective, so this is exact up to noise.
"""

from __future__ import annotations

import cv2
import numpy as np


def _line_through(points: np.ndarray) -> np.ndarray:
    """Homogeneous line (3,) a·u + b·v + c = 0 fitted to points (N, 2) by total least squares."""
    c = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - c)
    n = vt[1]
    return np.array([n[0], n[1], -n @ c])


def refine_quad_corners(gray: np.ndarray, corners: np.ndarray, *, inner_px: float = 2.0,
                        outer_px: float = 3.0, step_px: float = 0.25, min_contrast: float = 40.0) -> np.ndarray | None:
    """Refined corners (4, 2) of a dark quad given rough corners (4, 2) in order around it.

    inner_px / outer_px: how far the profiles reach inside / outside the rough edge (pixels);
    keep inner_px below the dark border's width. Returns None when fewer than half the profiles
    show an edge of at least `min_contrast` grey levels, or the result moves a corner by more
    than 2 px (the rough corners were not this quad's).
    """
    corners = np.asarray(corners, dtype=np.float64).reshape(4, 2)
    centre = corners.mean(axis=0)
    offs = np.arange(-inner_px, outer_px + 1e-9, step_px)
    lines = []
    for k in range(4):
        a, b = corners[k], corners[(k + 1) % 4]
        length = float(np.linalg.norm(b - a))
        if length < 4:
            return None
        d = (b - a) / length
        n = np.array([d[1], -d[0]])
        if n @ ((a + b) / 2 - centre) < 0:
            n = -n  # outward
        ts = np.linspace(0.15, 0.85, max(5, int(length * 0.7 / 1.0)))
        base = a[None] + ts[:, None] * (b - a)[None]  # (S, 2)
        pts = base[:, None, :] + offs[None, :, None] * n[None, None, :]  # (S, P, 2)
        prof = cv2.remap(gray, pts[..., 0].astype(np.float32), pts[..., 1].astype(np.float32),
                         cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE).astype(np.float64)
        lo = prof[:, :3].mean(axis=1)
        hi = prof[:, -3:].mean(axis=1)
        good = hi - lo > min_contrast
        if good.sum() < max(3, len(ts) // 2):
            return None
        mid = (lo + hi) / 2
        found = []
        for s in np.nonzero(good)[0]:
            above = np.nonzero(prof[s] >= mid[s])[0]
            if len(above) == 0 or above[0] == 0:
                continue
            j = above[0]
            f0, f1 = prof[s, j - 1], prof[s, j]
            o = offs[j - 1] + step_px * (mid[s] - f0) / max(f1 - f0, 1e-9)
            found.append(base[s] + o * n)
        if len(found) < 3:
            return None
        lines.append(_line_through(np.array(found)))
    out = np.empty((4, 2))
    for k in range(4):
        p = np.cross(lines[(k - 1) % 4], lines[k])
        if abs(p[2]) < 1e-12:
            return None
        out[k] = p[:2] / p[2]
    if np.max(np.linalg.norm(out - corners, axis=1)) > 2.0:
        return None
    return out
