"""The open-loop approach ends where the believed model's IK says the arm reaches, not stretched.

A biased eye (`--bias paper`: the focal lengths 30 px long) sees the box at (0.42, 0.10), turned 60°,
3.6 cm farther and 1.5 cm lower than it stands, out of the left arm's believed reach. A resolved-rate
approach chasing that target ended with the elbow straight at its limit (the true joint 0.014 rad
from it): a singular arm, whose PBVS then asked ±1000 rad/s of the elbow and the wrist in opposite
phase and never moved the hand (the grasp phase's 30 s ran out, 2 mm of hand path). The approach now
goes in joint space to the IK's posture (`GraspSequence._approach_posture`), and the PBVS grasps the
box from there — judged in the simulator's truth (the hand holds it; the true joints). Where the IK
does not reach the aim (the right arm's, the box at (0.42, -0.10), turned 15°: stalled 18 cm off in a
local minimum, toward which a joint-space move swept the hand through the box), the aim is pulled
toward the torso until the arm reaches it with 0.1 rad of margin (`GraspSequence._short_of`) and the
approach goes there in joint space; the straight line in t it took before ended with RElbowYaw
0.03 rad from its limit (now ≥ 0.17), and the PBVS grasps it from there.
"""

from __future__ import annotations

import numpy as np
import pytest

from app.control.grasp_run import GraspRunConfig, run_grasp
from app.control.reach import LIMIT_MARGIN
from app.robot.romeo import ARM


@pytest.mark.parametrize("xy, yaw, hand", [((0.42, 0.10), 1.0472, "left"), ((0.42, -0.10), 0.2618, "right")],
                         ids=["iks-posture", "ik-stalls"])
def test_a_box_seen_at_the_edge_of_reach_is_approached_and_grasped(xy, yaw, hand):
    margins: dict[str, float] = {}

    def on_frame(loop, result, robot):
        if result.phase in ("approach", "grasp"):
            q = robot.truth().q()
            lo, hi = robot.position_limits(ARM[hand])
            qa = np.array([q[n] for n in ARM[hand]])
            margins[result.phase] = min(margins.get(result.phase, np.inf), float(np.min(np.minimum(qa - lo, hi - qa))))
        return result.phase == "lift"

    r = run_grasp(GraspRunConfig(task="box", object_xy=xy, object_yaw=yaw, hand=hand, bias="paper",
                                 max_time_s=40), on_frame=on_frame)
    assert r.truth.grasped, r  # the hand holds the box (truth)
    assert r.closing.time_to_grasp_s is not None and r.closing.time_to_grasp_s < 25.0, r
    # at the IK's posture, the true arm stayed clear of its limits (it was 0.014 rad, left; 0.03, right)
    assert margins["approach"] > LIMIT_MARGIN, margins
    if hand == "left":
        assert margins["grasp"] > LIMIT_MARGIN / 2, margins


def test_the_can_hidden_by_the_right_forearm_in_the_approach_is_still_grasped():
    """The can at (0.42, -0.10), the right hand: the open-loop approach sweeps the right forearm
    between the left eye and the can. Taken as lost, the arm stopped there, in front of it, and the
    init phase never saw it again (30 s ran out). The believed forearm on the line of sight says it is
    hidden, not lost (`BelievedArm.hides`): the approach goes on to where the can was seen, and the
    PBVS grasps it — the hand holds it in the simulator's truth. The run stops at the lift."""
    def on_frame(loop, result, robot):
        return result.phase == "lift"

    r = run_grasp(GraspRunConfig(task="can", object_xy=(0.42, -0.10), object_yaw=0.0, hand="right", bias="paper",
                                 max_time_s=40), on_frame=on_frame)
    assert r.truth.grasped, r  # the right hand holds the can (truth)
    assert r.as_dict()["track_losses"] == 0, r  # never taken as lost: no stop, no new detection
