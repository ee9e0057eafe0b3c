"""Geometry of the things the eye camera looks at, and the texture image of each plate.

Every target has an "image-like" frame, like the tray picture's o (DESIGN.md): origin at the
centre, x along the texture's columns, y along its rows, z = x × y pointing *into* the object.
A camera looking straight at the printed face sees it upright with cMo ≈ [I | (0, 0, d)].

- `FourBlobTarget` — the paper's hand target: four disc blobs at the corners of a 25 mm square,
  8 mm in diameter, the first one red (it fixes the order), the other three black, on a 40 mm
  white plate. Points in order: red at (-s/2, -s/2), then clockwise as seen from the front:
  (+s/2, -s/2), (+s/2, +s/2), (-s/2, +s/2).
- `ArucoTarget` — the fiducial alternative: an OpenCV `DICT_4X4_50` marker (id 1 left hand,
  id 2 right hand), 30 mm side (the black square), on the same 40 mm plate. Corners in OpenCV's
  order (top-left, top-right, bottom-right, bottom-left), i.e. the same order as the blobs.
- `PlanarPicture` — the tray picture, 0.24 m × 0.18 m (width × depth).
- `BoxModel` — 0.06 × 0.06 × 0.12 m, one texture per face (frame o: centre, z along the long
  axis, "up"; see `BoxModel.face_corners_o`).
- `CanModel` — a cylinder of radius 0.033 m, height 0.12 m, axis z, with a label wrapped around
  it (see `CanModel.label_point_o`).

Texture functions return BGR uint8 images; the mapping pixel ↔ metres is uniform: a pixel
(col, row) of an image of the face covers x ∈ [col, col+1)·(width_m / W) - width_m/2, same in y.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np

from servo.errors import ServoError

Side = Literal["left", "right"]
BoxFace = Literal["front", "back", "left", "right", "top", "bottom"]
BOX_FACES: tuple[BoxFace, ...] = ("front", "back", "left", "right", "top", "bottom")

#: BGR of the first (red) blob and of the other blobs, and of the plate.
RED_BGR = (30, 30, 220)
BLACK_BGR = (20, 20, 20)
WHITE_BGR = (245, 245, 245)


def square_corners(side: float) -> np.ndarray:
    """The corners (4, 3) of a square of `side` metres centred in its frame, z = 0.

    Order: (-s/2, -s/2), (+s/2, -s/2), (+s/2, +s/2), (-s/2, +s/2): top-left, top-right,
    bottom-right, bottom-left of the texture (OpenCV's ArUco order, and the blobs' order).
    """
    h = side / 2.0
    return np.array([[-h, -h, 0.0], [h, -h, 0.0], [h, h, 0.0], [-h, h, 0.0]])


def _check_size(size_px: int, what: str) -> int:
    if not isinstance(size_px, (int, np.integer)) or size_px < 16:
        raise ServoError(f"{what}: size_px must be an integer >= 16, got {size_px!r}")
    return int(size_px)


@dataclass(frozen=True, slots=True, kw_only=True)
class FourBlobTarget:
    """The paper's 4-blob hand target (frame h at the square's centre, z into the plate)."""

    side: float = 0.025
    """Centre-to-centre distance of neighbouring blobs (m)."""
    blob_diameter: float = 0.008
    """Diameter of each disc (m)."""
    plate_size: float = 0.040
    """Side of the square white plate (m)."""

    def __post_init__(self) -> None:
        if not (0 < self.blob_diameter < self.side < self.plate_size):
            raise ServoError(
                "FourBlobTarget needs 0 < blob_diameter < side < plate_size, got "
                f"{self.blob_diameter}, {self.side}, {self.plate_size}"
            )
        if self.side + self.blob_diameter > self.plate_size:
            raise ServoError("FourBlobTarget: blobs would overflow the plate")

    @property
    def points_h(self) -> np.ndarray:
        """Blob centres (4, 3) in frame h (m); row 0 is the red blob, then clockwise."""
        return square_corners(self.side)

    def texture(self, size_px: int = 400) -> np.ndarray:
        """The plate's image (size_px, size_px, 3) BGR uint8, the plate filling the image."""
        n = _check_size(size_px, "FourBlobTarget.texture")
        scale = 16  # draw at 16× sub-pixel precision for round discs
        img = np.full((n, n, 3), WHITE_BGR, np.uint8)
        m_per_px = self.plate_size / n
        radius = self.blob_diameter / 2 / m_per_px
        for i, (x, y, _) in enumerate(self.points_h):
            col = (x + self.plate_size / 2) / m_per_px - 0.5
            row = (y + self.plate_size / 2) / m_per_px - 0.5
            cv2.circle(
                img,
                (int(round(col * scale)), int(round(row * scale))),
                int(round(radius * scale)),
                RED_BGR if i == 0 else BLACK_BGR,
                thickness=-1,
                lineType=cv2.LINE_AA,
                shift=4,
            )
        return img


@dataclass(frozen=True, slots=True, kw_only=True)
class ArucoTarget:
    """An ArUco hand target (frame h at the marker's centre, z into the plate)."""

    marker_id: int = 1
    """Marker id in `DICT_4X4_50` (1: left hand, 2: right hand)."""
    side: float = 0.030
    """Side of the marker's black square (m)."""
    plate_size: float = 0.040
    """Side of the square white plate (m)."""
    dictionary: int = cv2.aruco.DICT_4X4_50
    """OpenCV predefined dictionary."""

    def __post_init__(self) -> None:
        if not (0 <= self.marker_id < 50):
            raise ServoError(f"ArucoTarget.marker_id must be in [0, 50) for DICT_4X4_50, got {self.marker_id}")
        if not (0 < self.side < self.plate_size):
            raise ServoError(f"ArucoTarget needs 0 < side < plate_size, got {self.side}, {self.plate_size}")

    @classmethod
    def for_hand(cls, side: Side) -> ArucoTarget:
        """The target on the `side` hand: id 1 on the left, id 2 on the right."""
        ids = {"left": 1, "right": 2}
        if side not in ids:
            raise ServoError(f"side must be 'left' or 'right', got {side!r}")
        return cls(marker_id=ids[side])

    @property
    def corners_h(self) -> np.ndarray:
        """Marker corners (4, 3) in frame h (m), OpenCV order: TL, TR, BR, BL."""
        return square_corners(self.side)

    def texture(self, size_px: int = 400) -> np.ndarray:
        """The plate's image (size_px, size_px, 3) BGR uint8, the plate filling the image."""
        n = _check_size(size_px, "ArucoTarget.texture")
        m = int(round(n * self.side / self.plate_size))
        dictionary = cv2.aruco.getPredefinedDictionary(self.dictionary)
        # Generate at the marker's cell resolution, then upscale with nearest neighbour: crisp cells.
        cells = dictionary.markerSize + 2
        marker = cv2.aruco.generateImageMarker(dictionary, self.marker_id, cells)
        marker = cv2.resize(marker, (m, m), interpolation=cv2.INTER_NEAREST)
        img = np.full((n, n, 3), WHITE_BGR, np.uint8)
        o = (n - m) // 2
        img[o : o + m, o : o + m] = np.where(marker[..., None] > 127, WHITE_BGR, BLACK_BGR).astype(np.uint8)
        return img


@dataclass(frozen=True, slots=True, kw_only=True)
class PlanarPicture:
    """The tray picture: a planar texture of known size (frame o at its centre, z into the tray)."""

    width: float = 0.24
    """Extent along x, the texture's columns (m)."""
    height: float = 0.18
    """Extent along y, the texture's rows, from the far edge toward Romeo (m)."""

    def __post_init__(self) -> None:
        if not (self.width > 0 and self.height > 0):
            raise ServoError(f"PlanarPicture size must be > 0, got {self.width} × {self.height}")

    @property
    def corners_o(self) -> np.ndarray:
        """Picture corners (4, 3) in o (m): TL, TR, BR, BL of the texture."""
        w, h = self.width / 2, self.height / 2
        return np.array([[-w, -h, 0.0], [w, -h, 0.0], [w, h, 0.0], [-w, h, 0.0]])

    def pixel_to_o(self, uv: np.ndarray, texture_shape: tuple[int, ...]) -> np.ndarray:
        """Points (N, 3) in o (m) of texture pixels uv (N, 2) (col, row) of a texture of that shape."""
        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        rows, cols = texture_shape[:2]
        x = (uv[:, 0] + 0.5) * (self.width / cols) - self.width / 2
        y = (uv[:, 1] + 0.5) * (self.height / rows) - self.height / 2
        return np.stack([x, y, np.zeros_like(x)], axis=1)


@dataclass(frozen=True, slots=True, kw_only=True)
class BoxModel:
    """A textured box; frame o at its centre, x and y across, z along its length ("up").

    Faces: front +x, back -x, left +y, right -y, top +z, bottom -z. Each face texture is seen
    upright from outside with its rows going down (-z) on the side faces; its own frame f has x
    along the columns, y along the rows, z into the box.
    """

    size: tuple[float, float, float] = (0.06, 0.06, 0.12)
    """Extents along x, y, z (m)."""

    def __post_init__(self) -> None:
        if len(self.size) != 3 or not all(s > 0 for s in self.size):
            raise ServoError(f"BoxModel.size must be three lengths > 0, got {self.size!r}")

    def face_corners_o(self, face: BoxFace) -> np.ndarray:
        """The face's corners (4, 3) in o (m), in texture order TL, TR, BR, BL.

        TL is the texture's pixel (0, 0), TR its last column of row 0, and so on.
        """
        a, b, c = (s / 2 for s in self.size)
        corners = {
            "front": [[a, -b, c], [a, b, c], [a, b, -c], [a, -b, -c]],
            "back": [[-a, b, c], [-a, -b, c], [-a, -b, -c], [-a, b, -c]],
            "left": [[a, b, c], [-a, b, c], [-a, b, -c], [a, b, -c]],
            "right": [[-a, -b, c], [a, -b, c], [a, -b, -c], [-a, -b, -c]],
            "top": [[-a, -b, c], [-a, b, c], [a, b, c], [a, -b, c]],
            "bottom": [[a, -b, -c], [a, b, -c], [-a, b, -c], [-a, -b, -c]],
        }
        if face not in corners:
            raise ServoError(f"face must be one of {BOX_FACES}, got {face!r}")
        return np.array(corners[face], dtype=float)

    def face_size(self, face: BoxFace) -> tuple[float, float]:
        """(width, height) of the face's texture in metres (columns, rows)."""
        P = self.face_corners_o(face)
        return float(np.linalg.norm(P[1] - P[0])), float(np.linalg.norm(P[3] - P[0]))

    def face_point_o(self, face: BoxFace, uv: np.ndarray, texture_shape: tuple[int, ...]) -> np.ndarray:
        """Points (N, 3) in o of pixels uv (N, 2) (col, row) of that face's texture."""
        P = self.face_corners_o(face)
        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        rows, cols = texture_shape[:2]
        s = (uv[:, 0:1] + 0.5) / cols
        t = (uv[:, 1:2] + 0.5) / rows
        return P[0] + s * (P[1] - P[0]) + t * (P[3] - P[0])

    def face_normal_o(self, face: BoxFace) -> np.ndarray:
        """Outward unit normal (3,) of the face, in o."""
        P = self.face_corners_o(face)
        n = np.cross(P[3] - P[0], P[1] - P[0])
        return n / np.linalg.norm(n)


@dataclass(frozen=True, slots=True, kw_only=True)
class CanModel:
    """A cylinder with a wrapped label; frame o at its centre, z along the axis ("up").

    The label's column u covers the angle θ = 2π (u + 0.5) / W about +z from +x (counter-clockwise
    seen from above, so the label reads left to right from outside), its rows go from the top
    rim (z = +h/2) down to the bottom rim.
    """

    radius: float = 0.033
    """Radius (m)."""
    height: float = 0.12
    """Height (m)."""

    def __post_init__(self) -> None:
        if not (self.radius > 0 and self.height > 0):
            raise ServoError(f"CanModel needs radius > 0 and height > 0, got {self.radius}, {self.height}")

    @property
    def circumference(self) -> float:
        """2πr (m): the label's width."""
        return 2 * np.pi * self.radius

    def label_point_o(self, uv: np.ndarray, texture_shape: tuple[int, ...]) -> np.ndarray:
        """Points (N, 3) in o of pixels uv (N, 2) (col, row) of the label texture."""
        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        rows, cols = texture_shape[:2]
        theta = 2 * np.pi * (uv[:, 0] + 0.5) / cols
        z = self.height / 2 - (uv[:, 1] + 0.5) * self.height / rows
        return np.stack([self.radius * np.cos(theta), self.radius * np.sin(theta), z], axis=1)

    def label_normal_o(self, uv: np.ndarray, texture_shape: tuple[int, ...]) -> np.ndarray:
        """Outward unit normals (N, 3) in o at label pixels uv (N, 2)."""
        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        theta = 2 * np.pi * (uv[:, 0] + 0.5) / texture_shape[1]
        return np.stack([np.cos(theta), np.sin(theta), np.zeros_like(theta)], axis=1)


def hand_target(kind: Literal["blobs", "aruco"], side: Side) -> FourBlobTarget | ArucoTarget:
    """The target fixed on the `side` hand: the 4-blob target, or ArUco id 1 (left) / 2 (right)."""
    if kind == "blobs":
        if side not in ("left", "right"):
            raise ServoError(f"side must be 'left' or 'right', got {side!r}")
        return FourBlobTarget()
    if kind == "aruco":
        return ArucoTarget.for_hand(side)
    raise ServoError(f"hand target kind must be 'blobs' or 'aruco', got {kind!r}")
