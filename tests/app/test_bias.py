"""CalibrationBias: the believed model differs from the true one exactly as the bias says."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from app.robot.bias import CalibrationBias, believed_intrinsics, believed_model, believed_wMh, error_se3
from app.robot.description import ModelError, romeo_urdf_text
from app.robot.romeo import ARM, CAMERA_FRAME, LEFT_EYE_INTRINSICS, WRIST_FRAME

ALL_FRAMES = [WRIST_FRAME["left"], WRIST_FRAME["right"], CAMERA_FRAME["left"], CAMERA_FRAME["right"],
              "LElbowRollLink", "HeadRollLink", "LEyePitchLink"]


@pytest.fixture(scope="module")
def paper_model():
    return believed_model(CalibrationBias.paper())


def _poses(model, q, frames):
    data = model.create_data()
    model.forward(data, q)
    return {f: model.tMf(data, f) for f in frames}


def test_no_bias_gives_the_identical_model(romeo_model, rng):
    assert CalibrationBias.none().joint_origins() == {}
    believed = believed_model(CalibrationBias.none())
    assert believed.joint_names == romeo_model.joint_names
    for q in (romeo_model.neutral(), romeo_model.random_q(rng)):
        true, mine = _poses(romeo_model, q, ALL_FRAMES), _poses(believed, q, ALL_FRAMES)
        for f in ALL_FRAMES:
            assert np.array_equal(true[f].homogeneous, mine[f].homogeneous), f
    assert believed_intrinsics(LEFT_EYE_INTRINSICS, CalibrationBias.none()) == LEFT_EYE_INTRINSICS


def test_paper_preset_is_3cm_2deg_40px_10px():
    bias = CalibrationBias.paper()
    assert bias.cMe_error == pytest.approx((0.03, 0.03, 0.03) + (math.radians(2),) * 3)
    assert bias.wMh_error["left"] == bias.wMh_error["right"] == bias.cMe_error
    assert (bias.d_focal_px, bias.d_principal_px) == (40.0, 10.0)
    assert bias.joint_offsets == {} and bias.link_length_scale == 1.0
    half = CalibrationBias.paper(scale=0.5)
    assert half.cMe_error == pytest.approx(tuple(0.5 * e for e in bias.cMe_error))
    assert half.d_focal_px == 20.0 and CalibrationBias.paper(scale=0).is_zero


def test_paper_bias_moves_the_cameras_by_delta_and_leaves_the_arms(romeo_model, paper_model, rng):
    """tMĉ(q) = tMc(q) · δ for both eyes, every other frame unchanged."""
    delta = error_se3(CalibrationBias.paper().cMe_error)
    for q in (romeo_model.neutral(), romeo_model.random_q(rng), romeo_model.random_q(rng)):
        true, mine = _poses(romeo_model, q, ALL_FRAMES), _poses(paper_model, q, ALL_FRAMES)
        for side in ("left", "right"):
            c = CAMERA_FRAME[side]
            assert mine[c].isApprox(true[c] * delta, 1e-12), c
            np.testing.assert_allclose((true[c].inverse() * mine[c]).translation, [0.03] * 3, atol=1e-12)
        for f in set(ALL_FRAMES) - set(CAMERA_FRAME.values()):
            assert mine[f].isApprox(true[f], 1e-12), f


def test_believed_intrinsics_add_the_pixel_errors():
    cam = believed_intrinsics(LEFT_EYE_INTRINSICS, CalibrationBias.paper())
    assert cam.px == pytest.approx(LEFT_EYE_INTRINSICS.px + 40) and cam.py == pytest.approx(LEFT_EYE_INTRINSICS.py + 40)
    assert cam.u0 == pytest.approx(LEFT_EYE_INTRINSICS.u0 + 10) and cam.v0 == pytest.approx(LEFT_EYE_INTRINSICS.v0 + 10)


def test_believed_hand_target_is_nominal_times_delta():
    wMh = pin.SE3(pin.exp3(np.array([0.1, -0.2, 0.3])), np.array([0.05, 0.0, -0.02]))
    bias = CalibrationBias(wMh_error={"left": (0.01, 0, 0, 0, 0, 0.1)})
    assert believed_wMh(wMh, bias, "right").isApprox(wMh, 1e-15)
    M = believed_wMh(wMh, bias, "left")
    assert M.isApprox(wMh * pin.SE3(pin.exp3(np.array([0, 0, 0.1])), np.array([0.01, 0, 0])), 1e-12)


def test_joint_offset_is_an_encoder_offset(romeo_model, rng):
    """Believed kinematics at q equal the true ones at q + θ₀."""
    offsets = {"LElbowRoll": 0.05, "NeckYaw": -0.02, "LEyePitch": 0.03}
    believed = believed_model(CalibrationBias.none().with_kinematic_errors(joint_offsets=offsets))
    q = romeo_model.random_q(rng, margin=0.1)
    shifted = romeo_model.q_from_dict({n: q[romeo_model.q_index(n)] + v for n, v in offsets.items()}, base=q)
    true, mine = _poses(romeo_model, shifted, ALL_FRAMES), _poses(believed, q, ALL_FRAMES)
    for f in ALL_FRAMES:
        assert mine[f].isApprox(true[f], 1e-12), f


def test_link_length_scale_scales_upper_arm_and_forearm(romeo_model):
    believed = believed_model(CalibrationBias.none().with_kinematic_errors(link_length_scale=1.1))
    q = romeo_model.q_from_dict({"LElbowRoll": -0.7, "RElbowRoll": 0.7})
    frames = ["LShoulderPitchLink", "LElbowRollLink", "l_wrist", "RShoulderPitchLink", "RElbowRollLink", "r_wrist"]
    true, mine = _poses(romeo_model, q, frames), _poses(believed, q, frames)
    for S in ("L", "R"):
        w = WRIST_FRAME["left" if S == "L" else "right"]
        for a, b in ((f"{S}ShoulderPitchLink", f"{S}ElbowRollLink"), (f"{S}ElbowRollLink", w)):
            d_true = np.linalg.norm(true[b].translation - true[a].translation)
            d_mine = np.linalg.norm(mine[b].translation - mine[a].translation)
            assert d_mine == pytest.approx(1.1 * d_true, rel=1e-12), (a, b)
        assert mine[f"{S}ShoulderPitchLink"].isApprox(true[f"{S}ShoulderPitchLink"], 1e-12)


def test_arm_chains_keep_their_jacobian_shape_under_bias(paper_model):
    data = paper_model.create_data()
    paper_model.forward(data, paper_model.neutral())
    assert paper_model.frame_jacobian(data, WRIST_FRAME["left"], ARM["left"]).shape == (6, 7)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"d_focal_px": float("nan")}, "d_focal_px must be finite"),
        ({"d_principal_px": 1e4}, "d_principal_px .* got 10000"),
        ({"cMe_error": (0.5, 0, 0, 0, 0, 0)}, r"translation must be within ±0.2 m"),
        ({"cMe_error": (0, 0, 0, 1.0, 0, 0)}, "rotation must be at most 0.5 rad"),
        ({"cMe_error": (0, 0, 0)}, "6-vector"),
        ({"wMh_error": {"middle": (0,) * 6}}, "'left' or 'right'"),
        ({"wMh_error": {"left": (np.nan,) * 6}}, "finite"),
        ({"joint_offsets": {"LKneePitch": 0.1}}, "unknown joint 'LKneePitch'"),
        ({"joint_offsets": {"LElbowRoll": 2.0}}, r"LElbowRoll.*±0.5 rad"),
        ({"link_length_scale": 0.0}, "link_length_scale"),
    ],
)
def test_bad_bias_is_refused_naming_the_value(kwargs, message):
    with pytest.raises(ModelError, match=message):
        CalibrationBias(**kwargs)


def test_bad_arguments_to_helpers_are_refused():
    with pytest.raises(ValueError, match="scale"):
        CalibrationBias.paper(scale=-1)
    with pytest.raises(ValueError, match="CalibrationBias"):
        believed_model({"d_focal_px": 1})
    with pytest.raises(ValueError, match="side"):
        believed_wMh(pin.SE3.Identity(), CalibrationBias.none(), "up")


def test_extrinsic_error_accepts_an_se3():
    delta = pin.SE3(pin.exp3(np.array([0.01, 0.02, -0.03])), np.array([0.01, -0.02, 0.005]))
    bias = CalibrationBias(cMe_error=delta)
    assert error_se3(bias.cMe_error).isApprox(delta, 1e-12)
    assert "CameraLeftEye_optical_joint" in romeo_urdf_text(bias.joint_origins())


def test_equal_biases_are_equal_hashable_and_share_a_model():
    a = CalibrationBias.paper().with_kinematic_errors(joint_offsets={"NeckYaw": 0.01})
    b = CalibrationBias.paper().with_kinematic_errors(joint_offsets={"NeckYaw": 0.01})
    assert a == b and hash(a) == hash(b) and a != CalibrationBias.paper()
    assert believed_model(a) is believed_model(b)
