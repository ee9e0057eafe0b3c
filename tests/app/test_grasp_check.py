"""Never a false success: the lift's vision check (`app.control.grasp_check`) and its retries.

A grasp sequence that ends "done" while the simulator's truth says the hand never held the object,
or never raised it, fails these tests. The check itself sees only images (the tracked object, its
colour blob, the hand target); its verdicts are compared with the truth here.
"""

import numpy as np
import pinocchio as pin
import pytest

from app.control.grasp_check import MAX_RETRIES, MISSED_FRACTION, LiftCheck
from app.control.grasp_run import RAISED_M, GraspRunConfig, run_grasp
from app.objects import object_spec
from app.robot.sim import scene
from servo.camera import CameraIntrinsics

BOX = object_spec("box")

K = CameraIntrinsics(px=342.643, py=342.729, u0=167.266, v0=122.068, width=320, height=240)
HOLD = pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.06]))  # the object 6 cm along the hand target's z


UP_C = np.array([0.0, -0.7, -0.7])  # the table's up in c: the eye looks down at 45°


def _lifted(check: LiftCheck, drop_m: float, frames: int = 6, *, blob: bool = False) -> None:
    """A lift from the table: the hand rises 12 cm along UP_C; the object, seen with its blob's
    centroid 3 cm off its centre (the hand covers its top), rises with it less `drop_m` (0: held;
    the lift: left on the table). Frames from the lift's start to its top."""
    cMh0 = pin.SE3(np.eye(3), np.array([0.02, -0.05, 0.40]))
    up = UP_C / np.linalg.norm(UP_C)
    for k in range(frames + 1):
        progress = 0.3 if k == 0 else 0.85 + 0.15 * k / frames  # the blob first seen at 30 % of the lift
        cMh = pin.SE3(np.eye(3), cMh0.translation + 0.12 * progress * up)
        X_o = (cMh * HOLD).translation - min(drop_m, 0.12 * progress) * up
        if blob:
            check.see_blob(cMh, K.project(X_o + np.array([0.0, 0.03, 0.0])), K, UP_C, progress)
        else:
            check.see_pose(cMh, pin.SE3(np.eye(3), X_o), progress)


@pytest.mark.parametrize("blob", [False, True], ids=["pose", "blob"])
def test_an_object_that_moves_with_the_hand_is_held_and_one_left_behind_is_missed(blob):
    held, slipped, missed = LiftCheck(), LiftCheck(), LiftCheck()
    for check in (held, slipped, missed):
        check.start(HOLD, lift_m=0.12)
    _lifted(held, 0.0, blob=blob)
    _lifted(slipped, 0.02, blob=blob)   # slipped 2 cm in the hand: still held
    _lifted(missed, 0.12, blob=blob)    # stayed on the table
    assert held.verdict(over=True) == slipped.verdict(over=True) == "held"
    assert missed.verdict(over=True) == "missed" and missed.shift_mm > 1000 * MISSED_FRACTION * 0.12


@pytest.mark.parametrize("drop_m, verdict", [(0.0, "held"), (0.12, "missed")])
def test_a_blob_that_changes_piece_as_the_hand_uncovers_it_is_no_motion(drop_m, verdict):
    """A label in pieces (the can's): its largest red piece, the blob, is first one low on the object
    (the hand covers the rest), then, from 20 % of the lift, one 5 cm higher in the image (seen: 43 px
    at 38 cm, the can left on the table by the open-loop grasp under `--bias kinematic` ×3). The
    jump is left out of the blob's motion: an object left on the table is missed, one held is held
    (compared with the first frame's gap, the jump made the first "held" and the second "missed")."""
    check = LiftCheck()
    check.start(HOLD, lift_m=0.12)
    cMh0 = pin.SE3(np.eye(3), np.array([0.02, -0.05, 0.40]))
    up = UP_C / np.linalg.norm(UP_C)
    for k in range(61):  # a frame every 1/60 of the lift
        progress = k / 60
        cMh = pin.SE3(np.eye(3), cMh0.translation + 0.12 * progress * up)
        X_o = (cMh * HOLD).translation - drop_m * progress * up
        piece = np.array([0.0, 0.05, 0.0]) if progress < 0.2 else np.zeros(3)  # lower in the image
        check.see_blob(cMh, K.project(X_o + piece), K, UP_C, progress)
    assert check.verdict(over=True) == verdict, check.shift_mm


def test_a_lift_that_never_saw_both_waits_then_is_not_a_success():
    check = LiftCheck()
    check.start(HOLD, lift_m=0.12)
    cMh = pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.4]))
    check.see_pose(cMh, cMh * HOLD, progress=0.5)  # frames low in the lift do not count
    check.see_blob(cMh, K.project((cMh * HOLD).translation), K, UP_C, progress=0.9)  # no start: no blob
    assert check.verdict(over=False) is None
    assert check.verdict(over=True) == "unseen"


def test_the_poses_decide_over_the_blobs():
    """The blob of an object left behind may read near (here: it does); its whole pose, tracked once
    the hand is off it, is what decides."""
    check = LiftCheck()
    check.start(HOLD, lift_m=0.12)
    _lifted(check, 0.0, blob=True)
    _lifted(check, 0.12, frames=2)
    assert check.verdict(over=False) == "missed"


def test_at_most_two_retries_each_counted():
    check = LiftCheck()
    assert [check.retry("missed") for _ in range(MAX_RETRIES + 1)] == [True] * MAX_RETRIES + [False]
    assert check.attempts == MAX_RETRIES + 1 and check.verdicts == ["missed"] * (MAX_RETRIES + 1)


@pytest.mark.long(52)
def test_a_grasp_that_closes_on_nothing_is_seen_by_vision_and_tried_again():
    """The box slid 7 cm away as the hand closes on it: the hand closes on nothing (truth), the lift's
    check sees the box stay on the table, the hand opens, backs off, and the second attempt grasps
    and raises it (truth) — the run is stopped once that lift is checked."""
    events: dict = {}

    def on_frame(loop, result, sim):
        truth = sim.truth()
        if result.phase == "close" and "slid" not in events:
            tMo = truth.tMo("box")
            sim.scene().place_object("box", (tMo.translation[0], tMo.translation[1] - 0.07))
            events["slid"] = True
        if result.phase == "reopen" and "first" not in events:
            events["first"] = (truth.held()["left"], result.snapshot.lift.verdict, result.snapshot.message)
        return result.snapshot.lift.attempts == 2 and result.snapshot.lift.verdict == "held"

    r = run_grasp(GraspRunConfig(task="box", bias="none", max_time_s=60), on_frame=on_frame)
    assert "first" in events, (events, r)
    held, verdict, message = events["first"]
    assert held is None and verdict == "missed" and "did not come up with the hand" in message, events
    assert r.attempts == 2 and r.lift_check == "held", r
    assert r.truth.grasped and r.truth.raised, r
    assert r.phase_times_s["reopen"] > 0.5 and r.phase_times_s["back_off"] > 1.0, r.phase_times_s


@pytest.mark.long(24)
def test_under_fig8s_bias_the_box_is_held_when_vision_says_so_and_each_miss_is_seen():
    """Fig. 8's bias (3 cm / 2° extrinsic, +40 / +10 px intrinsic errors): every lift's vision verdict
    agrees with the truth — a hand that closed on nothing is seen to have missed (and tries again),
    and the lift the check calls held truly holds the box ≥ 10 cm above the table. The run stops at
    that verdict (or when the attempts are spent: then it failed with a sentence, not "done")."""
    lifts: list[tuple[str, str | None, float]] = []
    last: list[tuple] = [()]

    def on_frame(loop, result, sim):
        truth = sim.truth()
        snap = result.snapshot
        key = (snap.lift.attempts, snap.lift.verdict, snap.failure is not None)  # changes with each verdict
        if snap.lift.verdict is not None and key != last[0]:
            lifts.append((snap.lift.verdict, truth.held()["left"], float(truth.tMo("box").translation[2])))
            last[0] = key
        return snap.lift.verdict == "held"

    r = run_grasp(GraspRunConfig(task="box", bias="fig8", max_time_s=100), on_frame=on_frame)
    assert lifts, r
    rest_z = scene.TABLE_TOP_Z + BOX.height / 2
    for verdict, held, z in lifts:
        assert (verdict == "held") == (held == "box"), lifts
        if verdict == "held":
            assert z - rest_z >= RAISED_M, lifts
    assert r.attempts == len(lifts) <= MAX_RETRIES + 1, (r, lifts)
    assert r.phase != "done" or (r.truth.grasped and r.truth.raised), r
    if lifts[-1][0] != "held":
        assert r.failure and "did not come up with the hand" in r.failure, r


@pytest.mark.long(40)
def test_a_box_held_from_the_top_at_the_far_corner_is_seen_held_at_the_first_lift():
    """The box at (0.42, 0.20), the left hand over it: the hand covers the box's coloured top (no
    blob) and the rest of it verifies at ≈ 0.5, under the bar of a detection in the open (0.6). The
    lift's check detects it at the tracker's own bar, as the grasp phase does, and calls it held at
    the first lift — as the truth says (it was "unseen" three times, the box held each time). The run
    stops at the verdict."""
    verdicts: list[tuple[str, str | None, float]] = []

    def on_frame(loop, result, sim):
        snap = result.snapshot
        if snap.lift.verdict is not None:
            truth = sim.truth()
            verdicts.append((snap.lift.verdict, truth.held()["left"], float(truth.tMo("box").translation[2])))
            return True
        return False

    r = run_grasp(GraspRunConfig(task="box", object_xy=(0.42, 0.20), object_yaw=0.0, hand="left", bias="paper",
                                 max_time_s=45), on_frame=on_frame)
    assert verdicts, r
    verdict, held, z = verdicts[0]
    assert verdict == "held" and r.attempts == 1, (verdicts, r)
    assert held == "box" and z - (scene.TABLE_TOP_Z + BOX.height / 2) >= RAISED_M, verdicts  # in truth


NEAR = dict(object_xy=(0.36, 0.0), object_yaw=1.0472, hand="left", bias="fig8")
"""The box near the eye, turned 60°: held from the top, its top covered and its sides seen steeply."""


def _first_verdict(sim, snap, verdicts: list) -> bool:
    if snap.lift.verdict is not None:
        truth = sim.truth()
        verdicts.append((snap.lift.verdict, truth.held()["left"], float(truth.tMo("box").translation[2])))
        return True
    return False


@pytest.mark.long(30)
def test_a_box_held_from_the_top_near_the_eye_is_tracked_up_from_the_hand_and_seen_held():
    """At (0.36, 0), turned 60°, under Fig. 8's bias, a detection from scratch never found the held
    box (its top under the hand, its sides seen from above: no keypoint pose, no blob of its blue
    top): "unseen" three times, the box held and raised each time. Tracked from where the closed
    hand holds it, its lower half only, it is followed up with the hand: held at the first lift, as
    the truth says. The run stops at the verdict."""
    verdicts: list = []
    r = run_grasp(GraspRunConfig(task="box", max_time_s=45, **NEAR),
                  on_frame=lambda loop, result, sim: _first_verdict(sim, result.snapshot, verdicts))
    assert verdicts, r
    verdict, held, z = verdicts[0]
    assert verdict == "held" and r.attempts == 1, (verdicts, r)
    assert held == "box" and z - (scene.TABLE_TOP_Z + BOX.height / 2) >= RAISED_M, verdicts  # in truth


@pytest.mark.long(30)
def test_a_box_left_on_the_table_near_the_eye_is_not_dragged_up_by_the_hand():
    """The same place, the box slid 3 cm as the hand closes: the hand closes on nothing (truth) just
    beside it, and the lift's track, started where the hand would hold it, must not follow the
    hand up: the first verdict is not "held"."""
    verdicts: list = []
    slid: list = []

    def on_frame(loop, result, sim):
        if result.phase == "close" and not slid:
            tMo = sim.truth().tMo("box")
            sim.scene().place_object("box", (tMo.translation[0], tMo.translation[1] + 0.03))
            slid.append(True)
        return _first_verdict(sim, result.snapshot, verdicts)

    r = run_grasp(GraspRunConfig(task="box", max_time_s=45, **NEAR), on_frame=on_frame)
    assert slid and verdicts, r
    verdict, held, _ = verdicts[0]
    assert held is None, verdicts  # the hand holds nothing (truth)
    assert verdict != "held", (verdicts, r)
