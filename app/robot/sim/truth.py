"""Ground truth of the simulation, for tests and evaluation only: never given to the controller.

`SimRobot.truth()` returns a `SimTruth` bound to the simulation; it reads the true state (true
joint positions, true camera and target poses, object poses, grasp forces). The `Robot`
interface has no method that returns any of it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from app.robot.romeo import SIDES, WRIST_FRAME, Side
from app.robot.sim import scene
from app.robot.sim.grasp import link_pose

if TYPE_CHECKING:
    from app.robot.sim.backend import SimRobot


class SimTruth:
    """True poses (all in the torso frame t) and forces of a running `SimRobot`."""

    __slots__ = ("_sim",)

    def __init__(self, sim: SimRobot) -> None:
        self._sim = sim

    def q(self) -> dict[str, float]:
        """True joint positions (rad) of the 22 active joints, by name (no encoder noise)."""
        return self._sim._true_q()

    def tMo(self, name: str = "tray") -> pin.SE3:
        """True pose of an object: "tray" (the picture frame o), "box" or "can" (centre, z up)."""
        ph = self._sim.physics
        if name not in ("tray", "box", "can"):
            raise KeyError(f"unknown object {name!r}; known: 'tray', 'box', 'can'")
        return link_pose(ph.client, ph.bodies[name], -1)

    def tMc(self, camera: str = "left_eye") -> pin.SE3:
        """True pose of a camera's optical frame c."""
        return self._sim._true_tMc(camera)

    def tMw(self, side: Side) -> pin.SE3:
        """True pose of a wrist frame w (the WristPitch link), from the physics engine."""
        ph = self._sim.physics
        return link_pose(ph.client, ph.robot, ph.link_index[WRIST_FRAME[side]])

    def tMh(self, side: Side) -> pin.SE3:
        """True pose of a hand target h."""
        return self.tMw(side) * scene.HAND_TARGET_wMh[side]

    def cMo(self, camera: str = "left_eye", name: str = "tray") -> pin.SE3:
        """True pose of an object in a camera: what perfect vision would measure."""
        return self.tMc(camera).inverse() * self.tMo(name)

    def cMh(self, side: Side, camera: str = "left_eye") -> pin.SE3:
        """True pose of a hand target in a camera."""
        return self.tMc(camera).inverse() * self.tMh(side)

    def held(self) -> dict[Side, str | None]:
        """What each hand holds ("tray", "box", "can") or None."""
        return {s: (g.body if g is not None else None) for s, g in self._sim.grasps.held.items()}

    def grasp_force(self, side: Side) -> np.ndarray:
        """Latest constraint force (3,) of the hand's grasp (N); zeros if it holds nothing."""
        g = self._sim.grasps.held[side]
        return np.zeros(3) if g is None else g.force.copy()

    def internal_force(self) -> float:
        """Latest internal force of the tray held in both hands (N): ‖f_left − f_right‖/2."""
        return self._sim.grasps.internal_force

    def max_internal_force(self) -> float:
        """Largest internal force since the simulation started or `reset_max_internal_force` (N)."""
        return self._sim.grasps.max_internal_force

    def reset_max_internal_force(self) -> None:
        """Restart the maximum of the internal force."""
        self._sim.grasps.reset_max()

    def broken_grasps(self) -> list[tuple[Side, str]]:
        """Grasps broken by slip so far: (side, object)."""
        return list(self._sim.grasps.broken)

    def sides(self) -> tuple[Side, ...]:
        return SIDES
