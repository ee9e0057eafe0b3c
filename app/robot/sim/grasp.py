"""Physical grasps: fixed constraints made when a hand closes at the right place, and their slip.

Closing a hand looks for something to hold near its palm point g (`scene.GRASP_POINT_w`): the
tray's handle on that side (g within `REACH` of the handle's axis middle) or the box or the can
(g within `REACH` of the object's surface). If one is found, a PyBullet fixed constraint joins
the wrist link to the object at their current relative pose; opening the hand removes it, and
the object falls under gravity. Nothing is held by a hand closed elsewhere.

Holding the tray in both hands closes a kinematic chain. Each physics step reads each grasp's
constraint wrench (`p.getConstraintState`: force (N) and torque (N·m)). The internal force of
the chain is f_int = ‖f_left − f_right‖ / 2 (world frame): the part of the two hands' forces
that squeezes or stretches the tray instead of carrying it. Slip: a grasp whose force exceeds
`SLIP_FORCE` (25 N, about what Romeo's fingers can hold on a bar) or whose torque exceeds
`SLIP_TORQUE` (2.5 N·m) for `SLIP_STEPS` consecutive steps breaks, and the hand lets go.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
import pybullet as p

from app.robot.romeo import SIDES, WRIST_FRAME, Side
from app.robot.sim import scene

REACH = 0.03
"""How close the palm point must be to a handle or an object's surface to grasp it (m)."""
SLIP_FORCE = 25.0
"""Constraint force above which a grasp slips (N)."""
SLIP_TORQUE = 2.5
"""Constraint torque above which a grasp slips (N·m)."""
SLIP_STEPS = 5
"""Consecutive physics steps above a limit before the grasp breaks."""
MAX_CONSTRAINT_FORCE = 4 * SLIP_FORCE
"""PyBullet's force cap on each grasp constraint (N), above the slip limit so that it is measured."""


@dataclass(slots=True)
class Grasp:
    """One hand's hold on an object."""

    body: str
    """What is held: "tray", "box" or "can"."""
    constraint: int
    """PyBullet constraint id."""
    force: np.ndarray = field(default_factory=lambda: np.zeros(3))
    """Latest constraint force (N), world frame."""
    torque: np.ndarray = field(default_factory=lambda: np.zeros(3))
    """Latest constraint torque (N·m)."""
    over: int = 0
    """Consecutive steps above a slip limit."""


def _com_pose(client: int, body: int, link: int) -> pin.SE3:
    """World pose of a link's (or base's, link −1) centre-of-mass frame: PyBullet's constraint frames."""
    if link < 0:
        pos, quat = p.getBasePositionAndOrientation(body, physicsClientId=client)
    else:
        state = p.getLinkState(body, link, computeForwardKinematics=True, physicsClientId=client)
        pos, quat = state[0], state[1]
    return scene.pybullet_to_se3(pos, quat)


def link_pose(client: int, body: int, link: int) -> pin.SE3:
    """World pose (= tM) of a link's URDF frame (or a base's frame for link −1)."""
    if link < 0:
        pos, quat = p.getBasePositionAndOrientation(body, physicsClientId=client)
    else:
        state = p.getLinkState(body, link, computeForwardKinematics=True, physicsClientId=client)
        pos, quat = state[4], state[5]
    return scene.pybullet_to_se3(pos, quat)


class Grasps:
    """The grasps of both hands in a physics scene: create on close, remove on open, slip each step."""

    def __init__(self, physics: scene.PhysicsScene) -> None:
        self.physics = physics
        self.held: dict[Side, Grasp | None] = {s: None for s in SIDES}
        self.max_internal_force = 0.0
        """Largest internal force of the tray chain since the last `reset_max` (N)."""
        self.internal_force = 0.0
        """Latest internal force of the tray chain (N); 0 unless both hands hold the tray."""
        self.broken: list[tuple[Side, str]] = []
        """Grasps broken by slip since start: (side, body)."""
        c, robot = physics.client, physics.robot
        for side in SIDES:  # the palms may overlap the handles: no wrist–tray contacts
            p.setCollisionFilterPair(robot, physics.bodies["tray"], physics.link_index[WRIST_FRAME[side]], -1, 0,
                                     physicsClientId=c)

    def palm(self, side: Side) -> pin.SE3:
        """tMg: the palm's grip frame (w's axes, origin `GRASP_POINT_w`)."""
        ph = self.physics
        return link_pose(ph.client, ph.robot, ph.link_index[WRIST_FRAME[side]]) * pin.SE3(np.eye(3), scene.GRASP_POINT_w)

    def _candidate(self, side: Side) -> str | None:
        ph = self.physics
        g = self.palm(side).translation
        tMo = link_pose(ph.client, ph.bodies["tray"], -1)
        if np.linalg.norm(tMo.act(scene.tray_oMhandle(side).translation) - g) < REACH + scene.HANDLE_RADIUS:
            return "tray"
        for name in ("box", "can"):
            body = ph.bodies[name]
            closest = p.getClosestPoints(ph.robot, body, REACH, ph.link_index[WRIST_FRAME[side]], -1,
                                         physicsClientId=ph.client)
            oMt = link_pose(ph.client, body, -1).inverse()
            g_o = oMt.act(g)
            if name == "box":
                inside = np.all(np.abs(g_o) <= np.array(scene.BOX_SIZE) / 2 + REACH)
            else:
                inside = np.hypot(g_o[0], g_o[1]) <= scene.CAN_RADIUS + REACH and abs(g_o[2]) <= scene.CAN_HEIGHT / 2
            if inside and (closest or np.linalg.norm(g_o) < 0.08):
                return name
        return None

    def close(self, side: Side) -> str | None:
        """Close the hand: grasp what is at its palm, if anything. Returns the body's name or None."""
        if self.held[side] is not None:
            return self.held[side].body
        name = self._candidate(side)
        if name is None:
            return None
        ph = self.physics
        link = ph.link_index[WRIST_FRAME[side]]
        body = ph.bodies[name]
        tMg = self.palm(side)
        comW = _com_pose(ph.client, ph.robot, link)
        comB = _com_pose(ph.client, body, -1)
        parent_pos, parent_quat = scene.se3_to_pybullet(comW.inverse() * tMg)
        child_pos, child_quat = scene.se3_to_pybullet(comB.inverse() * tMg)
        cid = p.createConstraint(ph.robot, link, body, -1, p.JOINT_FIXED, [0, 0, 0], parent_pos, child_pos,
                                 parent_quat, child_quat, physicsClientId=ph.client)
        p.changeConstraint(cid, maxForce=MAX_CONSTRAINT_FORCE, erp=0.8, physicsClientId=ph.client)
        p.setCollisionFilterPair(ph.robot, body, link, -1, 0, physicsClientId=ph.client)
        self.held[side] = Grasp(body=name, constraint=cid)
        return name

    def open(self, side: Side) -> None:
        """Open the hand: release what it holds (it then falls)."""
        grasp = self.held[side]
        if grasp is None:
            return
        ph = self.physics
        p.removeConstraint(grasp.constraint, physicsClientId=ph.client)
        if grasp.body != "tray":
            p.setCollisionFilterPair(ph.robot, ph.bodies[grasp.body], ph.link_index[WRIST_FRAME[side]], -1, 1,
                                     physicsClientId=ph.client)
        self.held[side] = None

    def after_step(self) -> None:
        """Read each grasp's wrench, update the internal force, break grasps that slip."""
        c = self.physics.client
        for side in SIDES:
            grasp = self.held[side]
            if grasp is None:
                continue
            w = p.getConstraintState(grasp.constraint, physicsClientId=c)
            grasp.force = np.array(w[:3])
            grasp.torque = np.array(w[3:6]) if len(w) >= 6 else np.zeros(3)
            if math.hypot(*w[:3]) > SLIP_FORCE or (len(w) >= 6 and math.hypot(*w[3:6]) > SLIP_TORQUE):
                grasp.over += 1
            else:
                grasp.over = 0
            if grasp.over >= SLIP_STEPS:
                self.broken.append((side, grasp.body))
                self.open(side)
        left, right = self.held["left"], self.held["right"]
        if left is not None and right is not None and left.body == right.body == "tray":
            self.internal_force = 0.5 * math.hypot(*(left.force - right.force))
        else:
            self.internal_force = 0.0
        if self.internal_force > self.max_internal_force:
            self.max_internal_force = self.internal_force

    def reset_max(self) -> None:
        """Restart the maximum internal force from the latest value."""
        self.max_internal_force = self.internal_force
