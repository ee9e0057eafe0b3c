"""Did the object come up with the hand? The vision check of a grasp's lift, and its retries.

A hand that closed where the PBVS said (its error measured by vision, possibly wrong: a hidden
object's pose carried through biased head kinematics, biased intrinsics) may hold nothing. The
check needs no force sensor, only the two poses the grasp already tracks: while the hand lifts,
each frame that sees both the hand target (cMh) and the object (cMo) gives the object in the hand,

    hMo(t) = cMh(t)⁻¹ · cMo(t)                                   (eq. 13, at every frame)

which a held object keeps (it moves with the hand) and an object left on the table loses by about
the height lifted. The check compares hMo(t) with the grasp at closing (`Grip.hMo`, eq. 13 then):

    s(t) = ‖hMo(t).t − hMo(close).t‖   (m)                          (`pose_shift`)

The object's pose during the lift comes from its model tracker, started at the lift's first frame
where the closed hand holds it, cMh·hMo(close) (`GraspPerception.hold`: both hypotheses, held or
left behind, start there), the part a grip from the top covers (the upper half) left out of its
template; a detection from scratch replaces a lost track every few frames. A hand holding the
object from the top may still hide too much of it; then the object's colour blob stands in for
it: its centroid (u, v) against where the held object's centre would be, X = cMh(t)·hMo(close).t,
projected, the gap b(t) = ((u, v) − π(X))·Z_X / p_x taken at X's depth.
The blob's visible part is not its centre (the hand covers some), so the gap is compared with the
gap b(t₀) of the first frame early in the lift (by `START_UNTIL`, the hand risen p₀ of the lift),
and a miss gives the rise since then as the eye sees it, (p − p₀)·ℓ⊥ (ℓ⊥: the lift's displacement
across the line of sight to X: a lift seen from above is foreshortened):

    s(t) = ‖Δb(t)‖ / ((p − p₀)·ℓ⊥) · lift   (m, as the poses' s)   (`see_blob`)

Δb(t) is the gap's change since t₀, summed frame to frame, Δb = Σ (b(k) − b(k−1)), a step larger
than `BLOB_SWITCH_M` beyond the whole lift's share of those frames, (p(k) − p(k−1))·lift, left out:
the blob is the largest connected component of the colour, and a label in several pieces (the can's)
changes piece as the hand uncovers it — a jump of its centroid (5 cm, one frame) that is no motion.
Compared with b(t₀) directly, such a jump at the lift's start cancelled a can's 12 cm left behind on
the table (the open-loop grasp under `--bias kinematic` ×3 called "held": shift 8 mm).

over the frames of the lift's top (the hand risen `COUNT_FROM` of the lift or more) and of a
still moment after it (`STILL_S`, longer — up to `EXTRA_S` — while the frames are too few). The
poses decide when at least `MIN_POSE_FRAMES` frames tracked the object's pose (a whole object
seen away from the hand is the strongest evidence), else the blobs, with at least `MIN_FRAMES`:
the object is **held** when the median s is below `MISSED_FRACTION` of the lift, **missed**
when it is above; frames too few by the end of the wait: **unseen** (a miss: a success is never
assumed). The camera's pose cancels out of hMo (both poses are in the same image), so the head's
biased kinematics do not enter; the biased intrinsics scale both poses alike.

The hand target's tracker may latch onto something else at the top of the lift (seen: a jump of
18 cm in one frame); a frame whose cMh departs from the believed kinematics' cMh by more than
`HAND_JUMP_M` beyond their offset at the lift's first frame is not counted (`hand_consistent`: the
believed kinematics only vet the measurement, their constant error cancels in the offset).

A miss opens the hand, backs it off and tries the whole grasp again from the object's detection,
at most `MAX_RETRIES` times, each attempt counted (`LiftCheck.attempts`); then the sequence fails
with a sentence.

>>> check = LiftCheck()
>>> check.start(pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.06])), lift_m=0.12)
>>> cMh, cMo = pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.5])), pin.SE3(np.eye(3), np.array([0.0, 0.12, 0.56]))
>>> for k in range(4):   # the object stayed on the table: 12 cm below where the hand holds
...     check.see_pose(cMh, cMo, progress=1.0)
>>> check.verdict(over=True)
'missed'
>>> round(check.shift_mm)
120
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import pinocchio as pin

from app.control.laws import MIN_GAZE_DEPTH
from servo.camera import CameraIntrinsics

Verdict = Literal["held", "missed", "unseen"]

MISSED_FRACTION = 0.5
"""The object is missed when it has fallen behind the hand by more than this fraction of the lift."""
MIN_FRAMES = 3
"""Frames seeing the hand target and the object's blob needed for a verdict by the blobs."""
MIN_POSE_FRAMES = 2
"""Frames tracking the hand target's and the object's poses needed for a verdict by the poses."""
START_UNTIL = 0.4
"""The blob's reference gap is taken from a frame before this fraction of the lift (the hand,
just closed, may cover the whole blob at first)."""
COUNT_FROM = 0.85
"""Frames count from this fraction of the lift on (lower, a missed object is still too near the hand)."""
STILL_S = 0.5
"""The hand stays still this long at the top of the lift, to look (s) …"""
EXTRA_S = 2.0
"""… and up to this long while the frames are too few for a verdict (s)."""
BLOB_SWITCH_M = 0.015
"""A frame-to-frame change of the blob's gap this much (m, at X's depth) beyond the lift's rise over
those frames is the blob changing component, not the object moving (`see_blob`)."""
HAND_JUMP_M = 0.03
"""A hand-target pose this far (m) off its offset from the believed kinematics' is an outlier."""
MAX_RETRIES = 2
"""A missed grasp is tried again at most this many times."""


@dataclass(frozen=True, slots=True)
class LiftReport:
    """What the lifts' vision check says so far (`LiftCheck.report`): a frame's snapshot shows it."""

    attempts: int = 1
    """The grasp attempts so far (a missed one is tried again)."""
    verdict: str | None = None
    """The last lift's vision verdict ("held", "missed", "unseen"), None before one ended."""
    shift_mm: float | None = None
    """The object's median shift in the hand during that lift, as vision measured it (mm)."""


@dataclass(slots=True)
class LiftCheck:
    """The vision check of the lifts of one grasp sequence (module docstring)."""

    attempts: int = 1
    """The grasp attempts so far (the first is 1)."""
    hMo_closed: pin.SE3 | None = None
    """The object in the hand at closing (eq. 13)."""
    lift_m: float = 0.12
    """The height lifted (m)."""
    shifts: list[float] = field(default_factory=list)
    """s (m) of the frames of this lift's top that tracked both poses …"""
    blob_shifts: list[float] = field(default_factory=list)
    """… and of those that saw the hand target and the object's blob only."""
    blob_start: tuple[np.ndarray, float] | None = None
    """(b(t₀), p₀): the blob's reference gap (m at X's depth, (2,)) and the lift's progress then."""
    blob_last: tuple[np.ndarray, float, np.ndarray] | None = None
    """(b, p, Δb) of the last frame that saw the blob: its gap, the lift's progress, the gap's change
    since t₀ summed frame to frame (module docstring)."""
    hand_offset: np.ndarray | None = None
    """The measured hand target's offset from the believed one at the lift's first frame (c, m)."""
    verdicts: list[str] = field(default_factory=list)
    """Each finished attempt's verdict."""

    def start(self, hMo_closed: pin.SE3, lift_m: float) -> None:
        """A lift of `lift_m` begins; the grasp at closing is the reference."""
        self.hMo_closed, self.lift_m = hMo_closed, float(lift_m)
        self.shifts, self.blob_shifts, self.blob_start, self.hand_offset = [], [], None, None
        self.blob_last = None

    def hand_consistent(self, cMh: pin.SE3, cMh_believed: pin.SE3) -> bool:
        """Whether the measured hand target keeps its offset from the believed one (module docstring)."""
        offset = cMh.translation - cMh_believed.translation
        if self.hand_offset is None:
            self.hand_offset = offset
        return float(np.linalg.norm(offset - self.hand_offset)) < HAND_JUMP_M

    def see_pose(self, cMh: pin.SE3, cMo: pin.SE3, progress: float) -> None:
        """A frame that tracked the object's pose and the hand target's, `progress` of the lift done
        (0 … 1; frames before `COUNT_FROM` are not counted)."""
        if self.hMo_closed is None or progress < COUNT_FROM:
            return
        self.shifts.append(float(np.linalg.norm(cMh.actInv(cMo).translation - self.hMo_closed.translation)))

    def see_blob(self, cMh: pin.SE3, uv: np.ndarray, K: CameraIntrinsics, up_c: np.ndarray, progress: float) -> None:
        """A frame that saw the hand target and the object's colour blob (centroid uv, pixels); up_c
        (3,) the lift's direction in c (the believed head's: it only scales the test)."""
        if self.hMo_closed is None:
            return
        X = cMh.act(self.hMo_closed.translation)
        if X[2] <= MIN_GAZE_DEPTH:
            return
        b = (np.asarray(uv, float) - K.project(X)) * float(X[2]) / K.px
        if self.blob_start is None:
            if progress <= START_UNTIL:
                self.blob_start = (b, progress)
                self.blob_last = (b, progress, np.zeros(2))
            return
        b_prev, p_prev, moved = self.blob_last
        step = b - b_prev
        if float(np.linalg.norm(step)) <= BLOB_SWITCH_M + max(0.0, progress - p_prev) * self.lift_m:
            moved = moved + step
        self.blob_last = (b, progress, moved)
        if progress < COUNT_FROM:
            return
        _, p0 = self.blob_start
        ray = X / float(np.linalg.norm(X))
        lift = self.lift_m * np.asarray(up_c, float) / float(np.linalg.norm(up_c))
        seen = (progress - p0) * float(np.linalg.norm(lift - (lift @ ray) * ray))
        if seen > 0.2 * self.lift_m:  # a rise seen almost along the line of sight says nothing
            self.blob_shifts.append(float(np.linalg.norm(moved)) * self.lift_m / seen)

    def _deciding(self) -> list[float]:
        """The frames the verdict reads: the poses' when enough, else the blobs'."""
        return self.shifts if len(self.shifts) >= MIN_POSE_FRAMES else self.blob_shifts

    @property
    def shift_mm(self) -> float | None:
        """The median s of this lift so far (mm) of the frames the verdict reads, None before any."""
        s = self._deciding()
        return None if not s else 1000.0 * float(np.median(s))

    def verdict(self, *, over: bool) -> Verdict | None:
        """"held", "missed", or, when the frames were too few, None while waiting (`over` False: the
        extra wait is not over) and "unseen" once it is."""
        s = self._deciding()
        if len(s) >= (MIN_POSE_FRAMES if s is self.shifts else MIN_FRAMES):
            return "held" if float(np.median(s)) < MISSED_FRACTION * self.lift_m else "missed"
        return "unseen" if over else None

    def report(self) -> LiftReport:
        """The attempts, the last finished attempt's verdict and this lift's shift, as they stand."""
        return LiftReport(attempts=self.attempts, verdict=self.verdicts[-1] if self.verdicts else None,
                          shift_mm=self.shift_mm)

    def retry(self, verdict: str) -> bool:
        """Note a failed attempt's verdict; True when another attempt is allowed (then counted)."""
        self.verdicts.append(verdict)
        if self.attempts > MAX_RETRIES:
            return False
        self.attempts += 1
        return True
