"""RomeoModel: the reduced, torso-rooted kinematic model and its frame Jacobians."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from app.robot.model import ModelError, RomeoModel
from app.robot.romeo import ACTIVE_JOINTS, ARM, CAMERA_FRAME, GAZE, GAZE_CHAIN, TORSO_FRAME, WRIST_FRAME

# (frame, chain): the frames the controller differentiates
CASES = [
    (WRIST_FRAME["left"], ARM["left"]),
    (WRIST_FRAME["right"], ARM["right"]),
    (CAMERA_FRAME["left"], GAZE),
    (CAMERA_FRAME["right"], GAZE_CHAIN["right"]),
]


def _configurations(model: RomeoModel, rng: np.random.Generator, n: int = 5) -> list[np.ndarray]:
    return [model.neutral()] + [model.random_q(rng, margin=1e-3) for _ in range(n)]


def test_reduced_model_keeps_exactly_the_22_active_joints(romeo_model):
    assert romeo_model.nq == romeo_model.nv == 22
    assert set(romeo_model.joint_names) == set(ACTIVE_JOINTS)
    assert sorted(romeo_model.q_index(n) for n in ACTIVE_JOINTS) == list(range(22))


def test_torso_is_the_world_frame(romeo_model, rng):
    data = romeo_model.create_data()
    for q in _configurations(romeo_model, rng, 2):
        romeo_model.forward(data, q)
        assert romeo_model.tMf(data, TORSO_FRAME).isApprox(pin.SE3.Identity(), 1e-12)


def test_limits_are_the_urdfs_by_name(romeo_model):
    assert romeo_model.limits()["LEyeYaw"] == pytest.approx((-0.5236, 0.5236, 3.0))
    assert romeo_model.limits()["LElbowYaw"] == pytest.approx((-1.5708, 0.0, 4.0))
    np.testing.assert_allclose(romeo_model.q_max(["LEyePitch", "NeckYaw"]), [0.349, 1.5708])
    assert romeo_model.v_max(ARM["left"]).shape == (7,) and np.all(romeo_model.v_max() > 0)


def test_q_from_dict_sets_named_joints_and_round_trips(romeo_model):
    q = romeo_model.q_from_dict({"LElbowRoll": -0.5, "REyeYaw": 0.2})
    assert q[romeo_model.q_index("LElbowRoll")] == -0.5 and q[romeo_model.v_index("REyeYaw")] == 0.2
    assert np.count_nonzero(q) == 2
    assert romeo_model.q_from_dict(romeo_model.q_to_dict(q)).tolist() == q.tolist()
    q2 = romeo_model.q_from_dict({"NeckYaw": 0.1}, base=q)
    assert np.count_nonzero(q2) == 3


def test_bad_names_shapes_and_values_are_refused_clearly(romeo_model):
    data = romeo_model.create_data()
    with pytest.raises(ValueError, match="unknown joint 'LKneePitch'"):
        romeo_model.q_index("LKneePitch")
    with pytest.raises(ModelError, match=r"shape \(22,\)"):
        romeo_model.forward(data, np.zeros(21))
    with pytest.raises(ModelError, match="LWristYaw"):
        romeo_model.forward(data, romeo_model.q_from_dict({}) + np.where(
            np.arange(22) == romeo_model.q_index("LWristYaw"), np.nan, 0.0))
    with pytest.raises(ModelError, match="finite"):
        romeo_model.q_from_dict({"NeckYaw": float("inf")})
    romeo_model.forward(data, romeo_model.neutral())
    with pytest.raises(ModelError, match="unknown frame 'l_hand'"):
        romeo_model.tMf(data, "l_hand")
    with pytest.raises(ModelError, match="repeated"):
        romeo_model.frame_jacobian(data, "l_wrist", ("LShoulderPitch", "LShoulderPitch"))
    with pytest.raises(ModelError, match="reference"):
        romeo_model.frame_jacobian(data, "l_wrist", ARM["left"], reference=7)


def test_local_frame_jacobian_matches_finite_differences_of_poses(romeo_model, rng):
    """fJf[:, k] ≈ log6(fMf(q)⁻¹ · fMf(q + h e_k)) / h, central differences, h = 1e-6."""
    data, h = romeo_model.create_data(), 1e-6
    for q in _configurations(romeo_model, rng):
        for frame, chain in CASES:
            romeo_model.forward(data, q)
            J = romeo_model.frame_jacobian(data, frame, chain, pin.LOCAL)
            M0 = romeo_model.tMf(data, frame)
            assert J.shape == (6, len(chain))
            for k, name in enumerate(chain):
                dq = np.zeros(romeo_model.nq)
                dq[romeo_model.v_index(name)] = h
                romeo_model.forward(data, q + dq)
                Mp = romeo_model.tMf(data, frame)
                romeo_model.forward(data, q - dq)
                Mm = romeo_model.tMf(data, frame)
                fd = (pin.log6(M0.inverse() * Mp).vector - pin.log6(M0.inverse() * Mm).vector) / (2 * h)
                np.testing.assert_allclose(J[:, k], fd, atol=1e-7, err_msg=f"{frame} / {name}")


def test_world_jacobian_is_the_local_one_moved_to_the_torso(romeo_model, rng):
    data = romeo_model.create_data()
    for q in _configurations(romeo_model, rng, 2):
        romeo_model.forward(data, q)
        for frame, chain in CASES:
            tXf = romeo_model.tMf(data, frame).action
            np.testing.assert_allclose(romeo_model.frame_jacobian(data, frame, chain, pin.WORLD),
                                       tXf @ romeo_model.frame_jacobian(data, frame, chain, pin.LOCAL), atol=1e-12)


def test_jacobian_ignores_joints_outside_the_chain(romeo_model):
    """The left wrist does not move with the right arm or the head: those columns are zero."""
    data = romeo_model.create_data()
    romeo_model.forward(data, romeo_model.q_from_dict({"LElbowRoll": -0.4}))
    J = romeo_model.frame_jacobian(data, "l_wrist", ARM["right"] + GAZE)
    assert np.all(J == 0)


def _bullet_set(bullet, model: RomeoModel, q: np.ndarray) -> list[float]:
    import pybullet as p

    positions = []
    for name in bullet.movable:  # fingers, legs, TrunkYaw stay at 0
        value = float(q[model.q_index(name)]) if name in model.joint_names else 0.0
        p.resetJointState(bullet.body, bullet.joint_index[name], value, physicsClientId=bullet.client)
        positions.append(value)
    return positions


def test_frame_jacobian_matches_pybullet_on_the_same_urdf(romeo_model, bullet_romeo, rng):
    """PyBullet's calculateJacobian (world axes, at the link origin) against pinocchio's
    LOCAL_WORLD_ALIGNED frame Jacobian; the PyBullet world is base_link, 0.2 m below the torso
    with the same axes (TrunkYaw = 0)."""
    import pybullet as p

    cid, body = bullet_romeo.client, bullet_romeo.body
    torso = np.array(p.getLinkState(body, bullet_romeo.link_index[TORSO_FRAME], computeForwardKinematics=True,
                                    physicsClientId=cid)[4])
    np.testing.assert_allclose(torso, [0, 0, 0.2], atol=1e-6)
    data = romeo_model.create_data()
    for q in _configurations(romeo_model, rng, 3):
        positions = _bullet_set(bullet_romeo, romeo_model, q)
        romeo_model.forward(data, q)
        for frame, chain in CASES:
            link = bullet_romeo.link_index[frame]
            state = p.getLinkState(body, link, computeForwardKinematics=True, physicsClientId=cid)
            np.testing.assert_allclose(np.array(state[4]) - torso, romeo_model.tMf(data, frame).translation,
                                       atol=1e-6)
            # PyBullet 3.2.7's calculateJacobian takes the point in the URDF link frame (its docs
            # say the centre-of-mass frame; l_wrist's COM is 7 cm off, and that would not match)
            zeros = [0.0] * len(positions)
            lin, ang = p.calculateJacobian(body, link, [0.0, 0.0, 0.0], positions, zeros, zeros,
                                           physicsClientId=cid)
            cols = [bullet_romeo.movable.index(n) for n in chain]
            J_bullet = np.vstack([np.array(lin)[:, cols], np.array(ang)[:, cols]])
            J = romeo_model.frame_jacobian(data, frame, chain, pin.LOCAL_WORLD_ALIGNED)
            np.testing.assert_allclose(J, J_bullet, atol=1e-5, err_msg=frame)
