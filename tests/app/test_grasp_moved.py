"""The object moved during the servo, not only during the approach ([Claudio16] §IV-A: "the arm will
adjust reactively its pose if the box is moved during the grasping process"): 3 cm and 20° while the
hand closes in (within `HOLD_IN_C_M` of its grasp, the object's pose held in the eye's frame), the
sequence sees it moved by its fresh detections, follows it and grasps it where it now is — judged in
the simulator's truth. The scene is moved through the robot's scene interface (`Robot.scene()`, what
the browser's "Move the scene" calls), driven by the phase and the PBVS error, never by wall time."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from app.control.grasp import HOLD_IN_C_M
from app.control.grasp_run import GraspRunConfig, run_grasp
from app.robot.sim.grasp import MAX_PALM_ANGLE, TOP_OFFSET

MOVE_M = 0.03
MOVE_RAD = math.radians(20.0)


@pytest.mark.long(38)
def test_a_box_moved_3cm_and_20deg_while_the_hand_closes_in_is_followed_and_grasped():
    """Moved to Romeo's right (−y_t, away from the arm coming from his left: where the eye can see
    it beside the hand) and turned 20°, when the hand is 3.5 cm from its grasp."""
    moved: list[pin.SE3] = []
    closed: list[pin.SE3] = []
    turn_seen_deg: list[float] = []

    def on_frame(loop, result, robot):
        snap = result.snapshot
        if moved and snap.grasp_error is not None:  # what the PBVS saw of the turn (its θu)
            turn_seen_deg.append(math.degrees(float(np.linalg.norm(snap.grasp_error[3:]))))
        if result.phase == "close" and not closed:
            closed.append(robot.truth().tMo("box"))
        if (result.phase == "grasp" and not moved and snap.grasp_error is not None
                and np.linalg.norm(snap.grasp_error[:3]) < HOLD_IN_C_M - 0.005):  # closing in, the pose held
            tMo = robot.truth().tMo("box")
            yaw = math.atan2(tMo.rotation[1, 0], tMo.rotation[0, 0])
            robot.scene().place_object("box", (tMo.translation[0], tMo.translation[1] - MOVE_M), yaw + MOVE_RAD)
            moved.append(tMo)
        return result.phase == "lift"

    r = run_grasp(GraspRunConfig(task="box", bias="none", max_time_s=45), on_frame=on_frame)
    assert moved, "the hand never closed in"
    assert max(turn_seen_deg) > 15.0, "the move was not seen: the PBVS error never showed the turn"
    assert r.truth.grasped and r.attempts == 1, r  # followed, not missed and tried again
    shift = closed[0].translation[:2] - moved[0].translation[:2]
    turn = math.degrees(abs(pin.log3(moved[0].rotation.T @ closed[0].rotation)[2]))
    assert np.linalg.norm(shift) > 0.8 * MOVE_M and turn > 15.0, (shift, turn)  # it was grasped where it was moved to
    # the hand closed on the box where it now is (truth at closing: tMo there), 3 cm from where it was
    assert r.closing.truth_grasp_error_mm < 1000 * TOP_OFFSET and r.closing.truth_grasp_error_deg < MAX_PALM_ANGLE, r


def test_only_a_pose_still_standing_on_the_table_counts_as_the_object_moved():
    """While the hand closes in, fresh detections of the half-covered object can agree on a wrong
    pose (the box at (0.42, 0.10), turned 60°, left hand, --bias fig8: twice turned 54°, its up axis
    tilted 26°, "moved", and the PBVS chased it to the end of the phase). A person moving the object
    slides it and turns it about the vertical: a fresh pose whose z_o is tilted past `MOVED_TILT_DEG`,
    or that stands higher or lower than the held one by `MOVED_HEIGHT_M`, is not counted; the same
    slide (3 cm, turned 20°) standing on the table is, at the second detection."""
    from types import SimpleNamespace

    from app.control.grasp import MOVED_HEIGHT_M, MOVED_TILT_DEG, GraspSequence, _Track
    from app.objects import object_spec

    held = pin.SE3(pin.rpy.rpyToMatrix(2.2, 0.1, 0.4), np.array([0.05, 0.08, 0.42]))  # the box seen from above
    seq = SimpleNamespace(spec=object_spec("box"), _track=_Track(held_in_c=True, cMo_hidden=held))

    def moved(oMo: pin.SE3) -> bool:
        return GraspSequence._moved(seq, held * oMo)

    slid = pin.SE3(pin.utils.rotate("z", MOVE_RAD), np.array([MOVE_M, 0.0, 0.0]))
    tilted = slid * pin.SE3(pin.utils.rotate("x", math.radians(MOVED_TILT_DEG + 5.0)), np.zeros(3))
    raised = pin.SE3(slid.rotation, slid.translation + [0.0, 0.0, MOVED_HEIGHT_M + 0.005])
    for wrong in (tilted, raised):
        assert not moved(wrong) and not moved(wrong) and not seq._track.moved_cMo
    assert not moved(slid) and moved(slid)  # the slide: counted, and agreed at the second
