"""The derived URDF: Romeo's eye joints inserted, loadable by pinocchio, PyBullet and yourdfpy."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from app.robot.description import (
    OPTICAL_ROTATION,
    ModelError,
    cached_urdf_path,
    joint_axis,
    joint_origin,
    mesh_root,
    romeo_urdf_element,
    romeo_urdf_path,
    romeo_urdf_text,
    source_urdf_path,
)

EYE_JOINTS = {  # name: (parent link, child link, axis, lower, upper)
    "LEyeYaw": ("HeadRollLink", "LEyeYawLink", (0, 0, 1), -0.5236, 0.5236),
    "LEyePitch": ("LEyeYawLink", "LEyePitchLink", (0, 1, 0), -0.349, 0.349),
    "REyeYaw": ("HeadRollLink", "REyeYawLink", (0, 0, 1), -0.5236, 0.5236),
    "REyePitch": ("REyeYawLink", "REyePitchLink", (0, 1, 0), -0.349, 0.349),
}


def _joints(text: str) -> dict[str, ET.Element]:
    return {j.get("name"): j for j in ET.fromstring(text.split("\n", 2)[2]).findall("joint")}


def test_eye_joints_are_revolute_with_their_parents_axes_and_limits():
    joints = _joints(romeo_urdf_text())
    for name, (parent, child, axis, lower, upper) in EYE_JOINTS.items():
        j = joints[name]
        assert j.get("type") == "revolute"
        assert j.find("parent").get("link") == parent
        assert j.find("child").get("link") == child
        np.testing.assert_allclose(joint_axis(name), axis)
        assert float(j.find("limit").get("lower")) == lower
        assert float(j.find("limit").get("upper")) == upper
        assert float(j.find("limit").get("velocity")) > 0


def test_camera_frames_hang_from_the_eye_links():
    joints = _joints(romeo_urdf_text())
    for side, S in (("Left", "L"), ("Right", "R")):
        for suffix in ("joint", "optical_joint"):
            j = joints[f"Camera{side}Eye_{suffix}"]
            assert j.get("type") == "fixed"
            assert j.find("parent").get("link") == f"{S}EyePitchLink"
        M = joint_origin(f"Camera{side}Eye_optical_joint")
        np.testing.assert_allclose(M.rotation, OPTICAL_ROTATION, atol=1e-12)
        np.testing.assert_allclose(M.translation, [0.01299, 0, 0], atol=1e-12)


def test_mesh_paths_are_absolute_and_exist():
    root = ET.fromstring(romeo_urdf_text().split("\n", 2)[2])
    files = {m.get("filename") for m in root.iter("mesh")}
    assert files, "the URDF should have meshes"
    assert not any(f.startswith("package://") for f in files)
    for f in files:
        assert Path(f).is_absolute() and Path(f).is_file(), f
        assert Path(f).is_relative_to(mesh_root())


def test_urdf_path_is_named_by_content_and_reused():
    path = romeo_urdf_path()
    assert path.read_text() == romeo_urdf_text()
    mtime = path.stat().st_mtime_ns
    assert romeo_urdf_path() == path and path.stat().st_mtime_ns == mtime
    variant = romeo_urdf_path({"LEyeYaw": joint_origin("LEyeYaw") * pin.SE3(np.eye(3), np.array([0, 0, 0.01]))})
    assert variant != path and variant.parent == path.parent


def test_cached_variant_files_hold_their_text_and_tag():
    root = romeo_urdf_element()
    root.find("joint").set("type", "fixed")
    text = ET.tostring(root, encoding="unicode")
    path = cached_urdf_path(text, "test")
    assert path.name.startswith("romeo-test-") and path.read_text() == text
    assert cached_urdf_path(text, "test") == path
    assert romeo_urdf_element().find("joint").get("type") == "revolute"  # a fresh copy each time
    with pytest.raises(ModelError, match="tag"):
        cached_urdf_path(text, "../x")


def test_optical_frame_at_zero_eye_angles_is_the_original_camera_frame():
    original = pin.buildModelFromUrdf(str(source_urdf_path()))
    derived = pin.buildModelFromXML(romeo_urdf_text())
    d0, d1 = original.createData(), derived.createData()
    pin.framesForwardKinematics(original, d0, pin.neutral(original))
    pin.framesForwardKinematics(derived, d1, pin.neutral(derived))
    for side in ("Left", "Right"):
        oMf = d0.oMf[original.getFrameId(f"Camera{side}Eye_frame")]
        oMc = d1.oMf[derived.getFrameId(f"Camera{side}Eye_optical_frame")]
        np.testing.assert_allclose(oMc.translation, oMf.translation, atol=1e-12)
        np.testing.assert_allclose(oMc.rotation, oMf.rotation @ OPTICAL_ROTATION, atol=1e-12)
        # the eye centre is 0.01299 m behind the camera, along the head's x
        oMe = d1.oMf[derived.getFrameId(f"{side[0]}EyePitchLink")]
        np.testing.assert_allclose(oMf.translation - oMe.translation, oMf.rotation @ [0.01299, 0, 0], atol=1e-12)


def test_positive_eye_yaw_turns_the_optical_axis_to_the_robots_left():
    model = pin.buildModelFromXML(romeo_urdf_text())
    data = model.createData()
    q = pin.neutral(model)
    q[model.idx_qs[model.getJointId("LEyeYaw")]] = 0.3
    pin.framesForwardKinematics(model, data, q)
    z = data.oMf[model.getFrameId("CameraLeftEye_optical_frame")].rotation[:, 2]
    np.testing.assert_allclose(z, [np.cos(0.3), np.sin(0.3), 0], atol=1e-9)


def test_derived_urdf_loads_in_pybullet_with_movable_eye_joints(bullet_romeo):
    import pybullet as p

    for name, (_, child, _, lower, upper) in EYE_JOINTS.items():
        info = p.getJointInfo(bullet_romeo.body, bullet_romeo.joint_index[name], physicsClientId=bullet_romeo.client)
        assert info[2] == p.JOINT_REVOLUTE and info[12].decode() == child
        assert info[8:10] == pytest.approx((lower, upper))
    assert "CameraLeftEye_optical_frame" in bullet_romeo.link_index


def test_derived_urdf_loads_in_yourdfpy():
    yourdfpy = pytest.importorskip("yourdfpy")
    robot = yourdfpy.URDF.load(str(romeo_urdf_path()), load_meshes=False)
    assert {"LEyeYaw", "LEyePitch", "REyeYaw", "REyePitch"} <= set(robot.actuated_joint_names)


def test_variant_changes_only_the_named_joint_origins():
    M = pin.SE3(pin.exp3(np.array([0.0, 0.0, 0.1])), np.array([0.01, 0.02, 0.03]))
    text = romeo_urdf_text({"CameraLeftEye_optical_joint": M})
    a, b = _joints(romeo_urdf_text()), _joints(text)
    assert a.keys() == b.keys()
    changed = [n for n in a if ET.tostring(a[n]) != ET.tostring(b[n])]
    assert changed == ["CameraLeftEye_optical_joint"]
    model = pin.buildModelFromXML(text)
    placement = model.frames[model.getFrameId("CameraLeftEye_optical_frame")].placement
    assert placement.isApprox(M, 1e-12)
    assert romeo_urdf_text({}) == romeo_urdf_text()


def test_variant_with_unknown_joint_or_bad_origin_is_refused():
    with pytest.raises(ValueError, match="unknown joint 'LEyeRoll'"):
        romeo_urdf_text({"LEyeRoll": pin.SE3.Identity()})
    with pytest.raises(ModelError, match="pinocchio.SE3"):
        romeo_urdf_text({"LEyeYaw": np.eye(4)})
    bad = pin.SE3.Identity()
    bad.translation = np.array([np.nan, 0, 0])
    with pytest.raises(ModelError, match="finite"):
        romeo_urdf_text({"LEyeYaw": bad})
    with pytest.raises(ModelError, match="unknown joint"):
        joint_origin("nope")
