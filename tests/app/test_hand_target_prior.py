"""The hand target's pose is told apart from its look-alikes by where it was last seen, not by the
believed kinematics alone.

A small planar target allows more than one pose in an image (IPPE's two mirror solutions, a quad
of blobs that takes a dark spot of the object's texture under the hand); the tracker keeps the one
nearest its prior. Under Fig. 8's bias the believed kinematics put the target ≈ 7 cm off: at
(0.36, 0), the box turned 60°, right hand, that prior lay nearly halfway between two poses 2.5 cm
apart in depth, the measured target flipped between them every few frames and the PBVS stood 12 mm
off its goal for the grasp phase's 30 s. The prior is now the believed pose corrected by its error at
the last sighting, when that error is one a calibration can have (`GraspPerception.update_hand`,
`HAND_PRIOR_MAX_M`): the PBVS converges and the hand holds the box in the simulator's truth.
"""

from __future__ import annotations

import pytest

from app.control.grasp_run import GraspRunConfig, run_grasp


@pytest.mark.long(25)
def test_under_fig8s_bias_the_right_hand_target_does_not_flip_and_the_box_is_grasped():
    def on_frame(loop, result, robot):
        return result.phase == "lift"

    r = run_grasp(GraspRunConfig(task="box", object_xy=(0.36, 0.0), object_yaw=1.0472, hand="right", bias="fig8",
                                 max_time_s=40), on_frame=on_frame)
    assert r.truth.grasped, r  # the right hand holds the box (truth)
    assert r.closing.time_to_grasp_s is not None and r.closing.time_to_grasp_s < 20.0, r
