"""The grasp sequences' shared part: perception, the phases up to the lift, the snapshot ([Claudio16] §IV-A).

`GraspSequence` is the phase machine of every grasp on the control loop (`app.control.loop`), for
any object (its record, `app.objects.ObjectSpec`: colour, tracker model, textures, the hand's task,
tolerances) and either hand (its learned grasp's, `app.objects.LearnedGrasp.hand`). What differs
between objects is their record: the hand's task (`feature`: the 6-DOF PBVS of eq. 5-10, or the
5-DOF cylinder task of eq. 11-12), the tolerance (the box 3 mm, the can 7 mm; 3°). What differs
between sequences is what happens after the lift (`after_lift_*`: hand it to a person,
`app.control.handover`; put it back, `app.control.put_back`). Phases:

    find      the head at its initial posture, the object found **by colour** (`ColourBlobDetector`),
              the gaze IBVS (eq. 17-19) on the blob's centroid
    init      the model-based tracker (`ModelTracker`) initialised from the image alone
    place     gaze IBVS putting the object at (W/2, 5/8 H) of the image (room for hand and object)
    approach  open-loop motion of the arm to `APPROACH_ABOVE` over the grasp, with the believed
              kinematics: tMh* = tMc(q)·cMo·T_z·oMh* (not repeatable: hence the closed loop next),
              the learned grasp turned by the object's symmetry of the largest joint-limit margin
              there (`app.control.reach.best_turn`); a straight line in joint space to the posture
              the believed model's IK gives for tMh* (`_approach_posture`), solved again when the
              object is seen moved; where the IK does not reach tMh* (a biased eye's aim past the
              reach), to the posture of tMh* pulled toward the torso until the IK reaches it with
              margin (`_short_of`), and only where none does, a straight line in t; an
              object hidden by the hand coming over it or by the forearm before the eye
              (`BelievedArm.hides`) is taken where it was last seen, the gaze halted
    grasp     (`GraspConfig.scheme` "open-loop": the grasp pose computed once from vision, the arm
              driven there on the believed kinematics, the hand target unseen; else, the paper's:)
              PBVS of the hand, eq. (5)-(10) (or (11)-(12)): cMh (hand target) and cMo (model
              tracker) from the same image, hdMh = (cMo·oMh*)⁻¹·cMh, with the large projection
              operator and joint-limit avoidance; the gaze on the midpoint of hand and object;
              the object moved as the hand closes in is seen by fresh detections and followed;
              converged when ‖t‖ < tolerance and θ < 3° for `converge_frames` frames. A lost
              object or hand target stops the arm at once; the tracker re-detects.
    close     the hand closes (0.5 s); the grasp hMo = cMh⁻¹·cMo (eq. 13) is kept
    lift      the hand goes up `lift_m` (12 cm) in `lift_s` (4 s), a straight line in t, while
              vision checks that the object comes up with it (`app.control.grasp_check`: hMo =
              cMh⁻¹·cMo of each frame against the grasp at closing), the gaze on the midpoint of
              the hand target and the held object
    verify    (only when the lift's frames saw too little) the hand waits, still, for that check
    reopen    a missed grasp: the hand opens (0.6 s) …
    back_off  … and draws back and up; then `init` again: another attempt (at most 2 retries,
              then the demo fails with a sentence)

then the task's own phases (`after_lift`), ending in "done" or a failure sentence.

Every phase has a time limit (`GraspConfig.phase_timeout_s`); a phase that overruns fails the demo.
The controller sees images, encoders and its believed model only.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Literal, NamedTuple

import cv2
import numpy as np
import pinocchio as pin

from app.control.checks import check_positive
from app.control.grasp_check import EXTRA_S, MAX_RETRIES, STILL_S, LiftCheck, LiftReport
from app.control.laws import (
    LIMIT_BAND,
    MIN_GAZE_DEPTH,
    PHASE_TIMEOUT_S,
    Kinematics,
    arm_command,
    gaze_command,
    grasp_from_views,
    hand_error_pose,
    limits_of,
)
from app.control.object_view import ObjectSnapshot, draw_object_view
from app.control.perception import crop_window
from app.control.sequence import ARM_GAZE_LAYOUT, StepResult
from app.objects import LearnedGrasp, ObjectSpec
from app.robot.base import Frame, JointState
from app.robot.model import RomeoModel
from app.robot.romeo import ARM, ELBOW_FRAME, GAZE, Side
from servo.camera import CameraIntrinsics
from servo.gain import AdaptiveGain, ConstantGain, Gain
from servo.law import ContinuityTerm
from servo.vision.blobs import FourBlobTracker
from servo.vision.colour import ColourBlobDetector
from servo.vision.detection import Detection
from servo.vision.face import FaceDetector
from servo.vision.fiducial import ArucoTracker
from servo.vision.model_based import ModelTracker
from servo.vision.targets import BOX_FACES, hand_target

Feature = Literal["pose", "cylinder"]
Scheme = Literal["pbvs", "open-loop"]
SCHEMES: tuple[Scheme, ...] = ("pbvs", "open-loop")
"""The grasp phase's schemes (`GraspConfig.scheme`)."""
OPEN_LOOP_S = 2.0
"""The open-loop grasp's straight-line move from the approach to the grasp pose lasts this long (s)."""
OPEN_LOOP_TOLERANCE_M = 0.001
"""… and it closes the hand once the believed hand target is this near the grasp pose (m): on the
believed model it can be exact (what it misses is the model's error)."""
HAND_WINDOW_PX = 120
"""Side of the window the hand target is searched in, around its predicted place (pixels)."""
HAND_PRIOR_MAX_M = 0.12
"""The believed kinematics' error at the hand target's last sighting corrects the next prediction
only when within this (m) … (under Fig. 8's bias the measured target is ≈ 7 cm, 2-3° from the
believed one: 3 cm on each axis of the eye's extrinsics, and the focal lengths 12 % long scale its
depth); a pose farther off, a look-alike the search of the whole image may find, is not carried on."""
HAND_PRIOR_MAX_DEG = 20.0
"""… and this (deg)."""
APPROACH_ABOVE = 0.08
"""The open-loop approach ends this far above the grasp, along the object's axis (m): above the
believed kinematics' error (Fig. 8's extrinsic error puts the believed object 5-7 cm off), so that
the open-loop hand neither pushes the object nor covers it; the closed loop does the rest."""
APPROACH_TOLERANCE_RAD = 0.02
"""The open-loop approach ends when every arm joint is within this of the IK's posture (rad) …"""
APPROACH_NEARER_RAD = 0.002
"""… or has come no nearer by this (rad) for 10 frames."""
APPROACH_REACH_M = 0.01
"""The open-loop approach goes in joint space to the IK's posture when that puts the hand within
this of the approach's aim (m) …: the aim is `APPROACH_ABOVE` over the grasp and the closed loop does
the rest. The reach's own bar (`app.control.reach.REACH_TOLERANCE_M`, 2 mm) is for a map of where a
grasp is reached; held to it here, an IK posture 3.5 mm off the aim with every joint inside its
margin (the can at (0.42, 0.10), left hand, --bias paper) was refused for the straight line in t,
whose resolved rates drive the joints that cannot follow to their limits."""
APPROACH_REACH_DEG = 5.0
"""… and its orientation within this (deg)."""
APPROACH_PULL_M = 0.01
"""An approach aim out of the believed reach is pulled toward the torso's axis in steps of this (m)
(`GraspSequence._short_of`) …"""
APPROACH_PULL_MAX_M = 0.10
"""… up to this (m): past the eye's error a bias can make (Fig. 8's: 5-7 cm) …"""
APPROACH_PULL_MARGIN = 0.1
"""… until the IK reaches it with every arm joint this far inside its limits (rad): clear of the
joint-limit avoidance's band of the shortest joint (WristYaw's, ρ = 0.1 of 0.87 rad)."""
APPROACH_REAIM_M = 0.01
"""The approach's posture is solved again when the object, seen elsewhere, moves its target this much (m) …"""
APPROACH_REAIM_DEG = 5.0
"""… or turns it this much (deg)."""
HOLD_IN_C_M = 0.04
"""In the grasp phase, once the hand is within this of its grasp (the PBVS's ‖t‖, m), the object's
pose is held in c, the eye still, the tracker no longer asked to track it: the hand covering the
object would drag its tracked pose (measured: 11° and 35 mm under Fig. 8's bias). It is detected
afresh every `REDETECT_EVERY` frames instead (every frame once one saw it moved), to see it moved
(`MOVED_M`)."""
MOVED_M = 0.015
"""While its pose is held in c, a fresh detection this far from the held pose (m) …"""
MOVED_DEG = 10.0
"""… or turned this much from it (deg; for a cylinder, its axis), …"""
MOVED_AGREE_M = 0.01
"""… and `MOVED_DETECTIONS` such detections in a row within this of each other (m): the object was
moved under the closing hand; the held pose is dropped for the new one and tracking resumes."""
MOVED_DETECTIONS = 2
"""Consecutive fresh detections that must agree the object moved."""
MOVED_TILT_DEG = 10.0
"""A fresh detection whose z_o (the object's up) is tilted more than this from the held pose's (deg),
or whose centre is off the held one by more than `MOVED_HEIGHT_M` along it, is no move of the object
standing on the table (slid, turned about the vertical) but a wrong pose of the object half covered
by the hand, and is not counted: two such in a row agreed once (the box at (0.42, 0.10), turned 60°,
left hand, --bias fig8: converged to 4 mm / 3.1°, then "moved" to a pose turned 54°, z_o tilted 26°,
and the PBVS ran out)."""
MOVED_HEIGHT_M = 0.015
"""… (m)."""
HIDDEN_BY_HAND_M = 0.25
"""In the grasp phase, an object no longer tracked while the hand target is seen within this distance
of its last pose is taken as hidden by the hand (it stays where it was), not lost (m)."""
ARM_HIDES_M = 0.08
"""In the approach, an object no longer tracked whose line of sight passes this near the believed
forearm (the elbow-to-hand segment) is taken as hidden by the arm, not lost (m): the forearm's
radius (≈ 5 cm) and a margin for the believed kinematics' error."""
REDETECT_EVERY = 4
"""While the object is hidden by the hand, try to detect it again every this many frames."""
FACE_BOX_M = 0.12
"""Height of a face's detection box on a person (m): gives the face's depth Z = py·FACE_BOX_M / h_px
(OpenCV's frontal-face box covers brows to mouth, about 0.12 m on an adult: measured on the scene's
person from 0.6 to 1.2 m)."""


@dataclass(frozen=True, slots=True, kw_only=True)
class GraspConfig:
    """The grasp demos' tuning (the paper's values where it gives them)."""

    arm_gain: Gain = field(default_factory=lambda: AdaptiveGain(lambda_0=1.0, lambda_inf=0.09, slope_0=8.0))
    """The hand's PBVS gain λ(‖J⁺e‖∞): the paper's (λ0, λ∞, λ'0) = (1.0, 0.09, 8)."""
    move_gain: Gain = field(default_factory=lambda: ConstantGain(1.5))
    """The gain of the arm's moves on the believed kinematics (approach, lift, hand-over, put-back)."""
    gaze_gain: Gain = field(default_factory=lambda: AdaptiveGain(lambda_0=0.6, lambda_inf=0.3, slope_0=10.0))
    """The gaze IBVS gain: the paper's grasp-phase (0.6, 0.3, 10)."""
    tolerance_m: float | None = None
    """The grasp PBVS converges when ‖t‖ is below this (m); None: the object's (its record's: 3 mm
    for the box, 7 mm for the can)."""
    tolerance_deg: float | None = None
    """… and θ below this (deg); None: the object's (3°)."""
    converge_frames: int = 3
    """Consecutive frames within the tolerance to call it converged."""
    place_uv: tuple[float, float] = (0.5, 0.625)
    """Where the gaze puts the object for the grasp, as fractions of (W, H): (W/2, 5/8 H)."""
    gaze_tolerance: float = 0.03
    """The gaze is on its point when the image error is below this (normalised units)."""
    lift_m: float = 0.12
    """How high the hand lifts the object (m)."""
    lift_s: float = 4.0
    """In how long (s)."""
    move_tolerance_m: float = 0.01
    """A move on the believed kinematics ends within this distance (m)."""
    rho: float = LIMIT_BAND
    """Joint-limit avoidance band (fraction of each joint's range)."""
    phase_timeout_s: float = PHASE_TIMEOUT_S
    """Longest time any phase may take (s) before the demo fails."""
    init_frames: int = 2
    """Consecutive frames the model tracker must hold its detection to be initialised."""
    scheme: Scheme = "pbvs"
    """The grasp phase: "pbvs", the closed loop of eq. (5)-(10) on the hand target seen at every
    frame (the paper's); "open-loop", the grasp pose computed once from vision, tMh* = tMc(q)·cMo·oMh*,
    and the arm driven there on the believed kinematics, the hand target unseen (what the paper's
    closed loop is for: "because of inaccuracy in the kinematic model of the robot")."""

    def __post_init__(self) -> None:
        if self.scheme not in SCHEMES:
            raise ValueError(f"GraspConfig.scheme must be one of {', '.join(SCHEMES)}, got {self.scheme!r}")
        check_positive(self, ("tolerance_m", "tolerance_deg", "lift_m", "lift_s", "move_tolerance_m", "phase_timeout_s"),
                       optional=("tolerance_m", "tolerance_deg"))  # None: the object's


# --- perception ---------------------------------------------------------------------------------------
def object_tracker(spec: ObjectSpec) -> ModelTracker:
    """The model-based tracker of an object, from its record: a box's six face textures or a
    cylinder's label and lid colour, on the model its tracker believes (`ObjectSpec.vision_model`)."""
    if spec.shape == "box":
        tex = {f: cv2.imread(str(spec.textures[f])) for f in BOX_FACES}
        return ModelTracker.box(tex, spec.vision_model())
    r, g, b, _ = spec.lid_rgba
    return ModelTracker.can(cv2.imread(str(spec.textures["label"])), spec.vision_model(),
                            lid_bgr=(255.0 * b, 255.0 * g, 255.0 * r))


class GraspPerception:
    """A grasp's trackers (colour, model, hand target, face) of one object and one hand."""

    gaze_names = GAZE

    def __init__(self, spec: ObjectSpec, intrinsics: CameraIntrinsics, *, side: Side = "left",
                 target_kind: str = "blobs") -> None:
        self.spec = spec
        self.intrinsics = intrinsics
        self.colour = ColourBlobDetector(spec.hue, s_min=spec.saturation_min, min_area_px=60.0, min_quality=0.2)
        self.model = object_tracker(spec)
        self.hand = (FourBlobTracker(hand_target("blobs", side)) if target_kind == "blobs"
                     else ArucoTracker(hand_target("aruco", side)))
        self.face = FaceDetector()
        self._hMh_seen: pin.SE3 | None = None
        """The hand target as last seen, in the frame where the believed kinematics put it: their
        error there (the eye's extrinsics, the arm's model), which changes slowly (`update_hand`)."""

    def update_colour(self, image: np.ndarray, stamp: float) -> Detection:
        return self.colour.update(image, self.intrinsics, stamp)

    def update_object(self, image: np.ndarray, stamp: float) -> Detection:
        """cMo of the object (the model tracker: tracks, or detects from scratch)."""
        return self.model.update(image, self.intrinsics, stamp)

    @property
    def tracking_object(self) -> bool:
        """Whether `update_object` tracks (cheap) rather than detects from scratch (≈ 75 ms)."""
        return self.model.tracking

    def detect_object(self, image: np.ndarray, stamp: float) -> Detection:
        """cMo of the object detected from scratch (no track that an occluding hand could drag),
        accepted at the tracker's own quality bar (`ModelTracker.min_quality`): the hand covers part
        of it, and the caller confirms a move over `MOVED_DETECTIONS` detections."""
        return self.model.detect(image, self.intrinsics, stamp, min_quality=self.model.min_quality)

    def update_hand(self, image: np.ndarray, stamp: float, cMh_predicted: pin.SE3) -> Detection:
        """cMh of the hand target, searched in a window around where the believed kinematics put it,
        corrected by their error at the last sighting (`_hMh_seen`). The prediction picks among the
        poses the image allows (IPPE's two mirror solutions, a quad of blobs with a dark spot of the
        object's texture under the hand): the believed one alone, ≈ 7 cm off under Fig. 8's bias,
        lay nearly halfway between two of them at (0.36, 0), the box turned 60°, right hand, and the
        target's depth flipped by 2.5 cm every few frames, the PBVS stuck 12 mm off for 30 s."""
        predicted = cMh_predicted if self._hMh_seen is None else cMh_predicted * self._hMh_seen
        det = self._find_hand(image, stamp, predicted)
        self._hMh_seen = None
        if det.found:  # an error no calibration has (a look-alike elsewhere in the image) is not carried on
            error = cMh_predicted.actInv(det.cMo)
            if (float(np.linalg.norm(error.translation)) <= HAND_PRIOR_MAX_M
                    and math.degrees(float(np.linalg.norm(pin.log3(error.rotation)))) <= HAND_PRIOR_MAX_DEG):
                self._hMh_seen = error
        return det

    def _find_hand(self, image: np.ndarray, stamp: float, cMh_predicted: pin.SE3) -> Detection:
        """The hand target searched in the window about cMh_predicted (its prior), else in the whole image."""
        tracker = self.hand
        tracker.set_prior(cMh_predicted)
        if cMh_predicted.translation[2] <= MIN_GAZE_DEPTH:
            return Detection.not_found(stamp=stamp)
        window = crop_window(self.intrinsics, self.intrinsics.project(cMh_predicted.translation), HAND_WINDOW_PX)
        if window is None:
            return Detection.not_found(stamp=stamp)
        u0, v0, u1, v1 = window
        K = replace(self.intrinsics, u0=self.intrinsics.u0 - u0, v0=self.intrinsics.v0 - v0,
                    width=u1 - u0, height=v1 - v0)
        tracker.reset()
        det = tracker.update(np.ascontiguousarray(image[v0:v1, u0:u1]), K, stamp)
        if det.found:
            return replace(det, points=det.points + np.array([u0, v0], dtype=float))
        tracker.reset()  # not where the believed kinematics put it (a large calibration error): the whole image
        return tracker.update(image, self.intrinsics, stamp)

    def update_face(self, image: np.ndarray, stamp: float) -> Detection:
        return self.face.update(image, self.intrinsics, stamp)

    def hold(self, cMo: pin.SE3, hidden_above: float | None) -> None:
        """The object just grasped: track it from cMo (where the hand holding it says it is) with
        its part above z_o = `hidden_above` (m; None: none) left out, as the hand covers it."""
        self.model.hidden_above = hidden_above
        self.model.track_from(cMo)

    def reset(self) -> None:
        self.model.reset()
        self.model.hidden_above = None
        self.hand.reset()
        self._hMh_seen = None


def look_at_command(kin: Kinematics, point_c: np.ndarray, gain: Gain | None = None,
                    point_d: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """The gaze chain's q̇ bringing a point (in c) to point_d: eq. (17)-(18), no feed-forward."""
    return gaze_command(kin, point_c, gain or AdaptiveGain(lambda_0=0.6, lambda_inf=0.3, slope_0=10.0),
                        point_d=point_d).q_dot


def face_point_c(det: Detection, K: CameraIntrinsics) -> np.ndarray:
    """The face's centre in c (m): its image centre at the depth Z = py·FACE_BOX_M / box height."""
    u, v = det.centre_uv
    h = float(np.ptp(det.points[:, 1]))
    Z = K.py * FACE_BOX_M / max(h, 1.0)
    return np.array([(u - K.u0) / K.px * Z, (v - K.v0) / K.py * Z, Z])


# --- snapshot -------------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True, kw_only=True)
class GraspSnapshot(ObjectSnapshot):
    """One frame of a grasp demo, for the UI, the recorder and the CLI (frozen): an object's snapshot
    (`app.control.object_view`) and the grasp's own."""

    face: np.ndarray | None = None
    """The detected face's box corners (4, 2) (pixels), None when no face."""
    q_dot_arm: np.ndarray | None = None
    """The arm's joint velocities this frame asked (7,) (rad/s), before the loop's limits."""
    grasp_error: np.ndarray | None = None
    """The PBVS error (6,) of the grasp phase this frame, None outside it."""
    closed_error: tuple[float, float] | None = None
    """(‖t‖ m, θ rad) of the PBVS error when the hand closed."""
    track_losses: int = 0
    """How many times the object or the hand target was lost in the grasp phase."""
    lift: LiftReport = field(default_factory=LiftReport)
    """What the lifts' vision check says so far: the attempts, the last verdict, the shift
    (`app.control.grasp_check`)."""

    def draw(self, image: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
        """The eye view: the tracked model (its edges or outline, green), the hand target (yellow),
        the gaze point (cyan cross), the face (magenta), the colour blob (red)."""
        return draw_object_view(image, intrinsics, spec=self.object, cMo=self.cMo, hand_points=self.hand_points,
                                gaze_point_c=self.gaze_point_c, face=self.face, blob_uv=self.blob_uv)


# --- the sequence ---------------------------------------------------------------------------------------
def _departs(tMh: pin.SE3, tMh_new: pin.SE3) -> bool:
    """Whether tMh_new is `APPROACH_REAIM_M` or `APPROACH_REAIM_DEG` away from tMh."""
    d = tMh.actInv(tMh_new)
    return (float(np.linalg.norm(d.translation)) > APPROACH_REAIM_M
            or math.degrees(float(np.linalg.norm(pin.log3(d.rotation)))) > APPROACH_REAIM_DEG)


def translation_t(x: float, y: float, z: float) -> pin.SE3:
    """A pure translation (m), to apply on the left of a pose in t: a displacement in t."""
    return pin.SE3(np.eye(3), np.array([x, y, z], dtype=float))


@dataclass(slots=True)
class StraightMove:
    """A straight-line move of the hand target on the believed kinematics, from tMh0 to tMh1 in `duration` s."""

    tMh0: pin.SE3
    tMh1: pin.SE3
    t0: float
    duration: float

    def at(self, t: float) -> pin.SE3:
        s = 1.0 if self.duration <= 0 else min(1.0, max(0.0, (t - self.t0) / self.duration))
        return self.tMh0 * pin.exp6(s * pin.log6(self.tMh0.inverse() * self.tMh1))

    def finished(self, t: float) -> bool:
        return t >= self.t0 + self.duration


@dataclass(slots=True)
class JointMove:
    """A straight line in joint space on the believed model, from q0 to q1 (`ARM` order, rad) in
    `duration` s: the open-loop approach to the posture the IK chose (`GraspSequence._approach_posture`)."""

    q0: np.ndarray
    q1: np.ndarray
    t0: float
    duration: float
    tMh1: pin.SE3
    """The hand target's pose q1 was solved for (a new aim re-solves when it departs from it)."""

    def at(self, t: float) -> np.ndarray:
        s = 1.0 if self.duration <= 0 else min(1.0, max(0.0, (t - self.t0) / self.duration))
        return self.q0 + s * (self.q1 - self.q0)

    def command(self, q: np.ndarray, t: float, gain: float = 3.0) -> np.ndarray:
        """q̇ (7,) following the line: its feed-forward (q1 - q0)/duration while it lasts, plus
        gain·(q(t) - q) (1/s)."""
        ff = (self.q1 - self.q0) / self.duration if not self.finished(t) and self.duration > 0 else 0.0
        return ff + gain * (self.at(t) - q)

    def finished(self, t: float) -> bool:
        return t >= self.t0 + self.duration


@dataclass(slots=True)
class PhaseState:
    """The current phase and what it keeps while it lasts (`GraspSequence.enter` starts a new one)."""

    phase: str = "find"
    """Its name."""
    t0: float | None = None
    """When it began (s; None until its first frame)."""
    message: str = "looking for the object by its colour"
    """The status line."""
    count: int = 0
    """Consecutive frames of what the phase waits for (a condition held, no progress)."""
    move: StraightMove | JointMove | None = None
    """The phase's straight-line move (in t, or in joint space for the approach), once started."""
    best_left: float | None = None
    """The least distance left so far of that move (m)."""

    def no_nearer(self, left: float, frames: int = 10, by: float = 0.0005) -> bool:
        """Whether a move has come no nearer than its best by `by` (m) for `frames` frames (it is as
        near as the arm goes: the believed target may be out of the believed reach)."""
        stalled = self.best_left is not None and left > self.best_left - by
        self.best_left = left if self.best_left is None else min(left, self.best_left)
        self.count = self.count + 1 if stalled else 0
        return self.count >= frames


@dataclass(slots=True)
class Grip:
    """What the sequence knows of its grasp once the hand closed."""

    hMo: pin.SE3 | None = None
    """Eq. (13) at closing: the object in the hand, hMo = cMh⁻¹·cMo."""
    closed_error: tuple[float, float] | None = None
    """(‖t‖ m, θ rad) of the PBVS error when the hand closed."""
    q_arm: np.ndarray | None = None
    """The arm's joints when it closed (rad)."""
    tMh: pin.SE3 | None = None
    """Where the believed kinematics put the hand target then."""


@dataclass(slots=True)
class _Track:
    """The object's tracking memory across frames (lost, hidden by the hand)."""

    losses: int = 0
    lost: bool = False
    last_tMo: pin.SE3 | None = None
    """The object's last tracked pose in t (believed kinematics: for the open-loop approach only)."""
    last_cMo: pin.SE3 | None = None
    """The object's last tracked pose in c (the gaze halts while it is hidden: c stays where it was)."""
    cMo_hidden: pin.SE3 | None = None
    """That pose, while the hand hides the object (or is about to: `held_in_c`)."""
    held_in_c: bool = False
    """The hand is within `HOLD_IN_C_M` of its grasp: cMo_hidden stays until the phase ends, or until
    fresh detections see the object moved."""
    hidden_frames: int = 0
    held_frames: int = 0
    """Frames since the pose was held in c (a fresh detection every `REDETECT_EVERY`)."""
    lift_frames: int = 0
    """Frames of the lift and its check without a track of the object (a fresh detection every
    `REDETECT_EVERY`)."""
    lift_held: bool = False
    """The lift's track of the object was started from where the closed hand holds it."""
    moved_cMo: list = field(default_factory=list)
    """The consecutive fresh detections that saw the object moved from the held pose (pin.SE3 each)."""
    tMh_open: pin.SE3 | None = None
    """The open-loop grasp's target, tMc(q)·cMo·oMh*, computed once (`GraspConfig.scheme`)."""


class Limits(NamedTuple):
    """The joint limits the laws avoid (`laws.limits_of`): the arm's and the gaze chain's."""

    arm: object
    gaze: object


class BelievedArm:
    """The grasping arm as the controller believes it: the robot model with its scratch data, the
    hand target's place on the wrist (wMh), the joint limits the laws avoid (the arm's and the gaze
    chain's), and the arm's inverse kinematics (`app.control.reach.ArmIK`, built when first asked)."""

    def __init__(self, model: RomeoModel, side: Side, wMh: pin.SE3, rho: float) -> None:
        self.model = model
        self.side: Side = side
        self.wMh = wMh
        """The hand target's pose on the wrist (believed)."""
        self.limits = Limits(limits_of(model, ARM[side], rho), limits_of(model, GAZE, rho))
        """The limits the laws avoid, `rho` the avoidance band (fraction of each joint's range)."""
        self._data = model.create_data()
        self._ik = None

    def kinematics(self, joints: JointState) -> Kinematics:
        """The believed kinematics at the joints (`Kinematics.at`, this arm's)."""
        return Kinematics.at(self.model, self._data, dict(zip(joints.names, joints.q)), arms=(self.side,))

    def hand_pose(self, kin: Kinematics) -> pin.SE3:
        """Where the believed kinematics put the hand target: tMw(q)·wMh."""
        return kin.tMw[self.side] * self.wMh

    def hides(self, kin: Kinematics, point_c: np.ndarray) -> bool:
        """Whether the believed forearm, from the elbow to the hand target, lies on the line of sight
        from the camera to `point_c` (3,) (in c), nearer than it, within `ARM_HIDES_M`."""
        self.model.forward(self._data, kin.q)
        elbow = kin.tMc.actInv(self.model.tMf(self._data, ELBOW_FRAME[self.side])).translation
        hand = kin.cMw(self.side).act(self.wMh.translation)
        p = np.asarray(point_c, dtype=float)
        x = elbow + np.linspace(0.0, 1.0, 16)[:, None] * (hand - elbow)  # points along the forearm (c)
        s = np.clip(x @ p / float(p @ p), 0.0, 1.0)  # each one's nearest point of the sight line, 0 … 1
        near = np.linalg.norm(x - s[:, None] * p, axis=1) < ARM_HIDES_M
        return bool(np.any(near & (s < 1.0)))

    @property
    def ik(self):
        """The arm's inverse kinematics on the believed model (`app.control.reach.ArmIK`)."""
        if self._ik is None:
            from app.control.reach import ArmIK

            self._ik = ArmIK(self.model, self.side)
        return self._ik


class GraspSequence:
    """The grasp sequences' phase machine (module docstring). A sequence adds its phases after the lift
    by overriding `after_lift_enter` / `after_lift_step`, with `enter`, `state`, `grip`, `hand_pose`,
    `move_arm`, `held_object_c` and `believed` (the arm's believed model: `wMh`, `limits`; its own
    state in its own attributes)."""

    face_phases: tuple[str, ...] = ()
    """Phases that look for a face (the hand-over's)."""

    def __init__(self, name: str, spec: ObjectSpec, model: RomeoModel, wMh: pin.SE3, perception: GraspPerception,
                 grasp: LearnedGrasp, config: GraspConfig, *, feature: Feature | None = None,
                 grasp_turn: float = 0.0) -> None:
        self.name = name
        self.spec = spec
        """The object's record."""
        self.side: Side = grasp.hand
        """The hand that grasps (the learned grasp's)."""
        self.layout = ARM_GAZE_LAYOUT[self.side]
        self.feature: Feature = feature or spec.feature
        """The hand's task: "pose" (eq. 5-10) or "cylinder" (eq. 11-12)."""
        self.believed = BelievedArm(model, self.side, wMh, config.rho)
        """What the controller believes of the grasping arm (its model, hand target, limits, IK)."""
        self.perception = perception
        self.grasp = grasp
        """The learned grasp it servoes to (oMh* turned by `grasp_turn`, chosen again as each approach starts)."""
        self.grasp_turn = grasp_turn
        """The symmetry turn about the object's axis applied to the learned grasp (rad)."""
        self.config = config
        self.state = PhaseState()
        """The current phase (`enter` starts the next)."""
        self.grip = Grip()
        """The grasp, once the hand closed."""
        self._continuity = ContinuityTerm(mu=4.0)
        self._track = _Track()
        self._check = LiftCheck()
        self._failure: str | None = None

    @property
    def phase(self) -> str:
        """The current phase's name."""
        return self.state.phase

    # --- Sequence protocol --------------------------------------------------------------------------
    def handle(self, command: object) -> None:
        """No commands: the demo runs by itself (moving the object is the scene's, not the controller's)."""

    def close(self) -> None:
        """Nothing to release (no threads)."""

    def perceive(self, frame: Frame, joints: JointState) -> dict:
        """This phase's trackers on the frame, and the believed kinematics at the image's joints."""
        kin = self.believed.kinematics(joints)
        out: dict = {"stamp": frame.stamp, "kin": kin}
        p = self.perception
        if self.phase == "find":
            out["blob"] = p.update_colour(frame.image, frame.stamp)
        elif self.phase in ("init", "place", "approach", "grasp", "lift", "verify"):
            hidden = self.phase == "grasp" and self._track.cMo_hidden is not None
            if self.phase == "grasp" and self._track.held_in_c:  # detected afresh now and then, never tracked
                self._track.held_frames += 1
                suspected = bool(self._track.moved_cMo)  # a detection saw it moved: confirm at once
                out["object"] = (p.detect_object(frame.image, frame.stamp)
                                 if suspected or self._track.held_frames % REDETECT_EVERY == 0
                                 else Detection.not_found(stamp=frame.stamp))
            elif self.phase in ("lift", "verify") and not p.tracking_object:
                # the hand in front of it: detected afresh every `REDETECT_EVERY` frames, not each frame
                # (its colour blob stands in for the check meanwhile, `LiftCheck.see_blob`), at the
                # tracker's own quality bar, as in the grasp phase: a box held from the top at (0.42,
                # 0.2) verified at 0.45-0.51, under the bar of a detection in the open (0.6), and with
                # its coloured face under the hand no blob either: "unseen" three times, held in truth
                self._track.lift_frames += 1
                out["object"] = (p.detect_object(frame.image, frame.stamp)
                                 if self._track.lift_frames % REDETECT_EVERY == 0
                                 else Detection.not_found(stamp=frame.stamp))
            elif not hidden or self._track.hidden_frames % REDETECT_EVERY == 0:  # detecting from scratch is costly
                out["object"] = p.update_object(frame.image, frame.stamp)
            else:
                out["object"] = Detection.not_found(stamp=frame.stamp)
            if self.phase in ("lift", "verify"):
                out["blob"] = p.update_colour(frame.image, frame.stamp)
            if self.phase in ("grasp", "lift", "verify"):
                out["hand"] = p.update_hand(frame.image, frame.stamp, kin.cMw(self.side) * self.believed.wMh)
        elif self.phase in self.face_phases:
            out["face"] = p.update_face(frame.image, frame.stamp)
        return out

    def step(self, perceived: dict, joints: JointState) -> StepResult:
        t, kin = perceived["stamp"], perceived["kin"]
        if self.state.t0 is None:
            self.state.t0 = t
        arm, gaze = np.zeros(7), np.zeros(6)
        halt: tuple[str, ...] = ()
        hands: dict = {}
        snap: dict = {}
        e_grasp = None
        if self._failure is None and self.phase != "done" and t - self.state.t0 > self.config.phase_timeout_s:
            self._failure = f"the {self.phase} phase did not end within {self.config.phase_timeout_s:.0f} s"
        if self._failure is None and self.phase != "done":
            arm, gaze, halt, hands, e_grasp, snap = self._phase_step(t, kin, perceived)
        done = self.phase == "done" or self._failure is not None
        q_dot = self.layout.join(arm=arm, gaze=gaze)
        cMo = perceived.get("object")
        cMo = cMo.cMo if cMo is not None and cMo.found else snap.get("cMo")
        hand = perceived.get("hand")
        face = perceived.get("face")
        blob = perceived.get("blob")
        snapshot = GraspSnapshot(
            stamp=t, phase=self.phase, message=self._failure or self.state.message,
            task_error=None if e_grasp is None else np.array(e_grasp, dtype=float),
            tracked=cMo is not None, task=self.name, object=self.spec,
            cMo=None if cMo is None else cMo.homogeneous,
            cMh=None if hand is None or not hand.found else hand.cMo.homogeneous,
            hand_points=None if hand is None or not hand.found else hand.points,
            gaze_point_c=snap.get("gaze_point"),
            face=None if face is None or not face.found else face.points,
            blob_uv=None if blob is None or not blob.found else blob.centre_uv,
            q_dot_arm=arm.copy(), grasp_error=None if e_grasp is None else np.array(e_grasp, dtype=float),
            closed_error=self.grip.closed_error, track_losses=self._track.losses, lift=self._check.report(),
            failure=self._failure)
        return StepResult(q_dot=q_dot, phase=self.phase, halt=halt, hands=hands, done=done,
                          failure=self._failure, snapshot=snapshot)

    # --- helpers ------------------------------------------------------------------------------------
    def enter(self, phase: str, t: float, message: str) -> None:
        """Start phase `phase` at t with the status line `message` (its state fresh)."""
        self.state = PhaseState(phase=phase, t0=t, message=message)
        self._continuity.reset()

    def hand_pose(self, kin: Kinematics) -> pin.SE3:
        """Where the believed kinematics put the hand target: tMw(q)·wMh."""
        return self.believed.hand_pose(kin)

    def move_arm(self, kin: Kinematics, tMh_d: pin.SE3, t: float, gain: Gain | None = None) -> tuple[np.ndarray, float]:
        """q̇ of the arm bringing the believed hand target to tMh_d (eq. 7-10 on the kinematics), and ‖t‖ left."""
        hdMh = tMh_d.actInv(self.hand_pose(kin))
        law = arm_command(kin, self.side, hdMh, self.believed.wMh, gain or self.config.move_gain,
                          limits=self.believed.limits.arm)
        return law.q_dot, float(np.linalg.norm(law.e[:3]))

    def follow_move(self, kin: Kinematics, t: float, goal: Callable[[pin.SE3], pin.SE3],
                    duration: float) -> tuple[np.ndarray, float, bool]:
        """A straight-line move of the hand target on the believed kinematics, begun on the phase's
        first call from where the hand is, tMh, to goal(tMh) in `duration` s: the arm's q̇ this frame,
        the distance left to the move's point of now (m), and whether its time is over."""
        if self.state.move is None:
            tMh = self.hand_pose(kin)
            self.state.move = StraightMove(tMh, goal(tMh), t, duration)
        arm, left = self.move_arm(kin, self.state.move.at(t), t, ConstantGain(3.0))
        return arm, left, self.state.move.finished(t)

    def let_go_step(self, t: float, kin: Kinematics, withdraw_t: np.ndarray, done: str,
                    withdrawing: str = "withdrawing the hand") -> tuple[np.ndarray, dict]:
        """The phases of a sequence that lets go ("release": the hand opens for 0.6 s; "withdraw": the
        hand target moves by withdraw_t (3,) in t (m) in 2 s; then "done" with the message `done`):
        the arm's q̇ and the hand commands of this frame. A sequence enters "release" itself."""
        arm, hands = np.zeros(7), {}
        if self.phase == "release":
            hands = {self.side: False}
            if t - self.state.t0 > 0.6:
                self.enter("withdraw", t, withdrawing)
        elif self.phase == "withdraw":
            arm, _, over = self.follow_move(kin, t, lambda tMh: translation_t(*withdraw_t) * tMh, 2.0)
            if over:
                self.enter("done", t, done)
        return arm, hands

    def _place_point(self) -> tuple[float, float]:
        K = self.perception.intrinsics
        fu, fv = self.config.place_uv
        return ((fu * K.width - K.u0) / K.px, (fv * K.height - K.v0) / K.py)

    def held_object_c(self, kin: Kinematics) -> np.ndarray:
        """Where the held object is, in c, from the kinematics and the grasp of eq. (13)."""
        assert self.grip.hMo is not None
        return (kin.cMw(self.side) * self.believed.wMh * self.grip.hMo).translation

    def hand_and_object_c(self, kin: Kinematics) -> np.ndarray:
        """The midpoint of the hand target and the held object's centre, in c (believed kinematics and
        eq. 13): what the gaze looks at while the lift's check needs both in view (a tall object held
        from the top has its centre far below the hand target: the eye on the centre loses the target)."""
        cMh = kin.cMw(self.side) * self.believed.wMh
        return 0.5 * (cMh.translation + (cMh * self.grip.hMo).translation)

    def _aim(self, tMo: pin.SE3) -> None:
        """As the open-loop approach starts, the learned grasp's symmetry turn (a box's quarter turns,
        a cylinder's any) of the largest joint-limit margin where the eye finds the object, tMo, on
        the believed model (`app.control.reach.best_turn`: grasp, approach and lift reached); the
        grasp is kept when no turn is reached there (the closed loop may still get it). A turn off
        square within the grip's tolerance is chosen before the run only (`choose_grasp`)."""
        from app.control.reach import best_turn

        choice = best_turn(self.believed.ik, self.believed.wMh, self.spec, self._approach_tMo(tMo), self.grasp,
                           lift_m=self.config.lift_m, off_square=False)
        if choice is not None and choice.turn != 0.0:
            self.grasp = choice.grasp
            self.grasp_turn = (self.grasp_turn + choice.turn) % (2 * math.pi)

    def _approach_posture(self, tMh_d: pin.SE3,
                          seeds: tuple[np.ndarray | pin.SE3 | None, ...]) -> tuple[np.ndarray, bool]:
        """The arm's joints (7,) (`ARM` order) where the open-loop approach ends, and whether they
        reach tMh_d: the inverse kinematics of the believed model (`app.control.reach.ArmIK`, the one
        that chose the grasp before the run) bringing the hand target to tMh_d, every joint
        `LIMIT_MARGIN` inside its limits, solved from each of `seeds` in turn (an arm posture; None:
        the grasp preset's start posture; a pose tMh: the posture solved for it from the start, as
        `app.control.reach.candidate_margin` seeds the approach with the grasp's): the first that
        reaches it (`APPROACH_REACH_M` / `_DEG`), else the one nearest. Where the IK reaches the aim,
        the approach goes there in joint space: a resolved-rate move to it ended with the elbow
        straight at its limit, a singular arm whose PBVS then asked ±1000 rad/s of the elbow and the
        wrist and never moved the hand (the box at (0.42, 0.10), turned 60°, --bias paper). Where it
        does not (a biased eye sees the object farther than it stands), the nearest posture of a
        stalled solve is no edge of the reach but a local minimum (18 cm / 44° off, the right arm's,
        the box at (0.42, -0.10), turned 15°: the joint-space move there swept the hand through the
        box). There the approach ends short of the aim, pulled toward the torso until the arm
        reaches it with margin (`_short_of`), and the second result says it reaches that: the biased
        eye's aim just past the reach (the box at (0.42, −0.10), turned 30°, right hand, --bias
        paper: seen 3.3 cm farther and 2 cm lower than it stands, the IK 7 cm off from every seed,
        while the true approach reaches with 0.43 rad of margin; 2 cm nearer the torso it reaches
        with 0.20 rad) is approached to there, and the closed loop does the rest; the straight line
        in t had ended with RElbowYaw and RWristYaw at their limits. Only where no pull up to
        `APPROACH_PULL_MAX_M` reaches is the approach the straight line in t (False)."""
        ik = self.believed.ik
        best, best_err = None, math.inf
        for seed in seeds:
            if isinstance(seed, pin.SE3):
                seed = ik.solve(seed * self.believed.wMh.inverse() * ik.wMg)[0]
            q, err_t, err_r = ik.solve(tMh_d * self.believed.wMh.inverse() * ik.wMg, seed)
            if err_t <= APPROACH_REACH_M and err_r <= math.radians(APPROACH_REACH_DEG):
                return q, True
            if err_t + 0.1 * err_r < best_err:  # m, and rad weighed as 10 cm each (`ArmIK.solve`'s stall test)
                best, best_err = q, err_t + 0.1 * err_r
        short = self._short_of(tMh_d, seeds[0] if isinstance(seeds[0], np.ndarray) else None)
        return (best, False) if short is None else (short, True)

    def _short_of(self, tMh_d: pin.SE3, q_now: np.ndarray | None) -> np.ndarray | None:
        """The posture (7,) putting the hand target short of tMh_d, an aim out of the believed reach:
        tMh_d pulled horizontally toward the torso's axis by the least multiple of `APPROACH_PULL_M`
        (up to `APPROACH_PULL_MAX_M`) whose IK reaches it (`APPROACH_REACH_M` / `_DEG`) with every
        arm joint `APPROACH_PULL_MARGIN` inside its limits, seeded by q_now; None if none does."""
        ik, wMg = self.believed.ik, self.believed.wMh.inverse() * self.believed.ik.wMg
        out = np.array([tMh_d.translation[0], tMh_d.translation[1], 0.0])
        norm = float(np.linalg.norm(out))
        if norm < 1e-6:
            return None
        out /= norm
        for k in range(1, round(APPROACH_PULL_MAX_M / APPROACH_PULL_M) + 1):
            aim = pin.SE3(tMh_d.rotation, tMh_d.translation - k * APPROACH_PULL_M * out)
            q, err_t, err_r = ik.solve(aim * wMg, q_now)
            if (err_t <= APPROACH_REACH_M and err_r <= math.radians(APPROACH_REACH_DEG)
                    and ik.margin(q) >= APPROACH_PULL_MARGIN):
                return q
        return None

    def _approach_tMo(self, tMo: pin.SE3) -> pin.SE3:
        """The object's frame the open-loop approach aims the learned grasp at: the tracked tMo; for a
        cylinder, with its turn about its axis removed: R = the smallest rotation taking z_t to z_o
        (identity for one standing upright), the origin tMo's. A round object has no heading, so the
        approach aims at the member of the grasp family {tMo·Rz(φ)·oMh*} whose hand has the
        orientation taught (in t, where the arm's reach is), and the cylinder task (free about the
        axis) keeps it: the can turned, the hand ends where it ends unturned (Fig. 9)."""
        if self.spec.shape != "cylinder":
            return tMo
        R = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), tMo.rotation[:, 2]).matrix()
        return pin.SE3(R, tMo.translation.copy())

    def _grasp_law(self, kin: Kinematics, cMh: pin.SE3, cMo: pin.SE3, t: float):
        """The hand's task for this frame: eq. (5)-(10) ("pose"), or (11)-(12) ("cylinder"): the error
        taken on the frame o_h the object would have in the hand at the learned grasp (o_h =
        h·oMh*⁻¹, its z along the axis), o*Mo_h = cMo⁻¹ · cMh · oMh*⁻¹, e = (t, z × z*), so that the
        rotation about the axis is left free (r_z = e[5] is zero throughout)."""
        if self.feature == "pose":
            hdMh = hand_error_pose(cMh, cMo, self.grasp.oMh)
            return arm_command(kin, self.side, hdMh, self.believed.wMh, self.config.arm_gain,
                               limits=self.believed.limits.arm, continuity=self._continuity, t=t)
        hMoh = self.grasp.oMh.inverse()  # the object's frame as the hand would hold it
        odMoh = cMo.actInv(cMh * hMoh)   # eq. (11): o_h seen from the tracked object
        return arm_command(kin, self.side, odMoh, self.believed.wMh * hMoh, self.config.arm_gain, feature="cylinder",
                           limits=self.believed.limits.arm, continuity=self._continuity, t=t)

    def _phase_step(self, t: float, kin: Kinematics, perceived: dict):
        cfg = self.config
        arm, gaze = np.zeros(7), np.zeros(6)
        halt: tuple[str, ...] = ()
        hands: dict = {}
        e_grasp = None
        snap: dict = {}
        if self.phase == "find":
            blob = perceived["blob"]
            if blob.found:
                K = self.perception.intrinsics
                u, v = blob.centre_uv
                point = np.array([(u - K.u0) / K.px, (v - K.v0) / K.py, 1.0]) * 0.5  # a direction: depth unknown
                gaze = gaze_command(kin, point, cfg.gaze_gain, limits=self.believed.limits.gaze).q_dot
                snap["gaze_point"] = point
                ok = float(np.hypot(point[0] / point[2], point[1] / point[2])) < 0.15
                self.state.count = self.state.count + 1 if ok else 0
                self.state.message = f"the {self.spec.name} found by its colour: looking at it"
                if self.state.count >= 2:
                    self.enter("init", t, f"initialising the {self.spec.name}'s model-based tracker")
            else:
                self.state.count = 0
                gaze = self._scan(kin, t)
                self.state.message = f"looking for the {self.spec.name} by its colour"
        elif self.phase == "init":
            det = perceived["object"]
            if det.found:
                gaze = gaze_command(kin, det.cMo.translation, cfg.gaze_gain, limits=self.believed.limits.gaze).q_dot
                snap["gaze_point"] = det.cMo.translation
                self.state.count += 1
                if self.state.count >= cfg.init_frames:
                    self.enter("place", t, f"the {self.spec.name} tracked: placing it in the image")
            else:
                self.state.count = 0
        elif self.phase == "place":
            det = perceived["object"]
            if det.found:
                pd = self._place_point()
                law = gaze_command(kin, det.cMo.translation, cfg.gaze_gain, limits=self.believed.limits.gaze,
                                   point_d=pd)
                gaze = law.q_dot
                snap["gaze_point"] = det.cMo.translation
                self.state.count = self.state.count + 1 if float(np.linalg.norm(law.e)) < cfg.gaze_tolerance else 0
                if self.state.count >= 3:
                    self.enter("approach", t, "open-loop approach of the hand (believed kinematics)")
            else:
                self._lose(t, "init")
                halt = ("arm",)
        elif self.phase == "approach":
            det = perceived["object"]
            if det.found:
                gaze = gaze_command(kin, det.cMo.translation, cfg.gaze_gain, limits=self.believed.limits.gaze,
                                    point_d=self._place_point()).q_dot
                snap["gaze_point"] = det.cMo.translation
                tMo = self._track.last_tMo = kin.tMc * det.cMo
                self._track.last_cMo = det.cMo
            elif self._track.last_tMo is not None and (float(np.linalg.norm(
                    self.hand_pose(kin).translation - self._track.last_tMo.translation)) < HIDDEN_BY_HAND_M
                    or self.believed.hides(kin, self._track.last_cMo.translation)):
                # the hand coming over it, or the forearm passing before the eye, hides it: it is where it was
                tMo = self._track.last_tMo
                snap["cMo"] = self._track.last_cMo  # … and the eye, halted, where it saw it
                halt = ("gaze",)
            else:  # lost: the arm stops at once; detect it again
                self._track.losses += 1
                self.perception.reset()
                self.enter("init", t, f"the {self.spec.name} was lost: arm stopped, detecting it again")
                return arm, gaze, ("arm",), hands, e_grasp, snap
            above = pin.SE3(np.eye(3), np.array([0.0, 0.0, APPROACH_ABOVE]))
            if self.state.move is None:
                self._aim(tMo)
            tMh_d = self._approach_tMo(tMo) * above * self.grasp.oMh
            move = self.state.move
            q = kin.q_arm[self.side]
            if move is None:  # begun: in joint space where the IK reaches the aim, else a straight line in t
                q1, reached = self._approach_posture(tMh_d, (q, None, self._approach_tMo(tMo) * self.grasp.oMh))
                move = self.state.move = (JointMove(q.copy(), q1, t, 3.0, tMh_d) if reached
                                          else StraightMove(self.hand_pose(kin), tMh_d, t, 3.0))
            elif isinstance(move, JointMove) and _departs(move.tMh1, tMh_d):  # the object seen elsewhere
                q1, reached = self._approach_posture(tMh_d, (move.q1, q))
                if reached:  # else the posture aimed at is kept (the eye's error: the closed loop takes it)
                    left_s = max(1.0, move.t0 + move.duration - t)
                    move = self.state.move = JointMove(q.copy(), q1, t, left_s, tMh_d)
                move.tMh1 = tMh_d
            if isinstance(move, JointMove):
                arm = move.command(q, t)
                left = float(np.max(np.abs(move.q1 - q)))
                nearer_by, tolerance = APPROACH_NEARER_RAD, APPROACH_TOLERANCE_RAD
            else:
                move.tMh1 = tMh_d
                arm, left = self.move_arm(kin, move.at(t), t, ConstantGain(3.0))
                if move.finished(t):
                    _, left = self.move_arm(kin, tMh_d, t)
                nearer_by, tolerance = 0.0005, cfg.move_tolerance_m
            if move.finished(t):
                # at the IK's posture (or the aim, in t), or no nearer (the believed aim may be out of the
                # believed reach): the closed loop that follows servoes the true hand to the true object
                if self.state.no_nearer(left, by=nearer_by) or left < tolerance:
                    self.enter("grasp", t, f"PBVS of the hand to the {self.spec.name}")
        elif self.phase == "grasp" and cfg.scheme == "open-loop":
            arm, halt = self._open_loop_step(t, kin)
        elif self.phase == "grasp":
            arm, gaze, halt, e_grasp, snap = self._grasp_step(t, kin, perceived)
        elif self.phase == "close":
            hands = {self.side: True}
            if t - self.state.t0 > 0.7:
                self.grip.q_arm = kin.q_arm[self.side].copy()
                self.grip.tMh = self.hand_pose(kin)  # where the believed kinematics put the hand at the grasp
                self._check.start(self.grip.hMo, cfg.lift_m)
                self.enter("lift", t, f"lifting the {self.spec.name} {100 * cfg.lift_m:.0f} cm")
            snap["gaze_point"] = self.held_object_c(kin)
        elif self.phase in ("lift", "verify", "reopen", "back_off"):
            arm, gaze, hands, snap = self._lift_step(t, kin, perceived)
        else:
            arm, gaze, hands, snap = self.after_lift_step(t, kin, perceived)
        return arm, gaze, halt, hands, e_grasp, snap

    def _lift_step(self, t: float, kin: Kinematics, perceived: dict):
        """The lift and its vision check (`app.control.grasp_check`), and a missed grasp's reopen and
        back-off before the next attempt."""
        cfg = self.config
        arm, gaze, hands, snap = np.zeros(7), np.zeros(6), {}, {}
        if self.phase in ("lift", "verify"):
            obj, hand = perceived.get("object"), perceived.get("hand")
            if self.phase == "lift":
                arm, left, over = self.follow_move(kin, t, lambda tMh: translation_t(0.0, 0.0, cfg.lift_m) * tMh,
                                                   cfg.lift_s)
                progress = min(1.0, (t - self.state.move.t0) / cfg.lift_s)
            else:
                progress, over, left = 1.0, True, 0.0
            blob = perceived.get("blob")
            seen = hand is not None and hand.found
            if seen and not self._track.lift_held and not self.perception.tracking_object:
                # at the lift's start the object is where the closed hand holds it (eq. 13 at closing),
                # whether it comes up or not: tracked from there, the part the hand covers left out, it
                # is followed up with the hand or left on the table (a detection from scratch of a box
                # held from the top near the eye found none: its top covered, its sides seen steeply)
                self.perception.hold(hand.cMo * self.grip.hMo, self._covered_above())
                self._track.lift_held = True
            if seen and self._check.hand_consistent(hand.cMo, kin.cMw(self.side) * self.believed.wMh):
                # the object's pose, and its colour blob, against the hand's
                if obj is not None and obj.found:
                    self._check.see_pose(hand.cMo, obj.cMo, progress)
                if blob is not None and blob.found:
                    self._check.see_blob(hand.cMo, blob.centre_uv, self.perception.intrinsics,
                                         kin.tMc.rotation[2], progress)  # z_t in c: up
            point = self.hand_and_object_c(kin)
            gaze = gaze_command(kin, point, cfg.gaze_gain, limits=self.believed.limits.gaze).q_dot
            snap["gaze_point"] = point
            if self.phase == "lift" and over and left < cfg.move_tolerance_m:
                self.enter("verify", t, f"checking by vision that the {self.spec.name} is in the hand")
            elif self.phase == "verify" and t - self.state.t0 >= STILL_S:
                verdict = self._check.verdict(over=t - self.state.t0 > EXTRA_S)
                if verdict == "held":
                    self._check.verdicts.append(verdict)
                    self.after_lift_enter(t, kin)
                elif verdict is not None:
                    self._missed(t, verdict)
        elif self.phase == "reopen":
            hands = {self.side: False}
            if t - self.state.t0 > 0.6:
                self.enter("back_off", t, "drawing the open hand back before trying again")
        else:  # back_off
            arm, _, over = self.follow_move(kin, t, lambda tMh: translation_t(-0.04, 0.0, 0.03) * tMh, 1.5)
            if over:
                self.perception.reset()
                self._track = _Track(losses=self._track.losses)
                self.grip = Grip()
                self.enter("init", t, f"attempt {self._check.attempts}: detecting the {self.spec.name} again")
        return arm, gaze, hands, snap

    def _covered_above(self) -> float | None:
        """z_o (m) above which the hand holding the object covers it from the eye: its upper half for
        a grasp from above its middle (the hand target above z_o = 0), None for one from its side."""
        return 0.0 if float(self.grasp.oMh.translation[2]) > 0.0 else None

    def _missed(self, t: float, verdict: str) -> None:
        """The lift's check says the hand does not hold the object: try again, or fail."""
        shift = self._check.shift_mm
        why = (f"it stayed {shift / 10:.0f} cm from where the hand held it" if verdict == "missed" and shift is not None
               else "vision never saw it with the hand")
        if self._check.retry(verdict):
            self.enter("reopen", t, f"the {self.spec.name} did not come up with the hand ({why}): opening it, "
                                    f"attempt {self._check.attempts} of {MAX_RETRIES + 1} next")
        else:
            self._failure = (f"the {self.spec.name} did not come up with the hand in {self._check.attempts} "
                             f"attempts (the last time {why})")

    def _scan(self, kin: Kinematics, t: float) -> np.ndarray:
        """No object in view: sweep the head slowly left and right (NeckYaw) about the table."""
        yaw = float(kin.q_gaze[0])
        target = 0.5 * math.sin(0.4 * (t - (self.state.t0 or t)))
        q_dot = np.zeros(6)
        q_dot[0] = np.clip(2.0 * (target - yaw), -0.4, 0.4)
        return q_dot

    def _lose(self, t: float, back_to: str) -> None:
        self._track.losses += 1
        self.perception.reset()
        self.enter(back_to, t, f"the {self.spec.name} was lost: arm stopped, detecting it again")

    def _grasp_step(self, t: float, kin: Kinematics, perceived: dict):
        """The grasp phase: eq. (5)-(10) (or (11)-(12)) on the views of the hand and the object.

        The hand closing in from the top hides the object from the eye: an object no longer tracked
        while the hand target is seen within `HIDDEN_BY_HAND_M` of it is taken as still where it was
        last tracked **in the camera frame**: the gaze halts while it is hidden (here and in the
        approach), so c has not moved since and that cMo holds — never carried through the believed
        head kinematics tMc(q), whose extrinsic error (Fig. 8's 3 cm, 2°) would not cancel. It is
        detected again every `REDETECT_EVERY` frames, and the gaze resumes when it is. Once the hand
        is within `HOLD_IN_C_M` of its grasp the object's last tracked pose is held in c the same
        way (the eye still) to the end of the phase: what the tracker would say of an object the
        hand covers is no better; but it is detected afresh every `REDETECT_EVERY` frames, and an
        object seen moved (`_moved`: someone moved it as the hand closed in, [Claudio16] §IV-A) is
        taken where it now is, tracked again and followed. Otherwise a lost object or hand target
        stops the arm at once, and the tracker detects it again."""
        cfg = self.config
        obj, hand = perceived["object"], perceived["hand"]
        snap: dict = {}
        gaze = np.zeros(6)
        cMo = obj.cMo if obj.found else None
        if self._track.held_in_c and cMo is not None and self._moved(cMo):
            self._track.held_in_c, self._track.moved_cMo = False, []
            self._track.cMo_hidden, self._track.hidden_frames = None, 0
            self._continuity.reset()
            self.state.count = 0
            self.state.message = f"the {self.spec.name} moved: following it"
        if self._track.held_in_c:
            cMo = snap["cMo"] = self._track.cMo_hidden
        elif cMo is not None:
            self._track.cMo_hidden, self._track.hidden_frames = None, 0
            self._track.last_tMo, self._track.last_cMo = kin.tMc * cMo, cMo
        elif hand.found and self._track.last_cMo is not None and float(np.linalg.norm(
                hand.cMo.translation - self._track.last_cMo.translation)) < HIDDEN_BY_HAND_M:
            self._track.cMo_hidden = cMo = self._track.last_cMo  # the eye halted: where it saw it last
            self._track.hidden_frames += 1
            snap["cMo"] = cMo
        if cMo is None or not hand.found:
            if not self._track.held_in_c:
                self._track.cMo_hidden, self._track.hidden_frames = None, 0
            if not self._track.lost:
                self._track.lost = True
                self._track.losses += 1
                self._continuity.reset()
            what = self.spec.name if cMo is None else "hand target"
            self.state.message = f"the {what} is lost: the arm stopped, detecting it again"
            if cMo is not None:  # keep looking at the object
                gaze = gaze_command(kin, cMo.translation, cfg.gaze_gain, limits=self.believed.limits.gaze,
                                    point_d=self._place_point()).q_dot
                snap["gaze_point"] = cMo.translation
            return np.zeros(7), gaze, ("arm",), None, snap
        if self._track.lost:
            self._track.lost = False
            self.state.message = f"PBVS of the hand to the {self.spec.name} (found again)"
        law = self._grasp_law(kin, hand.cMo, cMo, t)
        hidden = self._track.cMo_hidden is not None
        mid = 0.5 * (hand.cMo.translation + cMo.translation)  # the gaze on the hand and the object
        gaze = np.zeros(6) if hidden else gaze_command(kin, mid, cfg.gaze_gain, limits=self.believed.limits.gaze).q_dot
        snap["gaze_point"] = mid
        t_err, r_err = float(np.linalg.norm(law.e[:3])), float(np.linalg.norm(law.e[3:]))
        if self.feature == "cylinder":
            r_err = float(np.arcsin(min(1.0, r_err)))  # ‖z × z*‖ = sin θ
        tol_m = self.spec.tolerance_m if cfg.tolerance_m is None else cfg.tolerance_m
        tol_deg = self.spec.tolerance_deg if cfg.tolerance_deg is None else cfg.tolerance_deg
        ok = t_err < tol_m and math.degrees(r_err) < tol_deg
        self.state.count = self.state.count + 1 if ok else 0
        if t_err < HOLD_IN_C_M and not self._track.held_in_c:  # the hand about to cover it: hold it in c
            self._track.held_in_c, self._track.cMo_hidden, hidden = True, cMo, True
            self._track.held_frames, self._track.moved_cMo = 0, []
        self.state.message = (f"PBVS of the hand: {1000 * t_err:.1f} mm, {math.degrees(r_err):.1f}°"
                              + (" (the object held in the eye's frame, the eye still)" if hidden else ""))
        if self.state.count >= cfg.converge_frames:
            self.grip.closed_error = (t_err, r_err)
            self.grip.hMo = grasp_from_views(hand.cMo, cMo)  # eq. (13): the object in the hand
            self.enter("close", t, f"closing the hand on the {self.spec.name}")
            return np.zeros(7), np.zeros(6), (), law.e, snap
        return law.q_dot, gaze, ("gaze",) if hidden else (), law.e, snap

    def _open_loop_step(self, t: float, kin: Kinematics) -> tuple[np.ndarray, tuple[str, ...]]:
        """The grasp phase without the hand's feedback (`GraspConfig.scheme` "open-loop"): the grasp
        pose computed once, at the phase's first frame, from the object's last tracked pose and the
        believed head kinematics, tMh* = tMc(q)·cMo·oMh* (the approach's, `_approach_tMo`, without its
        height above); then a straight line there in `OPEN_LOOP_S` on the believed arm kinematics
        (`move_arm`), the eye still. The hand closes once the believed hand target is within
        `OPEN_LOOP_TOLERANCE_M` of tMh*, or no nearer; the grasp of eq. (13) is then the believed one,
        hMo = tMh(q)⁻¹·tMo."""
        if self._track.tMh_open is None:
            assert self._track.last_tMo is not None  # the approach tracked it
            self._track.tMh_open = self._approach_tMo(self._track.last_tMo) * self.grasp.oMh
        tMh_d = self._track.tMh_open
        if self.state.move is None:
            self.state.move = StraightMove(self.hand_pose(kin), tMh_d, t, OPEN_LOOP_S)
        arm, left = self.move_arm(kin, self.state.move.at(t), t, ConstantGain(3.0))
        self.state.message = f"open-loop grasp on the believed kinematics: {1000 * left:.1f} mm left"
        if self.state.move.finished(t):
            arm, left = self.move_arm(kin, tMh_d, t)
            if left < OPEN_LOOP_TOLERANCE_M or self.state.no_nearer(left):
                d = tMh_d.actInv(self.hand_pose(kin))
                self.grip.closed_error = (float(np.linalg.norm(d.translation)), float(np.linalg.norm(pin.log3(d.rotation))))
                self.grip.hMo = self.hand_pose(kin).actInv(self._track.last_tMo)  # eq. (13), believed
                self.enter("close", t, f"closing the hand on the {self.spec.name} (open loop)")
                return np.zeros(7), ()
        return arm, ("gaze",)

    def _moved(self, cMo: pin.SE3) -> bool:
        """Whether a fresh detection cMo, with the ones before it in a row, says that the object held
        in c has moved: each off the held pose by more than `MOVED_M` or `MOVED_DEG` (a cylinder's
        axis: its turn about it is no move), `MOVED_DETECTIONS` of them within `MOVED_AGREE_M` of each
        other, each still standing on the table where the held pose stands (`MOVED_TILT_DEG`,
        `MOVED_HEIGHT_M`; one that does not is left out). A detection that agrees with the held pose
        clears the count."""
        held = self._track.cMo_hidden
        d = held.actInv(cMo)
        tilt = math.acos(float(np.clip(held.rotation[:, 2] @ cMo.rotation[:, 2], -1.0, 1.0)))  # of z_o (rad)
        if math.degrees(tilt) > MOVED_TILT_DEG or abs(float(d.translation[2])) > MOVED_HEIGHT_M:
            return False  # not the object standing on the table (`MOVED_TILT_DEG`): not counted either way
        angle = tilt if self.spec.shape == "cylinder" else float(np.linalg.norm(pin.log3(d.rotation)))
        if float(np.linalg.norm(d.translation)) <= MOVED_M and math.degrees(angle) <= MOVED_DEG:
            self._track.moved_cMo = []
            return False
        seen = self._track.moved_cMo
        if seen and float(np.linalg.norm(seen[-1].translation - cMo.translation)) > MOVED_AGREE_M:
            seen.clear()
        seen.append(cMo)
        return len(seen) >= MOVED_DETECTIONS

    # --- the task's phases ----------------------------------------------------------------------------
    def after_lift_enter(self, t: float, kin: Kinematics) -> None:  # pragma: no cover - overridden
        self.enter("done", t, "done")

    def after_lift_step(self, t: float, kin: Kinematics, perceived: dict):  # pragma: no cover - overridden
        return np.zeros(7), np.zeros(6), {}, {}


def build_grasp(cls: type[GraspSequence], context, **kw) -> GraspSequence:
    """A grasp sequence of class `cls` for the object and hand of a registry entry's `context`
    (`app.control.sequences.SequenceContext`); options: "grasp_config" a `GraspConfig`, "hand" (default
    the object's first learned grasp's), "grasp" (its name), "choice" (an `app.control.reach.GraspChoice`:
    the hand and the turned learned grasp chosen for where the object stands, in place of "hand" and
    "grasp"), "feature" ("pose" or "cylinder"), and "grasp_folder" (where the learned grasps are
    read, default assets/grasps)."""
    from app.objects import load_grasp

    spec = context.object
    if spec is None:
        raise ValueError(f"the sequence {context.name!r} names no object to grasp")
    opts = context.options
    turn = 0.0
    if opts.get("choice") is not None:
        grasp, turn = opts["choice"].grasp, opts["choice"].turn
    else:
        hand = opts.get("hand") or (spec.grasps[0].hand if spec.grasps else "left")
        grasp = load_grasp(spec, hand, opts.get("grasp"), opts.get("grasp_folder"))
    perception = GraspPerception(spec, context.intrinsics, side=grasp.hand, target_kind=context.target)
    return cls(context.name, spec, context.model, pin.SE3(np.asarray(context.wMh[grasp.hand])), perception, grasp,
               opts.get("grasp_config") or GraspConfig(), feature=opts.get("feature"), grasp_turn=turn, **kw)
