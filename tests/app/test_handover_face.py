"""The hand-over hands only to a person's face: a "face" the detector finds on the table is none.

The box at (0.42, 0.10), the left hand, `--bias paper`: after the lift OpenCV's face detector fired
on the table's objects near the box's spot, a "face" whose hand-over point stood 0.11 m below the
table top; the arm carried the box there, opened the hand and the sequence said done — the box
never reached the person (a false success). A face whose hand-over point is not above where the
object stood (`handover.HANDOVER_ABOVE_REST`) is not a standing person's: the search goes on to
the person, who takes the box (the simulator's truth).
"""

from __future__ import annotations

import pytest

from app.control.grasp_run import GraspRunConfig, run_grasp


@pytest.mark.long(35)
def test_a_face_at_table_height_is_not_handed_to_and_the_person_gets_the_box():
    r = run_grasp(GraspRunConfig(task="box", object_xy=(0.42, 0.10), object_yaw=0.0, hand="left", bias="paper",
                                 max_time_s=60))
    assert r.phase == "done", r
    assert r.truth.grasped and r.truth.raised, r
    assert r.truth.outcome["delivered"], r  # in the person's hand (truth), not dropped where a false face was
