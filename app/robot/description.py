"""Romeo's robot description: example-robot-data's URDF with the eye joints Romeo really has.

example-robot-data's `romeo.urdf` fixes each eye camera to the head (`CameraLeftEye_joint`,
parent `HeadRollLink`). The real Romeo moves its eyes, and the paper's gaze task uses them, so
at load time (never a hand-copied file) each eye's fixed joint is replaced by:

    HeadRollLink ─LEyeYaw (revolute, axis z, ±0.5236 rad)→ LEyeYawLink
                 ─LEyePitch (revolute, axis y, ±0.349 rad)→ LEyePitchLink      (the eye link e)
                 ─CameraLeftEye_joint (fixed)→ CameraLeftEye_frame
                 ─CameraLeftEye_optical_joint (fixed)→ CameraLeftEye_optical_frame   (camera c)

and the same for the right eye (`REyeYaw`, `REyePitch`, `CameraRightEye_*`). The optical frame
in the eye link is `eMc` = (R, t) with R = [[0,0,1],[-1,0,0],[0,-1,0]] (z forward, x right, y
down) and t = (0.01299, 0, 0) m; the eye centre sits 0.01299 m behind the original camera frame
along the head's x, so at zero eye angles the optical frame origin is where
`CameraLeftEye_frame` was.

Mesh `package://` paths become absolute paths under `mesh_root()`, so PyBullet, pinocchio and
yourdfpy/viser load the same file. `romeo_urdf_text(joint_origins=…)` gives a variant whose
named joints have other origins (the controller's believed model, `app.robot.bias`).

>>> text = romeo_urdf_text()
>>> "LEyeYaw" in text and "package://" not in text
True
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import os
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pinocchio as pin

from app.errors import RobotError

__all__ = [
    "EYE_JOINT_LIMITS",
    "EYE_OPTICAL_OFFSET",
    "OPTICAL_ROTATION",
    "ModelError",
    "joint_axis",
    "joint_origin",
    "mesh_root",
    "cached_urdf_path",
    "romeo_urdf_element",
    "romeo_urdf_path",
    "romeo_urdf_text",
    "source_urdf_path",
]

_SOURCE_RELPATH = "example-robot-data/robots/romeo_description/urdf/romeo.urdf"
_PACKAGE_PREFIX = "package://"

OPTICAL_ROTATION = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
"""Rotation of the optical frame c in the eye link e (columns: c's x, y, z axes in e)."""
EYE_OPTICAL_OFFSET = 0.01299
"""Distance from the eye's rotation centre to the optical centre along the eye's x axis (m)."""
EYE_JOINT_LIMITS: dict[str, tuple[float, float]] = {
    "LEyeYaw": (-0.5236, 0.5236),
    "LEyePitch": (-0.349, 0.349),
    "REyeYaw": (-0.5236, 0.5236),
    "REyePitch": (-0.349, 0.349),
}
"""Eye joint limits (lower, upper) in rad."""
_EYE_EFFORT = 1.0  # N·m
_EYE_VELOCITY = 3.0  # rad/s
_EYE_LINK_MASS = 1e-3  # kg: tiny, so that PyBullet keeps the eye links as movable links
_EYE_LINK_INERTIA = 1e-7  # kg·m²


class ModelError(RobotError, ValueError):
    """Bad input to Romeo's description or model (unknown joint or frame, bad q, bad bias).

    A `ValueError`, and a `RobotError` so that the CLI prints it on one line.
    """


def _share_dir() -> Path:
    """The cmeel prefix's `share` folder that holds example-robot-data."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as exc:  # pragma: no cover - install problem
        raise ModelError("the package example-robot-data is not installed (pip install example-robot-data)") from exc
    share = Path(dist.locate_file("cmeel.prefix/share")).resolve()
    if not (share / _SOURCE_RELPATH).is_file():  # pragma: no cover - install problem
        raise ModelError(f"example-robot-data has no {_SOURCE_RELPATH} under {share}")
    return share


def mesh_root() -> Path:
    """The folder `package://` mesh paths resolve from (`<cmeel.prefix>/share`)."""
    return _share_dir()


def source_urdf_path() -> Path:
    """example-robot-data's original `romeo.urdf` (fixed eyes, `package://` meshes)."""
    return _share_dir() / _SOURCE_RELPATH


def _fmt(values) -> str:
    return " ".join(repr(float(v)) if v != 0 else "0" for v in values)


def _set_origin(joint: ET.Element, M: pin.SE3) -> None:
    origin = joint.find("origin")
    if origin is None:
        origin = ET.SubElement(joint, "origin")
    origin.set("xyz", _fmt(M.translation))
    origin.set("rpy", _fmt(pin.rpy.matrixToRpy(M.rotation)))


def _get_origin(joint: ET.Element) -> pin.SE3:
    origin = joint.find("origin")
    if origin is None:
        return pin.SE3.Identity()
    xyz = np.array([float(s) for s in origin.get("xyz", "0 0 0").split()])
    rpy = np.array([float(s) for s in origin.get("rpy", "0 0 0").split()])
    return pin.SE3(pin.rpy.rpyToMatrix(rpy), xyz)


def _link(name: str, *, mass: float = 0.0, inertia: float = 0.0) -> ET.Element:
    link = ET.Element("link", name=name)
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "mass", value=repr(mass))
    ET.SubElement(inertial, "origin", rpy="0 0 0", xyz="0 0 0")
    i = repr(inertia)
    ET.SubElement(inertial, "inertia", ixx=i, ixy="0", ixz="0", iyy=i, iyz="0", izz=i)
    return link


def _joint(name: str, kind: str, parent: str, child: str, M: pin.SE3, axis: str | None = None,
           limits: tuple[float, float] | None = None) -> ET.Element:
    joint = ET.Element("joint", name=name, type=kind)
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)
    _set_origin(joint, M)
    if axis is not None:
        ET.SubElement(joint, "axis", xyz=axis)
    if limits is not None:
        ET.SubElement(joint, "limit", effort=repr(_EYE_EFFORT), lower=repr(limits[0]), upper=repr(limits[1]),
                      velocity=repr(_EYE_VELOCITY))
    return joint


def _insert_eye(robot: ET.Element, side: str) -> None:
    """Replace the fixed `Camera{Left,Right}Eye_joint` by the eye yaw/pitch joints (see module doc)."""
    S = side[0].upper()  # "L" or "R"
    cam = f"Camera{side}Eye"
    joints = {j.get("name"): j for j in robot.findall("joint")}
    fixed = joints.get(f"{cam}_joint")
    if fixed is None:
        raise ModelError(f"romeo.urdf has no joint {cam}_joint to replace")
    parent = fixed.find("parent").get("link")
    hMf = _get_origin(fixed)  # original camera frame in the head link
    f_in_e = pin.SE3(np.eye(3), np.array([EYE_OPTICAL_OFFSET, 0.0, 0.0]))
    hMe0 = hMf * f_in_e.inverse()  # eye centre: EYE_OPTICAL_OFFSET behind, along the head's x (R = I)
    yaw_link, eye_link = f"{S}EyeYawLink", f"{S}EyePitchLink"
    index = list(robot).index(fixed)
    robot.remove(fixed)
    new = [
        _link(yaw_link, mass=_EYE_LINK_MASS, inertia=_EYE_LINK_INERTIA),
        _joint(f"{S}EyeYaw", "revolute", parent, yaw_link, hMe0, "0 0 1", EYE_JOINT_LIMITS[f"{S}EyeYaw"]),
        _link(eye_link, mass=_EYE_LINK_MASS, inertia=_EYE_LINK_INERTIA),
        _joint(f"{S}EyePitch", "revolute", yaw_link, eye_link, pin.SE3.Identity(), "0 1 0",
               EYE_JOINT_LIMITS[f"{S}EyePitch"]),
        _joint(f"{cam}_joint", "fixed", eye_link, f"{cam}_frame", f_in_e),
        _link(f"{cam}_optical_frame"),
        _joint(f"{cam}_optical_joint", "fixed", eye_link, f"{cam}_optical_frame",
               pin.SE3(OPTICAL_ROTATION, np.array([EYE_OPTICAL_OFFSET, 0.0, 0.0]))),
    ]
    for k, element in enumerate(new):
        robot.insert(index + k, element)


def _absolute_meshes(robot: ET.Element, share: Path) -> None:
    for mesh in robot.iter("mesh"):
        filename = mesh.get("filename", "")
        if filename.startswith(_PACKAGE_PREFIX):
            path = share / filename[len(_PACKAGE_PREFIX):]
            mesh.set("filename", str(path))


@functools.lru_cache(maxsize=1)
def _nominal_text() -> str:
    share = _share_dir()
    robot = ET.parse(share / _SOURCE_RELPATH).getroot()
    for side in ("Left", "Right"):
        _insert_eye(robot, side)
    _absolute_meshes(robot, share)
    ET.indent(robot, space="  ")
    return '<?xml version="1.0" ?>\n<!-- Derived by romeo-maze (app.robot.description) from example-robot-data romeo.urdf: eye joints added. -->\n' + ET.tostring(robot, encoding="unicode") + "\n"


def _check_origin(name: str, M) -> pin.SE3:
    if not isinstance(M, pin.SE3):
        raise ModelError(f"joint origin for {name!r} must be a pinocchio.SE3, got {type(M).__name__}")
    if not (np.all(np.isfinite(M.translation)) and np.all(np.isfinite(M.rotation))):
        raise ModelError(f"joint origin for {name!r} must be finite, got\n{M}")
    if not np.allclose(M.rotation @ M.rotation.T, np.eye(3), atol=1e-9) or np.linalg.det(M.rotation) < 0:
        raise ModelError(f"joint origin for {name!r} has a rotation that is not orthonormal:\n{M.rotation}")
    return M


def romeo_urdf_text(joint_origins: Mapping[str, pin.SE3] | None = None) -> str:
    """The derived URDF (eye joints, absolute mesh paths) as XML text.

    joint_origins: optional {joint name: parentMjoint} placements (`pin.SE3`: pose of the joint
        frame in its parent link frame) replacing the named joints' `<origin>`. Gives the variant
        URDFs of the believed model; the nominal text is returned unchanged when it is empty.

    Raises `ModelError` (a `ValueError`) for an unknown joint name or a non-rigid origin.
    """
    text = _nominal_text()
    if not joint_origins:
        return text
    robot = ET.fromstring(text.split("\n", 2)[2])
    joints = {j.get("name"): j for j in robot.findall("joint")}
    for name, M in joint_origins.items():
        if name not in joints:
            raise ModelError(f"unknown joint {name!r}; the URDF's joints are: {', '.join(sorted(joints))}")
        _set_origin(joints[name], _check_origin(name, M))
    return ('<?xml version="1.0" ?>\n<!-- Variant of the derived Romeo URDF with modified joint origins (romeo-maze). -->\n'
            + ET.tostring(robot, encoding="unicode") + "\n")


@functools.lru_cache(maxsize=1)
def _nominal_joints() -> dict[str, ET.Element]:
    """The nominal URDF's joint elements by name (read only)."""
    robot = ET.fromstring(_nominal_text().split("\n", 2)[2])
    return {j.get("name"): j for j in robot.findall("joint")}


def _find_joint(name: str) -> ET.Element:
    joints = _nominal_joints()
    if name in joints:
        return joints[name]
    names = sorted(joints)
    raise ModelError(f"unknown joint {name!r}; the URDF's joints are: {', '.join(names)}")


def joint_origin(name: str) -> pin.SE3:
    """parentMjoint: the nominal `<origin>` of joint `name` in the derived URDF (pose in its parent link)."""
    return _get_origin(_find_joint(name))


def joint_axis(name: str) -> np.ndarray:
    """Unit axis (3,) of joint `name`, in the joint frame (URDF `<axis>`, default x)."""
    axis = _find_joint(name).find("axis")
    a = np.array([float(s) for s in (axis.get("xyz") if axis is not None else "1 0 0").split()])
    return a / np.linalg.norm(a)


def romeo_urdf_element(joint_origins: Mapping[str, pin.SE3] | None = None) -> ET.Element:
    """A fresh, modifiable `<robot>` element of `romeo_urdf_text(joint_origins)` (for further variants)."""
    return ET.fromstring(romeo_urdf_text(joint_origins).split("\n", 2)[2])


def romeo_urdf_path(joint_origins: Mapping[str, pin.SE3] | None = None) -> Path:
    """A file holding `romeo_urdf_text(joint_origins)`, for loaders that want a path (PyBullet).

    See `cached_urdf_path` for where and how it is written.
    """
    return cached_urdf_path(romeo_urdf_text(joint_origins))


def cached_urdf_path(text: str, tag: str = "") -> Path:
    """A file holding the URDF `text`: `<tempdir>/romeo-maze/romeo[-tag]-<sha256[:16]>.urdf`.

    Named by its content's hash, written atomically (temp file + rename, safe across processes)
    and reused when present with the same content.
    """
    if tag and not tag.replace("-", "").replace("_", "").isalnum():
        raise ModelError(f"tag must be letters, digits, '-' or '_', got {tag!r}")
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    folder = Path(tempfile.gettempdir()) / "romeo-maze"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / (f"romeo-{tag}-{digest}.urdf" if tag else f"romeo-{digest}.urdf")
    if path.is_file() and path.read_text() == text:
        return path
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".romeo-", suffix=".urdf")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
