"""Reach: which hand and which learned grasp reach an object where it stands, on the believed model.

Before a grasp runs, the controller asks its own (possibly wrong) kinematic model whether, and how
well, each hand can take the object where it stands (the place a user or a set-up gives): for each
of the object's learned grasps oMh* (`app.objects.learned`), turned by each turn about its axis z_o
that still holds it (`grasp_turns`: a square box's quarter turns, each give or take its record's
`turn_tolerance_deg`, a cylinder's any turn), the hand target h must reach, with the arm's joints
`LIMIT_MARGIN` inside their limits,

    tMh* = tMo · Rz(φ) · oMh*                  the grasp
    tMh_a = tMo · Tz(APPROACH_ABOVE) · Rz(φ) · oMh*    where the open-loop approach ends
    tMh_l = Tz_t(lift) · tMh*                  the top of the lift

each within `REACH_TOLERANCE_M` / `REACH_TOLERANCE_DEG` of the palm's centre (the grip frame g,
origin `GRASP_POINT_w` in w's axes), by damped least squares on the arm's 7 joints (pinocchio, the
arm chain alone) with a null-space pull toward the middle of each joint's range. A candidate's
**margin** is the least distance of a joint from its limits over the three poses (rad); the choice
(`choose_grasp`) is the reachable candidate of the largest margin, among both hands for `auto`.
For a cylinder the turn φ is the one the sequence's approach aims at (`GraspSequence._approach_tMo`
takes the can's frame upright, unturned: the hand's heading in t is the taught one turned by φ).

Kinematics only: collisions, the eye's view and the true robot are not in it. The map of the
table's cells (`reach_map`) is what `romeo-maze reach` computes and draws (`app.sweep.workspace`).
The hand and the grasp are chosen before the run from where the object is said to stand (the
place asked, else its rest place); the sequence chooses the symmetry turn again (`best_turn`,
among the symmetries only) where the eye finds the object, as its open-loop approach starts.

A box's turns within its tolerance matter where Romeo's wrist is short: WristYaw spans ±25°, and
a face-square grip that needs it 0.05 rad from its limit ends the PBVS in the joint-limit
avoidance's band, where the two fight (a limit cycle of ±0.8 rad/s at 5-7 mm, short of the box's
3 mm); 10° off square keeps it 0.25 rad clear. They are taken only where no square grip reaches
with `SQUARE_MARGIN`, and only before the run: a turned grip can meet the box's top edges, and a
biased eye that sees the box elsewhere (Fig. 8's, 3.5 cm off at the rest place) can find no square
grip there that reaches on the believed model while the one chosen before the run still grasps it.

>>> from app.objects import object_spec
>>> from app.robot.belief import Belief
>>> c = choose_grasp(object_spec("box"), Place((0.33, 0.10), 0.5708), "auto", Belief.nominal(), table_z=-0.30)
>>> c.hand, c.grasp.name, c.margin_rad > LIMIT_MARGIN
('left', 'top', True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cache

import numpy as np
import pinocchio as pin

from app.errors import UsageError
from app.objects import LearnedGrasp, ObjectSpec, Place, load_grasp
from app.robot.belief import Belief
from app.robot.model import RomeoModel
from app.robot.postures import ready_posture
from app.robot.romeo import ARM, SIDES, WRIST_FRAME, Side
from app.robot.tray import GRASP_POINT_w

REACH_TOLERANCE_M = 0.002
"""A pose is reached when the palm's centre is within this of its target (m) …"""
REACH_TOLERANCE_DEG = 2.0
"""… and its orientation within this (deg)."""
LIMIT_MARGIN = 0.05
"""The IK keeps every arm joint this far inside its limits (rad): a reached pose has at least this margin."""
CYLINDER_TURN_STEP = math.radians(15.0)
"""A cylinder's grasp turns about its axis are tried every this much (rad)."""
TURN_TOLERANCE_STEP = math.radians(5.0)
"""A box's grasp turns within its `turn_tolerance_deg` of a symmetry are tried every this much (rad)."""
SQUARE_MARGIN = 0.08
"""A grip square to a box's faces (a symmetry of the learned grasp) is kept when it reaches with at
least this margin (rad), and only otherwise one turned within the tolerance: square, the fingers
close beside the faces; turned 10°, they can meet the top's edges (seen: the box at its rest place,
--bias fig8, the hand held 5.5 mm above its grasp for 30 s). Below it a joint stands within the
joint-limit avoidance's band of the shortest joint (WristYaw's: ρ = 0.1 of 0.87 rad)."""
IK_ITERATIONS = 150
"""Most damped-least-squares steps of one solve."""
STALL_ITERATIONS = 15
"""A solve that has not come 5 % nearer in this many steps, and is not there, stops (unreached)."""
HANDS = ("left", "right", "auto")
"""What `--hand` accepts: a hand, or `auto` (the one of the best margin)."""


class Unreachable(UsageError):
    """No hand reaches the object where it stands (on the believed model); the message says why, in one line."""


@dataclass(frozen=True, slots=True, kw_only=True)
class GraspChoice:
    """A hand and a learned grasp for an object where it stands (`choose_grasp`)."""

    hand: Side
    """The hand that grasps."""
    grasp: LearnedGrasp
    """The learned grasp, its oMh* turned by `turn` (what the sequence servoes to)."""
    turn: float
    """The turn φ about z_o (a symmetry, give or take the tolerance) applied to the learned oMh* (rad)."""
    margin_rad: float
    """Least distance of an arm joint from its limits over grasp, approach and lift (rad, believed model)."""


class ArmIK:
    """Inverse kinematics of one arm on a (believed) model: the arm chain alone, every other joint at
    the grasp preset's start (`app.robot.postures.ready_posture`)."""

    def __init__(self, model: RomeoModel, side: Side) -> None:
        self.side = side
        full = model.model
        q_ref = model.q_from_dict(ready_posture())
        keep = {full.getJointId(n) for n in ARM[side]}
        lock = [j for j in range(1, full.njoints) if j not in keep]
        self.model = pin.buildReducedModel(full, lock, q_ref)
        self.data = self.model.createData()
        self.frame = self.model.getFrameId(WRIST_FRAME[side])
        order = [self.model.getJointId(n) for n in ARM[side]]
        self.index = np.array([self.model.joints[j].idx_q for j in order])
        self.lo, self.hi = self.model.lowerPositionLimit[self.index], self.model.upperPositionLimit[self.index]
        self.q_start = q_ref[model.indices(ARM[side])]
        self.wMg = pin.SE3(np.eye(3), np.asarray(GRASP_POINT_w, dtype=float))

    def solve(self, tMg: pin.SE3, q0: np.ndarray | None = None) -> tuple[np.ndarray, float, float]:
        """q_arm (7,) bringing the palm's grip frame g to tMg, and the residual (m, rad)."""
        lo, hi = self.lo + LIMIT_MARGIN, self.hi - LIMIT_MARGIN
        mid, span = (self.lo + self.hi) / 2, self.hi - self.lo
        q = np.clip(self.q_start if q0 is None else q0, lo, hi).astype(float)
        qf = np.zeros(self.model.nq)
        gXw = self.wMg.inverse().toActionMatrix()
        err_t = err_r = math.inf
        checkpoint = math.inf
        for k in range(IK_ITERATIONS):
            qf[self.index] = q
            pin.framesForwardKinematics(self.model, self.data, qf)
            tMg_now = self.data.oMf[self.frame] * self.wMg
            e = pin.log6(tMg_now.inverse() * tMg).vector
            err_t, err_r = float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))
            J = gXw @ pin.computeFrameJacobian(self.model, self.data, qf, self.frame, pin.LOCAL)[:, self.index]
            J_pinv = J.T @ np.linalg.inv(J @ J.T + 1e-4 * np.eye(6))
            null = (np.eye(7) - J_pinv @ J) @ (0.3 * (mid - q) / span)
            step = J_pinv @ e + null
            q = np.clip(q + 0.7 * step, lo, hi)
            if err_t < 2e-4 and err_r < 2e-3 and float(np.linalg.norm(null)) < 2e-3:
                break
            if k % STALL_ITERATIONS == 0:  # no longer coming nearer, and not there: a joint limit holds it
                err = err_t + 0.1 * err_r
                if err > 0.95 * checkpoint and (err_t > REACH_TOLERANCE_M or err_r > math.radians(REACH_TOLERANCE_DEG)):
                    break
                checkpoint = err
        return q, err_t, err_r

    def margin(self, q: np.ndarray) -> float:
        """Least distance of a joint of q_arm (7,) from its limits (rad)."""
        return float(np.min(np.minimum(q - self.lo, self.hi - q)))


@cache
def _ik(belief: Belief, side: Side) -> ArmIK:
    return ArmIK(belief.model(), side)


def grasp_turns(spec: ObjectSpec) -> tuple[float, ...]:
    """The turns φ about z_o (rad) a learned grasp may take and still hold the object: a cylinder's every
    `CYLINDER_TURN_STEP`; for a box, the symmetries that leave it as the grasp sees it (a square
    section's quarter turns, any other's half turn), each also offset by every `TURN_TOLERANCE_STEP`
    within its record's `turn_tolerance_deg` (nearest the symmetry first: the unturned grasp wins a tie).

    >>> from app.objects import object_spec
    >>> [round(math.degrees(t)) for t in grasp_turns(object_spec("box"))[:5]]
    [0, -5, 5, -10, 10]
    """
    if spec.shape == "cylinder":
        return tuple(k * CYLINDER_TURN_STEP for k in range(round(2 * math.pi / CYLINDER_TURN_STEP)))
    step = _symmetry_step(spec)
    symmetries = tuple(k * step for k in range(round(2 * math.pi / step)))
    steps = int(math.floor(math.radians(spec.turn_tolerance_deg) / TURN_TOLERANCE_STEP + 1e-9))
    offsets = (0.0, *(sign * k * TURN_TOLERANCE_STEP for k in range(1, steps + 1) for sign in (-1.0, 1.0)))
    return tuple(turn + offset for turn in symmetries for offset in offsets)


def aimed_tMo(spec: ObjectSpec, place: Place, table_z: float) -> pin.SE3:
    """The object's frame a grasp is aimed at where it stands: upright at `place` on the table top
    (at height `table_z` in t, m); a cylinder unturned (it has no heading: `GraspSequence._approach_tMo`)."""
    yaw = 0.0 if spec.shape == "cylinder" else float(place.yaw)
    return pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, yaw),
                   np.array([float(place.xy[0]), float(place.xy[1]), table_z + spec.height / 2]))


def candidate_margin(ik: ArmIK, wMh: pin.SE3, tMo: pin.SE3, oMh: pin.SE3, *, lift_m: float = 0.12,
                     above_m: float | None = None) -> float | None:
    """The margin (rad) of one candidate grasp (module docstring), or None when a pose is not reached."""
    from app.control.grasp import APPROACH_ABOVE

    above = APPROACH_ABOVE if above_m is None else above_m
    hMg = wMh.inverse() * ik.wMg
    tMh = tMo * oMh
    poses = (tMh, pin.SE3(np.eye(3), np.array([0.0, 0.0, lift_m])) * tMh,
             tMo * pin.SE3(np.eye(3), np.array([0.0, 0.0, above])) * oMh)
    margin, q = math.inf, None
    tol_r = math.radians(REACH_TOLERANCE_DEG)
    for pose in poses:
        q, err_t, err_r = ik.solve(pose * hMg, q)
        if err_t > REACH_TOLERANCE_M or err_r > tol_r:
            return None
        margin = min(margin, ik.margin(q))
    return margin


def turned(grasp: LearnedGrasp, turn: float) -> LearnedGrasp:
    """The learned grasp with its oMh* turned by φ about z_o: Rz(φ)·oMh*."""
    if turn == 0.0:
        return grasp
    return replace(grasp, oMh=pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, turn), np.zeros(3)) * grasp.oMh)


def best_turn(ik: ArmIK, wMh: pin.SE3, spec: ObjectSpec, tMo: pin.SE3, grasp: LearnedGrasp, *,
              lift_m: float = 0.12, off_square: bool = True) -> GraspChoice | None:
    """Of `grasp` turned by each turn that holds the object (`grasp_turns`), the reachable one of the
    largest margin for the object at tMo (`candidate_margin`), None when none is reached — a turn
    off the object's symmetries only when none of those reaches it with `SQUARE_MARGIN`, and never
    with `off_square` False (the sequence's second look, `GraspSequence._aim`)."""
    found = _best_turn(spec, lambda turn: candidate_margin(ik, wMh, tMo, turned(grasp, turn).oMh, lift_m=lift_m),
                       off_square=off_square)
    if found is None:
        return None
    turn, margin = found
    return GraspChoice(hand=ik.side, grasp=turned(grasp, turn), turn=turn, margin_rad=margin)


def _best_turn(spec: ObjectSpec, margin_of, *, off_square: bool = True) -> tuple[float, float] | None:
    """(turn, margin) of the largest margin among `grasp_turns` (margin_of(turn): rad, or None when
    not reached), the symmetries first and the turns off square only when none of those has
    `SQUARE_MARGIN` (and `off_square`); None when none is reached. The first of equal margins wins."""
    turns = grasp_turns(spec)
    square = [t for t in turns if _is_symmetry(spec, t)]
    best: tuple[float, float] | None = None
    for group in (square, [t for t in turns if not _is_symmetry(spec, t)] if off_square else []):
        if best is not None and best[1] >= SQUARE_MARGIN:
            break
        for turn in group:
            margin = margin_of(turn)
            if margin is not None and (best is None or margin > best[1]):
                best = (turn, margin)
    return best


def _symmetry_step(spec: ObjectSpec) -> float:
    """A box's symmetry about z_o (rad): a quarter turn for a square section, else a half turn."""
    return math.pi / 2 if math.isclose(spec.size[0], spec.size[1], rel_tol=1e-6) else math.pi


def _is_symmetry(spec: ObjectSpec, turn: float) -> bool:
    """Whether `turn` is one of the object's symmetries (a cylinder's every turn is), not a turn
    within the grip's tolerance off one."""
    if spec.shape == "cylinder":
        return True
    step = _symmetry_step(spec)
    return abs(turn - step * round(turn / step)) < 1e-9


def candidates(spec: ObjectSpec, place: Place, hand: str, belief: Belief, *, table_z: float,
               grasp: str | None = None, lift_m: float = 0.12) -> list[GraspChoice]:
    """The reachable (hand, learned grasp) for the object at `place` on a table top at `table_z`
    (t, m), each at its best turn (`best_turn`), best margin first."""
    if hand not in HANDS:
        raise UsageError(f"hand must be one of {', '.join(HANDS)}, got {hand!r}")
    sides = SIDES if hand == "auto" else (hand,)
    tMo = aimed_tMo(spec, place, table_z)
    out = []
    for ref in spec.grasps:
        if ref.hand not in sides or (grasp is not None and ref.name != grasp):
            continue
        choice = best_turn(_ik(belief, ref.hand), belief.wMh[ref.hand], spec, tMo, load_grasp(spec, ref.hand, ref.name),
                           lift_m=lift_m)
        if choice is not None:
            out.append(choice)
    return sorted(out, key=lambda c: -c.margin_rad)


def choose_grasp(spec: ObjectSpec, place: Place, hand: str, belief: Belief, *, table_z: float,
                 grasp: str | None = None, lift_m: float = 0.12) -> GraspChoice:
    """The hand and learned grasp of the largest margin for the object at `place` (`candidates`);
    `Unreachable` in one line when there is none, UsageError when the object has no grasp for the hand."""
    from app.objects.learned import grasp_ref

    sides = SIDES if hand == "auto" else (hand,)
    if hand in SIDES or grasp is not None:
        for side in sides:  # the object has such a grasp at all (else: say so, naming those it has)
            try:
                grasp_ref(spec, side, grasp)
                break
            except UsageError:
                if side == sides[-1]:
                    raise
    found = candidates(spec, place, hand, belief, table_z=table_z, grasp=grasp, lift_m=lift_m)
    if not found:
        which = "either hand" if hand == "auto" else f"the {hand} hand"
        listed = ", ".join(sorted({g.name for g in spec.grasps if g.hand in sides})) or "none"
        raise Unreachable(
            f"the {spec.name} at ({place.xy[0]:.2f}, {place.xy[1]:.2f}) m, turned {math.degrees(place.yaw):.0f}°, is out "
            f"of {which}'s reach on the believed model (grasps {listed}: none within "
            f"{1000 * REACH_TOLERANCE_M:.0f} mm / {REACH_TOLERANCE_DEG:.0f}° with the joints {LIMIT_MARGIN} rad inside "
            f"their limits)")
    return found[0]


# --- the map of the table -----------------------------------------------------------------------------
@dataclass(frozen=True, slots=True, kw_only=True)
class ReachMap:
    """Where one hand reaches an object on the table, on the believed model (`reach_map`)."""

    object: str
    """The object's name."""
    hand: Side
    """The hand."""
    table_z: float
    """Height of the table top in t (m)."""
    xs: np.ndarray
    """Cell centres along x_t (nx,) (m)."""
    ys: np.ndarray
    """… along y_t (ny,) (m)."""
    yaws: np.ndarray
    """The object's turns about z (n_yaw,) (rad)."""
    margin_rad: np.ndarray
    """(n_yaw, nx, ny): the best candidate's margin (rad), NaN where no learned grasp reaches."""

    @property
    def reachable(self) -> np.ndarray:
        """(n_yaw, nx, ny) bool: some learned grasp reaches the cell at that yaw."""
        return np.isfinite(self.margin_rad)

    @property
    def at_every_yaw(self) -> np.ndarray:
        """(nx, ny) bool: the cells reached at every yaw."""
        return self.reachable.all(axis=0)

    def cell_area_m2(self) -> float:
        """One cell's area (m²)."""
        return float(np.diff(self.xs[:2])[0] * np.diff(self.ys[:2])[0]) if len(self.xs) > 1 and len(self.ys) > 1 else 0.0

    def largest_rectangle(self) -> tuple[float, float]:
        """(depth along x, width along y) (m) of the largest rectangle of whole cells all reached at
        every yaw (the largest by area)."""
        every = self.at_every_yaw
        best, dims = 0, (0, 0)
        nx, ny = every.shape
        for x0 in range(nx):
            row = np.ones(ny, dtype=bool)
            for x1 in range(x0, nx):
                row &= every[x1]
                run = 0
                for ok in row:  # the longest run of cells along y reached in rows x0 … x1
                    run = run + 1 if ok else 0
                    if run * (x1 - x0 + 1) > best:
                        best, dims = run * (x1 - x0 + 1), (x1 - x0 + 1, run)
        dx = float(self.xs[1] - self.xs[0]) if len(self.xs) > 1 else 0.0
        dy = float(self.ys[1] - self.ys[0]) if len(self.ys) > 1 else 0.0
        return dims[0] * dx, dims[1] * dy

    def facts(self) -> dict:
        """The map's numbers: cells reached at every yaw (and their area, cm²; their x and y span,
        m; the largest rectangle of them, cm), at some yaw, and at each yaw."""
        every = self.at_every_yaw
        some = self.reachable.any(axis=0)
        ix, iy = np.nonzero(every)
        depth, width = self.largest_rectangle()
        return {"object": self.object, "hand": self.hand, "table_z": self.table_z,
                "cells": int(every.size), "cells_every_yaw": int(every.sum()), "cells_some_yaw": int(some.sum()),
                "area_every_yaw_cm2": round(1e4 * self.cell_area_m2() * int(every.sum()), 1),
                "x_span_every_yaw_m": None if not len(ix) else [float(self.xs[ix.min()]), float(self.xs[ix.max()])],
                "y_span_every_yaw_m": None if not len(iy) else [float(self.ys[iy.min()]), float(self.ys[iy.max()])],
                "rectangle_every_yaw_cm": [round(100 * depth, 1), round(100 * width, 1)],
                "cells_per_yaw": [int(n) for n in self.reachable.sum(axis=(1, 2))]}


def reach_map(spec: ObjectSpec, hand: Side, belief: Belief, *, xs, ys, yaws, table_z: float,
              lift_m: float = 0.12) -> ReachMap:
    """The margin of the best of the hand's learned grasps and turns over a grid of places (module
    docstring; every cell's candidates as `candidates` finds them, a turn off square only where no
    square one has `SQUARE_MARGIN`). A candidate depends on the object's yaw plus its turn only (a
    cylinder's on its turn only): each such sum is solved once."""
    xs, ys, yaws = (np.asarray(v, dtype=float) for v in (xs, ys, yaws))
    refs = [g for g in spec.grasps if g.hand == hand]
    ik = _ik(belief, hand)
    out = np.full((len(yaws), len(xs), len(ys)), np.nan)
    for ref in refs:
        learned = load_grasp(spec, ref.hand, ref.name)
        for ix, x in enumerate(xs):
            for iy, y in enumerate(ys):
                solved: dict[float, float | None] = {}
                for iw, yaw in enumerate(yaws):
                    tMo = aimed_tMo(spec, Place((float(x), float(y)), float(yaw)), table_z)
                    heading = 0.0 if spec.shape == "cylinder" else float(yaw)

                    def margin_of(turn: float) -> float | None:
                        key = round((heading + turn) % (2 * math.pi), 6)
                        if key not in solved:
                            solved[key] = candidate_margin(ik, belief.wMh[hand], tMo, turned(learned, turn).oMh,
                                                           lift_m=lift_m)
                        return solved[key]

                    found = _best_turn(spec, margin_of)  # as `best_turn` chooses
                    if found is not None and not found[1] <= out[iw, ix, iy]:
                        out[iw, ix, iy] = found[1]
    return ReachMap(object=spec.name, hand=hand, table_z=table_z, xs=xs, ys=ys, yaws=yaws, margin_rad=out)
