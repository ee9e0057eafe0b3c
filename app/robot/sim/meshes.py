"""Light meshes for TinyRenderer: coarse hulls of Romeo's links, quads, strips, prisms, cylinders.

TinyRenderer's cost grows with the triangles it is given and with each triangle's screen bounding
box (it scans it): Romeo's meshes (up to 32 000 triangles) become hulls of 32 vertices, the
finger phalanges boxes, long thin shapes are cut into short segments.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pybullet as p

from app.robot.description import romeo_urdf_text
from servo.vision.targets import CanModel

VISIBLE_LINK = {"LElbowYawLink", "LWristRollLink", "LWristYawLink", "l_wrist",
                "RElbowYawLink", "RWristRollLink", "RWristYawLink", "r_wrist"}
"""Links of the render copy that keep their visuals (plus every finger and thumb link)."""


def _is_visible_link(name: str) -> bool:
    return name in VISIBLE_LINK or name[1:].startswith(("Finger", "Thumb"))


HULL_VERTICES = 32
"""Vertices kept on each link's hull (farthest-point sampled): TinyRenderer's cost is per triangle."""


def _coarse_hull(mesh, n: int):
    """The convex hull of `n` of the mesh hull's vertices, chosen by farthest-point sampling."""
    import trimesh

    hull = mesh.convex_hull
    points = np.asarray(hull.vertices)
    if len(points) <= n:
        return hull
    chosen = [int(np.argmax(np.linalg.norm(points - points.mean(0), axis=1)))]
    distance = np.linalg.norm(points - points[chosen[0]], axis=1)
    for _ in range(n - 1):
        k = int(np.argmax(distance))
        chosen.append(k)
        distance = np.minimum(distance, np.linalg.norm(points - points[k], axis=1))
    return trimesh.convex.convex_hull(points[chosen])


def hull_mesh(path: str, *, box: bool = False) -> Path:
    """The convex hull (or, box=True, the oriented bounding box) of a mesh file, as an .obj in
    the cache folder (made once, with trimesh).

    Romeo's meshes have up to 32 000 triangles; their hulls a few hundred, which TinyRenderer
    draws an order of magnitude faster; the finger phalanges (18 links) become boxes. At
    0.3–0.5 m from the eye the difference is a few pixels on the fingers' concave sides.
    """
    import hashlib
    import tempfile

    import trimesh

    source = Path(path)
    digest = hashlib.sha256(f"{source.resolve()}:{source.stat().st_size}:{box}:{HULL_VERTICES}".encode()).hexdigest()[:12]
    folder = Path(tempfile.gettempdir()) / "romeo-maze" / "hulls"
    folder.mkdir(parents=True, exist_ok=True)
    out = folder / f"{source.stem}-{digest}.obj"
    if not out.is_file():
        mesh = trimesh.load(str(source), force="mesh")
        tmp = folder / f".{out.stem}.{id(mesh)}.obj"
        simple = mesh.bounding_box_oriented if box else _coarse_hull(mesh, HULL_VERTICES)
        simple.export(str(tmp))
        tmp.replace(out)
    return out


def render_urdf_text() -> str:
    """The derived URDF for the render client: no collisions, visuals only on `VISIBLE_LINK`s and
    fingers, each mesh replaced by its convex hull (`hull_mesh`)."""
    robot = ET.fromstring(romeo_urdf_text().split("\n", 2)[2])
    for link in robot.findall("link"):
        for collision in link.findall("collision"):
            link.remove(collision)
        if not _is_visible_link(link.get("name")):
            for visual in link.findall("visual"):
                link.remove(visual)
        finger = link.get("name")[1:].startswith(("Finger", "Thumb"))
        for mesh in link.iter("mesh"):
            mesh.set("filename", str(hull_mesh(mesh.get("filename"), box=finger)))
    return ET.tostring(robot, encoding="unicode")


def quad_shape(client: int, corners: np.ndarray, texture: int | None, rgba=(1, 1, 1, 1)) -> int:
    """A visual shape: the quad (4, 3) TL, TR, BR, BL (texture pixel (0, 0) at TL), both faces."""
    uvs = [[0, 1], [1, 1], [1, 0], [0, 0]]  # OpenGL: v = 0 is the texture's last row
    n = np.cross(corners[1] - corners[0], corners[3] - corners[0])
    n = -n / np.linalg.norm(n)  # toward the viewer of the textured side
    shape = p.createVisualShape(p.GEOM_MESH, vertices=corners.tolist(), indices=[0, 2, 1, 0, 3, 2, 0, 1, 2, 0, 2, 3],
                                uvs=uvs, normals=[n.tolist()] * 4, rgbaColor=list(rgba), physicsClientId=client)
    return shape


def prism_shape(client: int, radius: float, length: float, sides: int, rgba) -> int:
    """A closed low-poly cylinder along z, centred (PyBullet's own cylinder has many more triangles)."""
    vertices, normals, indices = [], [], []
    for k in range(sides):
        a = 2 * np.pi * k / sides
        for z in (length / 2, -length / 2):
            vertices.append([radius * np.cos(a), radius * np.sin(a), z])
            normals.append([np.cos(a), np.sin(a), 0.0])
    for k in range(sides):
        i, j = 2 * k, 2 * ((k + 1) % sides)
        indices += [i, i + 1, j + 1, i, j + 1, j]
    for k in range(1, sides - 1):  # the two caps, as fans
        indices += [0, 2 * k, 2 * (k + 1), 1, 2 * (k + 1) + 1, 2 * k + 1]
    return p.createVisualShape(p.GEOM_MESH, vertices=vertices, indices=indices, normals=normals,
                               rgbaColor=list(rgba), physicsClientId=client)

def strip_shape(client: int, a: np.ndarray, b: np.ndarray, height: float, rgba, segments: int) -> int:
    """A vertical strip from (a, 0) to (b, 0) down to z = height (the tray's side), cut into
    `segments` quads: TinyRenderer scans each triangle's screen bounding box, so a long thin
    triangle costs as much as a large one."""
    vertices, indices, normals = [], [], []
    d = b - a
    n = np.array([d[1], -d[0], 0.0]) / np.linalg.norm(d)  # outward for a counter-clockwise loop
    for k in range(segments + 1):
        xy = a + d * k / segments
        vertices += [[xy[0], xy[1], 0.0], [xy[0], xy[1], height]]
        normals += [n.tolist(), n.tolist()]
    for k in range(segments):
        i = 2 * k
        indices += [i, i + 1, i + 3, i, i + 3, i + 2, i, i + 3, i + 1, i, i + 2, i + 3]
    return p.createVisualShape(p.GEOM_MESH, vertices=vertices, indices=indices, normals=normals,
                               rgbaColor=list(rgba), physicsClientId=client)

def cylinder_shape(client: int, can: CanModel, n: int) -> int:
    vertices, uvs, normals, indices = [], [], [], []
    for k in range(n + 1):
        theta = 2 * np.pi * k / n
        for z, v in ((can.height / 2, 1.0), (-can.height / 2, 0.0)):
            vertices.append([can.radius * np.cos(theta), can.radius * np.sin(theta), z])
            uvs.append([k / n, v])
            normals.append([np.cos(theta), np.sin(theta), 0.0])
    for k in range(n):
        a, b, c2, d = 2 * k, 2 * k + 1, 2 * k + 2, 2 * k + 3
        indices += [a, b, d, a, d, c2]
    return p.createVisualShape(p.GEOM_MESH, vertices=vertices, indices=indices, uvs=uvs, normals=normals,
                               physicsClientId=client)

# ------------------------------------------------------------------ rendering
