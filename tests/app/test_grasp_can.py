"""The can demo (§IV-A.2 of [Claudio16]).

Closed loop, on the simulated robot with the paper's calibration bias (judged from the simulator's
truth): the can is grasped, raised, put back where it stood, the hand opened and withdrawn; turned
about its axis, the hand closes where it closes on the unturned can. Teaching the can's grasp by
vision again gives the shipped one.

The 5-DOF cylinder task (eq. 11-12) as the can demo runs it (`GraspSequence._grasp_law` with the can's record), on the
kinematics with a perfect eye (poses from the model: no images): turning the can about its axis
leaves the hand's final pose unchanged, a 6-DOF PBVS turns the hand with it, and the cylinder task's
hand path is the shorter."""

import numpy as np
import pinocchio as pin
import pytest

from app.control.grasp import GraspConfig
from app.control.laws import Kinematics
from app.control.put_back import PutBackSequence
from app.objects import LearnedGrasp, load_grasp, object_spec
from app.robot.model import RomeoModel
from app.robot.romeo import ARM, CAMERA_FRAME
from app.robot.sim import scene
from app.robot.sim.holding import ready_posture

DT = 1.0 / 15.0
SIDE = "left"
CAN = object_spec("can")


def _closing(stop_at_close: bool):
    """An on_frame hook that keeps the true hand pose when the hand closes (evaluation only)."""
    seen: dict = {}

    def on_frame(loop, result, sim):
        seen["end"] = (sim.truth().tMh(SIDE), sim.truth().tMo("can"))
        if result.phase == "close" and "tMh" not in seen:
            seen["tMh"] = sim.truth().tMh(SIDE)
            seen["tMo"] = sim.truth().tMo("can")
            return stop_at_close
        return False

    return seen, on_frame


@pytest.fixture(scope="module")
def paper_run():
    from app.control.grasp_run import GraspRunConfig, run_grasp

    seen, on_frame = _closing(stop_at_close=False)
    return run_grasp(GraspRunConfig(task="can", bias="paper", max_time_s=60), on_frame=on_frame), seen


@pytest.mark.long(36)
def test_the_can_is_grasped_raised_and_put_back_with_the_paper_bias(paper_run):
    """The whole can demo with the paper's calibration errors: the cylinder PBVS converges (7 mm, 3°
    as the controller measures it), the hand truly holds the can (the grasp rule), and at the end the
    can stands free and upright on the table within 2 cm of where it stood, the hand open and up.
    The true grasp error is bounded by what the rule lets a hand hold from the top (`TOP_OFFSET`,
    `MAX_PALM_ANGLE`)."""
    from app.control.judges import PUT_BACK_TOLERANCE_M
    from app.robot.sim.grasp import MAX_PALM_ANGLE, TOP_OFFSET

    r, seen = paper_run
    assert r.failure is None and r.phase == "done", r
    assert r.truth.grasped and r.truth.outcome["put_back"], r
    assert r.closing.final_error_mm < 7.0 and r.closing.final_error_deg < 3.0, r
    assert r.closing.truth_grasp_error_mm < 1000 * TOP_OFFSET and r.closing.truth_grasp_error_deg < MAX_PALM_ANGLE, r
    assert r.truth.outcome["put_back_offset_mm"] < 1000 * PUT_BACK_TOLERANCE_M, r
    assert r.track_losses == 0 and r.min_joint_limit_margin_rad > 0.0, r
    tMh, tMo = seen["end"]  # withdrawn: the open hand well above where it held the can
    assert tMh.translation[2] - tMo.translation[2] > load_grasp(CAN).oMh.translation[2] + 0.05, (tMh, tMo)


def test_a_turned_can_is_grasped_with_the_hand_where_it_closes_on_the_unturned_one(paper_run):
    """The can turned 0.6 rad (34°) about its axis, same bias: the hand closes (truth) within a few
    degrees of where it closed on the unturned can, not turned with it: the rotation about the axis
    is free. Each closing is where the controller measures its error within the can's tolerance
    (7 mm) of the same believed grasp, so the two are within twice that of one another (over yaws
    0.4-0.8 rad: 3.8-8.3 mm at 240 Hz physics, 4.0-8.1 mm at 120 Hz; a hand turned with the can
    would be 34° off)."""
    from app.control.grasp_run import GraspRunConfig, run_grasp

    _, straight = paper_run
    seen, on_frame = _closing(stop_at_close=True)
    r = run_grasp(GraspRunConfig(task="can", bias="paper", object_yaw=0.6, max_time_s=40), on_frame=on_frame)
    assert "tMh" in seen, r
    assert r.closing.final_error_mm < 7.0 and r.closing.final_error_deg < 3.0, r
    mm, deg = _diff(straight["tMh"], seen["tMh"])
    assert mm < 2000 * CAN.tolerance_m and deg < 3.0, (mm, deg)
    turn = pin.log3(straight["tMo"].rotation.T @ seen["tMo"].rotation)[2]
    assert abs(turn - 0.6) < 0.05, turn  # the can really was turned


class _NoPerception:
    intrinsics = None

    def reset(self):
        pass


def _servo(model, feature: str, yaw: float, steps: int = 450):
    """Servo the left hand to the can (at the grasp spot, turned by yaw) from the ready posture; returns
    the final tMh and the hand target's path length (m)."""
    data = model.create_data()
    wMh = scene.HAND_TARGET_wMh[SIDE]
    grip = pin.SE3(pin.rpy.rpyToMatrix(0, 0, -1.0), np.array([0.0, 0.0, CAN.height / 2 + 0.005]))
    oMh = grip * pin.SE3(np.eye(3), scene.GRASP_POINT_w).inverse() * wMh
    seq = PutBackSequence("can", CAN, model, wMh, _NoPerception(), LearnedGrasp(object="can", oMh=oMh),
                          GraspConfig(), feature=feature)
    spot = object_spec("box").rest.xy  # (the box's rest place: kinematics only, a perfect eye)
    tMo = pin.SE3(pin.rpy.rpyToMatrix(0, 0, yaw), np.array([*spot, scene.TABLE_TOP_Z + CAN.height / 2]))
    q = model.q_from_dict(ready_posture())
    idx = model.indices(ARM[SIDE])
    # start near the grasp, as after the open-loop approach: 6 cm above and turned 0.3 rad
    upright = pin.SE3(np.eye(3), tMo.translation)  # the same start whatever the can's turn
    start = upright * pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.06])) * oMh * pin.SE3(pin.rpy.rpyToMatrix(0, 0, 0.3), np.zeros(3))
    from app.robot.sim.teacher import ik_arm

    q, _ = ik_arm(model, data, q, ARM[SIDE], "l_wrist", start * wMh.inverse(), pin.SE3.Identity())
    path, last = 0.0, None
    for k in range(steps):
        kin = Kinematics.at(model, data, q, arms=(SIDE,))
        tMc = kin.tMc
        cMh = tMc.inverse() * kin.tMw[SIDE] * wMh
        cMo = tMc.inverse() * tMo
        law = seq._grasp_law(kin, cMh, cMo, k * DT)
        q[idx] += np.clip(law.q_dot, -1.0, 1.0) * DT
        h = (kin.tMw[SIDE] * wMh).translation
        if last is not None:
            path += float(np.linalg.norm(h - last))
        last = h
    kin = Kinematics.at(model, data, q, arms=(SIDE,))
    return kin.tMw[SIDE] * wMh, path, law.e


def _diff(A, B):
    d = A.inverse() * B
    return 1000 * float(np.linalg.norm(d.translation)), float(np.degrees(np.linalg.norm(pin.log3(d.rotation))))


def test_a_turned_can_leaves_the_cylinder_tasks_final_hand_pose_unchanged_and_turns_a_6dof_pbvs():
    model = RomeoModel.build()
    straight, _, e = _servo(model, "cylinder", 0.0)
    turned, path_cyl, e_turned = _servo(model, "cylinder", 0.6)
    assert abs(e_turned[5]) < 1e-12  # r_z is zero throughout the cylinder task
    mm, deg = _diff(straight, turned)
    assert mm < 3.0 and deg < 2.0, (mm, deg)
    pbvs, path_pose, _ = _servo(model, "pose", 0.6)
    mm6, deg6 = _diff(straight, pbvs)
    assert deg6 > 25.0, deg6  # the 6-DOF PBVS turns the hand with the can (0.6 rad = 34°)
    assert path_cyl < path_pose, (path_cyl, path_pose)


def test_teaching_the_can_with_the_arm_limp_gives_the_shipped_grasp_and_the_true_one(tmp_path):
    """Teaching again (eq. 4, from the eye, the hand placed by the simulation's person, the can at its
    rest place) gives the shipped oMh* about the can's axis (a round object's frame has no heading:
    the hand target's height along the axis and distance from it within 2 mm, the hand's axis against
    the can's within 1°), and oMh* is the hand target's true pose on the can within 3 mm and, for the
    hand's axis against the can's, 1° (vision's error)."""
    from app.control.teach_run import TeachRunConfig, run_teach
    from app.robot.sim.teacher import SimTeacher, grip_oMg

    r = run_teach(TeachRunConfig(task="can", folder=str(tmp_path)), on_frame=SimTeacher(CAN))
    assert r.success, r
    taught, shipped = r.grasp, load_grasp(CAN)

    def about_axis(oMh):  # h's height along z_o and distance from the axis (m), z_h's angle to z_o (deg)
        t = oMh.translation
        return np.array([t[2], np.hypot(t[0], t[1])]), np.degrees(np.arccos(np.clip(oMh.rotation[2, 2], -1, 1)))

    (a, tilt_a), (b, tilt_b) = about_axis(taught.oMh), about_axis(shipped.oMh)
    assert np.max(np.abs(a - b)) < 2e-3 and abs(tilt_a - tilt_b) < 1.0, (a, b, tilt_a, tilt_b)
    true_oMh = grip_oMg(CAN) * pin.SE3(np.eye(3), scene.GRASP_POINT_w).inverse() * scene.HAND_TARGET_wMh[SIDE]
    e = true_oMh.inverse() * taught.oMh
    tilt = np.degrees(np.arccos(np.clip(true_oMh.rotation[:, 2] @ taught.oMh.rotation[:, 2], -1, 1)))
    assert np.linalg.norm(e.translation) < 3e-3 and tilt < 1.0, (e, tilt)


@pytest.mark.long(30)
def test_the_can_near_romeo_seen_from_high_above_is_detected_by_its_lid_grasped_and_raised():
    """The can at (0.30, 0): the eye, turned down as far as it goes, sees its axis within 21° of the
    ray, its label only at grazing angles, and its keypoints give no pose (the init phase ran out at
    30 s before). Its lid's ellipse gives it (`ModelTracker.can(..., lid_bgr=…)`): grasped and raised
    with the left hand (truth), the lift's check agreeing — the run is stopped there."""
    from app.control.grasp_run import GraspRunConfig, run_grasp

    def on_frame(loop, result, robot):
        return result.snapshot.lift.verdict == "held"

    r = run_grasp(GraspRunConfig(task="can", object_xy=(0.30, 0.0), hand="left", bias="paper", max_time_s=40),
                  on_frame=on_frame)
    assert r.lift_check == "held" and r.attempts == 1, r
    assert r.truth.grasped and r.truth.raised, r
    assert r.phase_times_s["init"] < 2.0, r.phase_times_s
