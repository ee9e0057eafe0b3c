"""The augmented-reality overlay: the maze and the ball drawn on a camera image in perspective.

The maze is 3-D geometry in the maze frame m (metres): the tray plane is z = 0 and z points into
the tray, so the walls rise toward −z. It is placed in the camera with cMm (the tracked picture's
pose cMo composed with oMm) and projected with the intrinsics by `cv2.projectPoints`:

    X_c = cRm·X_m + ctm,    (u, v) = (u0 + px·X/Z, v0 + py·Y/Z)

Walls are boxes `wall_height` tall (merged runs of wall cells), drawn face by face from the
farthest (painter's order, back faces culled); holes are dark discs and goal cells a green
region, on the plane; the ball is a shaded sphere resting on the plane (centre at z = −r). Parts
behind the camera are left out, parts outside the image are clipped by OpenCV; a camera behind
the tray (on its +z side) sees nothing drawn.
"""

from __future__ import annotations

import cv2
import numpy as np

from game.errors import GameError
from game.gravity import Pose, as_matrix
from game.level import WALL, LevelSpec, cell_to_maze, wall_boxes
from servo.camera import CameraIntrinsics

#: Points nearer than this to the camera plane are not drawn (metres).
NEAR = 0.01
WALL_BGR = np.array([215.0, 190.0, 160.0])
WALL_EDGE_BGR = (86.0, 76.0, 64.0)
GOAL_BGR = (60, 200, 60)
HOLE_BGR = (25, 20, 20)
BALL_BGR = np.array([170.0, 170.0, 180.0])
_SHIFT = 4  # sub-pixel bits for cv2 drawing


def _pose(cMm: Pose) -> np.ndarray:
    M = as_matrix(cMm)
    if M.shape != (4, 4) or not np.all(np.isfinite(M)):
        raise GameError(f"cMm must be a finite 4×4 pose or a pinocchio SE3, got shape {M.shape}")
    if not np.allclose(M[:3, :3] @ M[:3, :3].T, np.eye(3), atol=1e-6):
        raise GameError("cMm's rotation block is not a rotation matrix (R·Rᵀ ≠ I)")
    return M


def maze_to_image(cMm: Pose, intrinsics: CameraIntrinsics, X_m: np.ndarray) -> np.ndarray:
    """Pixels (N, 2) of points X_m (N, 3) of the maze frame m, by cv2.projectPoints (no distortion).

    Points behind the camera get NaN.
    """
    M = _pose(cMm)
    X_m = np.asarray(X_m, dtype=float).reshape(-1, 3)
    rvec, _ = cv2.Rodrigues(M[:3, :3])
    uv, _ = cv2.projectPoints(X_m, rvec, M[:3, 3].copy(), intrinsics.K, None)
    uv = uv.reshape(-1, 2)
    Z = X_m @ M[2, :3] + M[2, 3]
    uv[Z < NEAR] = np.nan
    return uv


def _fill(image: np.ndarray, uv: np.ndarray, color, edge=None) -> None:
    """Fill the polygon uv (N, 2) pixels (skipped if any vertex is behind the camera: NaN)."""
    if not np.all(np.isfinite(uv)):
        return
    pts = np.clip(np.round(uv * (1 << _SHIFT)), -(2**28), 2**28).astype(np.int32).reshape(-1, 1, 2)
    cv2.fillPoly(image, [pts], color, lineType=cv2.LINE_AA, shift=_SHIFT)
    if edge is not None:
        cv2.polylines(image, [pts], True, edge, 1, cv2.LINE_AA, _SHIFT)


def draw_maze(
    image: np.ndarray,
    cMm: Pose,
    intrinsics: CameraIntrinsics,
    level: LevelSpec,
    ball_m: np.ndarray | None = None,
    *,
    wall_height: float = 0.010,
    hole_radius: float = 0.4,
) -> np.ndarray:
    """A copy of the BGR image (H, W, 3) uint8 with the level drawn at cMm (the maze in the camera).

    ball_m: the ball's centre (x, y) in the maze frame (metres), or None to leave it out.
    wall_height: metres above the picture; hole_radius: a hole's opening in cells (as the physics).
    """
    image = np.asarray(image)
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
        raise GameError(f"the image must be a BGR uint8 array (H, W, 3), got {image.dtype} {image.shape}")
    if image.shape[:2] != (intrinsics.height, intrinsics.width):
        raise GameError(
            f"the image is {image.shape[1]}×{image.shape[0]} but the intrinsics are for "
            f"{intrinsics.width}×{intrinsics.height}: use intrinsics.scaled(width, height)"
        )
    M = _pose(cMm)
    out = image.copy()
    mRc = M[:3, :3].T
    camera_m = -mRc @ M[:3, 3]  # the camera's centre in m
    if camera_m[2] >= 0:  # behind the tray's plane (z of m points into the tray)
        return out
    s, h = level.cell, wall_height

    # On the plane: goal cells (one translucent layer), then holes.
    goals = []
    for cell in sorted(level.goals):
        x, y = cell_to_maze(level, cell)
        a, b = s / 2, -s / 2
        goals.append([[x + b, y + b, 0], [x + a, y + b, 0], [x + a, y + a, 0], [x + b, y + a, 0]])
    if goals:
        layer = out.copy()
        uv = maze_to_image(M, intrinsics, np.array(goals)).reshape(-1, 4, 2)
        for quad in uv:
            _fill(layer, quad, GOAL_BGR)
        cv2.addWeighted(layer, 0.55, out, 0.45, 0.0, dst=out)
    angles = np.linspace(0, 2 * np.pi, 32, endpoint=False)
    for cell in sorted(level.holes):
        x, y = cell_to_maze(level, cell)
        rim = np.stack([x + hole_radius * s * np.cos(angles), y + hole_radius * s * np.sin(angles), 0 * angles], 1)
        _fill(out, maze_to_image(M, intrinsics, rim), HOLE_BGR)

    # Above the plane: wall faces and the ball, farthest first.
    quads, normals = _wall_faces(level, h)
    centres = quads.mean(axis=1)
    to_camera = camera_m - centres
    visible = np.einsum("ij,ij->i", normals, to_camera) > 0  # back faces culled
    quads, normals, to_camera = quads[visible], normals[visible], to_camera[visible]
    uv = maze_to_image(M, intrinsics, quads.reshape(-1, 3)).reshape(-1, 4, 2)
    dist = np.linalg.norm(to_camera, axis=1)
    direction = to_camera / dist[:, None]
    shade = np.where(normals[:, 2] == 0, 0.45 + 0.3 * np.abs(np.einsum("ij,ij->i", normals, direction)), 1.0)
    items: list[tuple[float, int]] = [(float(d), i) for i, d in enumerate(dist)]
    centre = None
    if ball_m is not None:
        b = np.asarray(ball_m, dtype=float)
        if b.shape != (2,) or not np.all(np.isfinite(b)):
            raise GameError(f"ball_m must be 2 finite numbers (x, y) in metres, got {ball_m!r}")
        centre = np.array([b[0], b[1], -level.ball_radius])
        items.append((float(np.linalg.norm(camera_m - centre)), -1))
    items.sort(key=lambda it: -it[0])
    for _, i in items:
        if i >= 0:
            _fill(out, uv[i], tuple(float(c) for c in WALL_BGR * shade[i]), edge=WALL_EDGE_BGR)
        else:
            _draw_ball(out, M, intrinsics, centre, level.ball_radius)
    return out


def _wall_faces(level: LevelSpec, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Wall faces as quads (F, 4, 3) in m with outward normals (F, 3): the tops of the wall runs,
    and one side face per wall-cell edge that borders a cell which is not a wall."""
    quads, normals = [], []
    for x0, y0, x1, y1 in wall_boxes(level):
        quads.append([[x0, y0, -h], [x1, y0, -h], [x1, y1, -h], [x0, y1, -h]])
        normals.append([0.0, 0.0, -1.0])
    s = level.cell
    for r, row in enumerate(level.grid):
        for c, sym in enumerate(row):
            if sym != WALL:
                continue
            x, y = cell_to_maze(level, (r, c))
            xa, xb, ya, yb = x - s / 2, x + s / 2, y - s / 2, y + s / 2
            for (dr, dc), (ax, ay), (bx, by) in (
                ((-1, 0), (xa, ya), (xb, ya)),
                ((0, 1), (xb, ya), (xb, yb)),
                ((1, 0), (xb, yb), (xa, yb)),
                ((0, -1), (xa, yb), (xa, ya)),
            ):
                if level.symbol((r + dr, c + dc)) == WALL and 0 <= r + dr < level.rows and 0 <= c + dc < level.cols:
                    continue
                quads.append([[ax, ay, 0.0], [bx, by, 0.0], [bx, by, -h], [ax, ay, -h]])
                normals.append([float(dc), float(dr), 0.0])
    return np.array(quads, dtype=float).reshape(-1, 4, 3), np.array(normals, dtype=float).reshape(-1, 3)


def _draw_ball(image: np.ndarray, M: np.ndarray, intrinsics: CameraIntrinsics, centre_m: np.ndarray, r: float) -> None:
    X_c = M[:3, :3] @ centre_m + M[:3, 3]
    if X_c[2] < NEAR + r:
        return
    u, v = intrinsics.project(X_c)
    radius = intrinsics.px * r / X_c[2]
    if not (np.isfinite(u) and np.isfinite(v)) or abs(u) > 1e5 or abs(v) > 1e5:
        return
    f = 1 << _SHIFT
    for k, frac in enumerate((1.0, 0.8, 0.55, 0.3)):
        shade = BALL_BGR * (0.55 + 0.22 * k)
        off = (1.0 - frac) * 0.45 * radius
        cx, cy = int(round((u - off) * f)), int(round((v - off) * f))
        color = tuple(float(min(c, 255)) for c in shade)
        cv2.circle(image, (cx, cy), max(1, int(round(radius * frac * f))), color, -1, cv2.LINE_AA, _SHIFT)
