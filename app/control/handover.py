"""Hand it over: the box demo of [Claudio16] §IV-A.1 (Fig. 6): grasp, lift, find a person, hand it over.

The phases up to the lift are `app.control.grasp`'s, for any object (the box's: the 6-DOF PBVS of
eq. (5)-(10), converged at ‖t‖ < 3 mm and θ < 3°). Then:

    search_face  the head raised, sweeping from the front to the side of the hand that holds the
                 object (where the person stands, `scene.person_place`) and back; OpenCV's face
                 detector on each image
    track_face   gaze IBVS (eq. 17-19) on the face, whose depth comes from its size
                 (`grasp.FACE_BOX_M`); centred within 3 % of the width for a few frames → the
                 hand-over point is fixed; a face once centred that is off by more than 20 % of the
                 width, or unseen for `FACE_LOST_FRAMES` frames, is lost: back to the search
    deliver      the arm carries the object in a straight line (believed kinematics, the object in
                 the hand by eq. 13) to the hand-over point: `HANDOVER_IN_FRONT` in front of the face,
                 toward Romeo, and `HANDOVER_BELOW_FACE` below it (where a person holds out a hand);
                 a position-only task of the object's centre (`point_command`): the hand may turn
    release      the hand opens: the person takes it (the simulation's rule:
                 `app.robot.sim.person`)
    withdraw     the arm draws back; done
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from app.control.grasp import GraspSequence, StraightMove, build_grasp, face_point_c
from app.control.laws import Kinematics, gaze_command
from app.control.sequences import SequenceContext
from servo.gain import AdaptiveGain, ConstantGain
from servo.solver import SolverOptions, solve
from servo.task import Task

HANDOVER_IN_FRONT = 0.33
"""The hand-over point is this far in front of the person's face, toward Romeo (m): their forearm."""
HANDOVER_BELOW_FACE = 0.32
"""… and this far below it (m): about their chest."""
FACE_CENTRED = 0.03
"""The face is centred when its image error is below this fraction of the image width."""
FACE_LOST = 0.20
"""The face is lost when off by more than this fraction of the width …"""
FACE_LOST_FRAMES = 15
"""… or unseen for this many frames."""
LOOK_UP_PITCH = 0.05
"""NeckPitch of the raised head while searching for a face (rad)."""
LOOK_UP_HEAD_PITCH = -0.1
"""HeadPitch of the raised head while searching for a face (rad)."""
DELIVER_SPEED = 0.08
"""Speed of the straight-line hand-over move (m/s)."""
HANDOVER_ABOVE_REST = 0.06
"""A face is a person's only if the hand-over point it gives is at least this far above where the
object stood on the table (m, believed kinematics): a person takes it above the table, never in it.
(Seen: OpenCV's face detector fired on the table's objects near the box's spot, a "face" 0.2 m above
the table top, and the arm carried the box to 0.11 m *below* it and let it go there, reported done.)"""
FACE_GAIN = AdaptiveGain(lambda_0=1.2, lambda_inf=0.5, slope_0=10.0)
"""The gaze IBVS gain on the face (λ0, λ∞, λ'0): the person stands still, the head may be brisk."""


@dataclass(slots=True)
class FaceTrack:
    """The person's face across the hand-over's frames."""

    seen: int = 0
    """Consecutive frames it was centred."""
    missing: int = 0
    """Consecutive frames it was unseen or off."""
    centred: bool = False
    """It was centred once."""
    handover_t: np.ndarray | None = None
    """The hand-over point (t, m), once fixed."""


class HandOverSequence(GraspSequence):
    """Grasp an object and hand it to a person (module docstring)."""

    face_phases = ("search_face", "track_face", "deliver")

    def __init__(self, *args, **kw) -> None:
        super().__init__(*args, **kw)
        self.face = FaceTrack()
        """The person's face, as the hand-over phases follow it."""

    def after_lift_enter(self, t: float, kin: Kinematics) -> None:
        self.enter("search_face", t, "looking for a person")

    def _face_error(self, det) -> float:
        K = self.perception.intrinsics
        u, v = det.centre_uv
        return float(math.hypot(u - K.u0, v - K.v0)) / K.width

    def after_lift_step(self, t: float, kin: Kinematics, perceived: dict):
        cfg = self.config
        arm, gaze = np.zeros(7), np.zeros(6)
        hands: dict = {}
        snap: dict = {}
        face = perceived.get("face")
        K = self.perception.intrinsics
        if face is not None and face.found and not self._a_persons(face, kin):
            face = None  # no standing person's face: not looked at, not handed to
        if self.phase == "search_face":
            if face is not None and face.found:
                self.enter("track_face", t, "a face: looking at it")
                self.face = FaceTrack()
            else:  # raise the head, sweep the neck from the front to the grasping hand's side and back
                yaw, pitch = float(kin.q_gaze[0]), float(kin.q_gaze[1])
                toward = 1.0 if self.side == "left" else -1.0  # NeckYaw > 0 turns to Romeo's left
                target = toward * (0.7 + 0.7 * math.sin(0.35 * (t - self.state.t0) - math.pi / 2))
                gaze[0] = np.clip(2.0 * (target - yaw), -0.5, 0.5)
                gaze[1] = np.clip(2.0 * (LOOK_UP_PITCH - pitch), -0.4, 0.4)
                gaze[2] = np.clip(2.0 * (LOOK_UP_HEAD_PITCH - float(kin.q_gaze[2])), -0.4, 0.4)
                gaze[4:] = -1.5 * kin.q_gaze[4:]  # the eye back to its centre
        elif self.phase in ("track_face", "deliver"):
            if face is not None and face.found:
                off = self.face.centred and self._face_error(face) > FACE_LOST
                self.face.missing = self.face.missing + 1 if off else 0
                point = face_point_c(face, K)
                gaze = gaze_command(kin, point, FACE_GAIN, limits=self.believed.limits.gaze).q_dot
                snap["gaze_point"] = point
                if self.phase == "track_face":
                    self.face.seen = self.face.seen + 1 if self._face_error(face) < FACE_CENTRED else 0
                    self.face.centred = self.face.centred or self.face.seen > 0
                    if self.face.seen >= 3:
                        self.face.handover_t = self._handover_point(kin.tMc.act(point))
                        self.enter("deliver", t, "handing the {} over at ({:.2f}, {:.2f}, {:.2f}) m".format(
                            self.spec.name, *self.face.handover_t))
            else:
                self.face.missing += 1
            if self.face.missing >= FACE_LOST_FRAMES and self.phase == "track_face":
                self.enter("search_face", t, "the face is lost: looking for a person again")
            if self.phase == "deliver":
                assert self.face.handover_t is not None and self.grip.hMo is not None
                P = (self.hand_pose(kin) * self.grip.hMo).translation  # the object's centre, by eq. (13)
                if self.state.move is None:
                    T = float(np.linalg.norm(self.face.handover_t - P)) / DELIVER_SPEED
                    self.state.move = StraightMove(pin.SE3(np.eye(3), P), pin.SE3(np.eye(3), self.face.handover_t), t, T)
                goal = self.state.move.at(t).translation
                arm = point_command(kin, self.side, self.believed.wMh * self.grip.hMo, goal, ConstantGain(2.0),
                                    self.believed.limits.arm)
                if self.state.move.finished(t):
                    left = float(np.linalg.norm(self.face.handover_t - P))
                    if self.state.no_nearer(left) or left < cfg.move_tolerance_m:  # as near as the arm goes, or there
                        self.enter("release", t, f"opening the hand: the {self.spec.name} is the person's")
        else:
            arm, hands = self.let_go_step(t, kin, np.array([-0.10, -0.05, -0.02]),
                                          f"done: the {self.spec.name} handed over", "drawing the arm back")
        return arm, gaze, hands, snap

    def _a_persons(self, face, kin: Kinematics) -> bool:
        """Whether a detected face can be a person's: its hand-over point `HANDOVER_ABOVE_REST` or more
        above where the object stood (the held object's centre at closing, believed kinematics, eq. 13)."""
        assert self.grip.tMh is not None and self.grip.hMo is not None
        rest_z = float((self.grip.tMh * self.grip.hMo).translation[2])
        handover = self._handover_point(kin.tMc.act(face_point_c(face, self.perception.intrinsics)))
        return float(handover[2]) >= rest_z + HANDOVER_ABOVE_REST

    @staticmethod
    def _handover_point(face_t: np.ndarray) -> np.ndarray:
        """Where a person standing with their face at face_t (t) takes an object (module docstring)."""
        d = -np.array([face_t[0], face_t[1]])
        d /= max(float(np.linalg.norm(d)), 1e-9)
        return np.array([face_t[0] + HANDOVER_IN_FRONT * d[0], face_t[1] + HANDOVER_IN_FRONT * d[1],
                         face_t[2] - HANDOVER_BELOW_FACE])


def point_command(kin: Kinematics, side: str, wMp: pin.SE3, P_d: np.ndarray, gain, limits) -> np.ndarray:
    """q̇ of the arm bringing the point p carried by the wrist (wMp: its place on the wrist) to P_d (t),
    its orientation free: e = P − P_d (3,), J = [I −[r]×]·tJw (3, 7) with r = P − tw, the law of eq. (10)
    with joint-limit avoidance (`servo.solver.solve`)."""
    tMw = kin.tMw[side]
    R = tMw.rotation
    J6 = np.vstack([R @ kin.wJw[side][:3], R @ kin.wJw[side][3:]])  # the wrist's twist in t's axes
    P = tMw.act(wMp.translation)
    r = P - tMw.translation
    skew = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
    J = J6[:3] - skew @ J6[3:]
    return solve(Task(P - P_d, J), SolverOptions(gain=gain, limits=limits), q=kin.q_arm[side]).q_dot


def handover_sequence(context: SequenceContext) -> HandOverSequence:
    """The factory of a registry entry that hands its object over (`app.control.grasp.build_grasp`'s options)."""
    return build_grasp(HandOverSequence, context)
