"""A box's grip may turn a little about the vertical: the reach takes the turn that keeps the wrist clear.

Romeo's WristYaw spans ±25° only. The box at (0.36, -0.10), turned 60°, taken by the right hand
square to its faces needs RWristYaw 0.05 rad from its limit, inside the joint-limit avoidance's
band (ρ = 0.1 of the range, 0.087 rad): there the avoidance and the PBVS fought — RElbowRoll and
RWristRoll in a limit cycle of ±0.8 rad/s for the 30 s of the grasp phase, the hand 5-7 mm from
its goal, short of the box's 3 mm, the wrist held at the band's full-strength edge. The box's
record allows the grip 10° off square (`turn_tolerance_deg`: the fingers still close on two
faces); where no square grip reaches with `SQUARE_MARGIN`, the reach (`app.control.reach.best_turn`)
takes the turn of the largest margin, 10° off, where every joint stays out of that band, and the
PBVS converges and grasps — in the simulator's truth. Where a square grip reaches with that margin
it is kept (a turned one can meet the box's top edges), and the sequence's second look, where the
eye finds the box, turns by the symmetries only.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.control.laws import LIMIT_BAND
from app.control.reach import SQUARE_MARGIN, _ik, aimed_tMo, best_turn, candidate_margin, turned
from app.objects import Place, load_grasp, object_spec
from app.robot.belief import Belief
from app.robot.sim.scene import TABLE_TOP_Z

PLACE = Place((0.36, -0.10), 1.0472)


def _band_margin(ik, q: np.ndarray) -> float:
    """Least distance of a joint of q from the edge of the avoidance band (fraction of its range; < 0: inside)."""
    span = ik.hi - ik.lo
    return float(np.min((np.minimum(q - ik.lo, ik.hi - q) - LIMIT_BAND * span) / span))


def test_the_reach_turns_the_grip_off_square_where_square_puts_the_wrist_in_the_avoidance_band():
    spec, belief = object_spec("box"), Belief.nominal()
    ik, wMh = _ik(belief, "right"), belief.wMh["right"]
    grasp = load_grasp(spec, "right")
    tMo = aimed_tMo(spec, PLACE, TABLE_TOP_Z)
    choice = best_turn(ik, wMh, spec, tMo, grasp)
    quarter = round(choice.turn / (math.pi / 2)) * math.pi / 2
    assert 0.0 < abs(choice.turn - quarter) <= math.radians(spec.turn_tolerance_deg) + 1e-9, math.degrees(choice.turn)
    square = turned(grasp, quarter)
    square_margin = candidate_margin(ik, wMh, tMo, square.oMh)
    assert square_margin is not None and square_margin < 0.1 < 0.2 < choice.margin_rad  # 0.05 → 0.27 rad

    def posture(oMh):
        return ik.solve(tMo * oMh * wMh.inverse() * ik.wMg)[0]

    assert _band_margin(ik, posture(square.oMh)) < 0.0  # square: a joint in the band
    assert _band_margin(ik, posture(choice.grasp.oMh)) > 0.0  # turned: every joint clear of it


def test_a_square_grip_that_reaches_with_margin_is_kept_and_the_second_look_turns_by_symmetries_only():
    spec, belief = object_spec("box"), Belief.nominal()
    ik, wMh = _ik(belief, "left"), belief.wMh["left"]
    grasp = load_grasp(spec, "left")
    tMo = aimed_tMo(spec, spec.rest, TABLE_TOP_Z)
    choice = best_turn(ik, wMh, spec, tMo, grasp)
    assert choice.turn == 0.0 and choice.margin_rad >= SQUARE_MARGIN  # 0.096 rad, square to the faces
    off = candidate_margin(ik, wMh, tMo, turned(grasp, math.radians(-5.0)).oMh)
    assert off is not None and off > choice.margin_rad  # 5° off would have more margin: square is kept all the same
    tMo_far = aimed_tMo(spec, PLACE, TABLE_TOP_Z)
    right = load_grasp(spec, "right")
    second = best_turn(_ik(belief, "right"), belief.wMh["right"], spec, tMo_far, right, off_square=False)
    assert second is None or abs(second.turn - round(second.turn / (math.pi / 2)) * math.pi / 2) < 1e-9


@pytest.mark.long(25)
def test_the_box_whose_square_grip_fought_the_avoidance_is_grasped_turned():
    from app.control.grasp_run import GraspRunConfig, run_grasp

    def on_frame(loop, result, robot):
        return result.phase == "lift"

    r = run_grasp(GraspRunConfig(task="box", object_xy=PLACE.xy, object_yaw=PLACE.yaw, hand="right", bias="paper",
                                 max_time_s=40), on_frame=on_frame)
    assert r.truth.grasped, r  # the right hand holds the box (truth)
    assert r.closing.time_to_grasp_s is not None and r.closing.time_to_grasp_s < 25.0, r  # the PBVS converged
    turn = r.chosen.grasp_turn_deg
    assert 0.0 < abs(turn - 90.0 * round(turn / 90.0)) <= 10.0 + 1e-6, r  # off square, within the tolerance
