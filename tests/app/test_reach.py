"""The reach of the believed model (`app.control.reach`): which hand and learned grasp take an object where it stands."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from app.control.reach import (LIMIT_MARGIN, REACH_TOLERANCE_M, Unreachable, _ik, aimed_tMo, choose_grasp,
                               grasp_turns, reach_map)
from app.objects import Place, object_spec
from app.robot.belief import Belief
from app.robot.bias import preset_bias
from app.robot.romeo import ARM, WRIST_FRAME
from app.robot.sim.scene import TABLE_TOP_Z

NOMINAL = Belief.nominal()


def test_each_shipped_object_at_its_rest_place_is_the_left_hands_with_margin():
    for name in ("box", "can"):
        spec = object_spec(name)
        c = choose_grasp(spec, spec.rest, "auto", NOMINAL, table_z=TABLE_TOP_Z)
        assert (c.hand, c.grasp.name) == ("left", "top") and c.margin_rad > LIMIT_MARGIN


@pytest.mark.parametrize("name, place", [("box", Place((0.36, -0.06), 0.85)), ("can", Place((0.39, -0.10), 0.0))])
def test_on_the_right_auto_chooses_the_right_hand_and_the_left_cannot(name, place):
    spec = object_spec(name)
    assert choose_grasp(spec, place, "auto", NOMINAL, table_z=TABLE_TOP_Z).hand == "right"
    with pytest.raises(Unreachable, match="out of the left hand's reach"):
        choose_grasp(spec, place, "left", NOMINAL, table_z=TABLE_TOP_Z)


def test_the_chosen_grasp_is_reached_on_the_believed_model_by_its_own_forward_kinematics():
    """The IK's joints put the hand target where the turned grasp wants it, on the model it was asked about."""
    spec, place = object_spec("box"), Place((0.36, 0.05), 0.5708 + math.pi / 2)  # the rest yaw, a quarter turn on
    belief = Belief.biased(preset_bias("fig8"))
    c = choose_grasp(spec, place, "auto", belief, table_z=TABLE_TOP_Z)
    ik = _ik(belief, c.hand)
    tMh_d = aimed_tMo(spec, place, TABLE_TOP_Z) * c.grasp.oMh
    q, _, _ = ik.solve(tMh_d * belief.wMh[c.hand].inverse() * ik.wMg)
    model = belief.model()
    data = model.create_data()
    full = model.q_from_dict(dict(zip(ARM[c.hand], q)))
    model.forward(data, full)
    tMh = model.tMf(data, WRIST_FRAME[c.hand]) * belief.wMh[c.hand]
    assert np.linalg.norm((tMh.inverse() * tMh_d).translation) < REACH_TOLERANCE_M
    assert min(np.min(q - ik.lo), np.min(ik.hi - q)) >= LIMIT_MARGIN - 1e-9
    # the box turned a quarter from where the grasp was taught: the grasp turned back by its symmetry
    # (the quarter turns, each give or take its 10° every 5°)
    assert len(grasp_turns(spec)) == 4 * 5 and c.turn in grasp_turns(spec)
    quarter = round(c.turn / (math.pi / 2))
    assert quarter % 4 != 0 and abs(c.turn - quarter * math.pi / 2) <= math.radians(spec.turn_tolerance_deg) + 1e-9


def test_the_map_of_the_table_says_what_choose_grasp_says_and_nothing_past_half_a_metre():
    spec = object_spec("box")
    xs, ys, yaws = np.array([0.33, 0.39, 0.51]), np.array([-0.05, 0.10]), np.radians([0.0, 30.0])
    m = reach_map(spec, "left", NOMINAL, xs=xs, ys=ys, yaws=yaws, table_z=TABLE_TOP_Z)
    for iw, yaw in enumerate(yaws):
        for ix, x in enumerate(xs):
            for iy, y in enumerate(ys):
                try:
                    margin = choose_grasp(spec, Place((x, y), yaw), "left", NOMINAL, table_z=TABLE_TOP_Z).margin_rad
                except Unreachable:
                    margin = math.nan
                assert np.isnan(margin) == np.isnan(m.margin_rad[iw, ix, iy]), (x, y, yaw)
    assert not m.reachable[:, 2].any()  # x = 0.51: past the arm's reach
    assert m.reachable.any() and m.facts()["cells_some_yaw"] == int(m.reachable.any(axis=0).sum())


def test_the_workspace_figures_are_drawn_from_a_map_and_from_rows(tmp_path):
    from app.sweep.workspace import reach_figure, success_figure

    spec = object_spec("can")
    m = reach_map(spec, "left", NOMINAL, xs=np.array([0.36, 0.39]), ys=np.array([0.05, 0.10]), yaws=np.array([0.0]),
                  table_z=TABLE_TOP_Z)
    assert m.at_every_yaw.all() and m.facts()["area_every_yaw_cm2"] == 4 * 15.0  # 3 × 5 cm cells
    assert m.facts()["rectangle_every_yaw_cm"] == [6.0, 10.0]
    rows = [{"task": "can", "hand": "left", "object_x": 0.39, "object_y": 0.10, "reachable": True, "ok": True},
            {"task": "can", "hand": "left", "object_x": 0.60, "object_y": 0.10, "reachable": False, "ok": False}]
    for path in (reach_figure([m], tmp_path / "reach.png", title="t"),
                 success_figure(rows, tmp_path / "ws.png", title="t", success=lambda r: r["ok"])):
        assert path.stat().st_size > 10_000


def test_a_box_turned_a_quarter_is_reached_by_the_grasp_turned_back():
    """The box's 90° symmetry: the learned grasp turned by −90° reaches a box turned by +90° as it reaches it unturned."""
    from app.control.reach import best_turn
    from app.objects import load_grasp

    spec, belief = object_spec("box"), NOMINAL
    at_rest = aimed_tMo(spec, spec.rest, TABLE_TOP_Z)
    quarter = aimed_tMo(spec, Place(spec.rest.xy, spec.rest.yaw + math.pi / 2), TABLE_TOP_Z)
    grasp = load_grasp(spec, "left")
    a = best_turn(_ik(belief, "left"), belief.wMh["left"], spec, at_rest, grasp)
    b = best_turn(_ik(belief, "left"), belief.wMh["left"], spec, quarter, grasp)
    assert a.turn == 0.0 and math.isclose(b.turn, 3 * math.pi / 2)  # square grips, kept (`SQUARE_MARGIN`)
    assert abs(a.margin_rad - b.margin_rad) < 0.01
    assert (quarter * b.grasp.oMh).isApprox(at_rest * a.grasp.oMh, 1e-9)
