"""Romeo's kinematic model: a frozen pinocchio model of the arms, neck, head and eyes.

Built from the derived URDF (`app.robot.description`) with every joint but the 22 of
`romeo.ACTIVE_JOINTS` locked at 0 by `pin.buildReducedModel` (legs, TrunkYaw, fingers). The
model is re-rooted so that pinocchio's world frame *is* the torso frame t: `data.oMf[i]` is
`tMf`, and a `pin.WORLD` Jacobian is expressed in t.

Model and data apart, pinocchio style: the `RomeoModel` is constant and shared, each thread makes
its own `pin.Data` with `create_data()`; every call that reads data takes `(data, q)` or reads
what `forward(data, q)` stored.

>>> import numpy as np
>>> from app.robot.romeo import LEFT_ARM
>>> model = RomeoModel.build()
>>> data = model.create_data()
>>> q = model.q_from_dict({"LElbowRoll": -0.5})
>>> model.forward(data, q)
>>> model.frame_jacobian(data, "l_wrist", LEFT_ARM).shape      # wJw, (v, ω)
(6, 7)
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from app.robot.description import ModelError, romeo_urdf_text
from app.robot.romeo import ACTIVE_JOINTS, TORSO_FRAME

__all__ = ["ModelError", "RomeoModel"]

_REFERENCES = (pin.LOCAL, pin.WORLD, pin.LOCAL_WORLD_ALIGNED)


@dataclass(frozen=True, slots=True, eq=False)
class RomeoModel:
    """Romeo's reduced kinematic model (22 revolute joints, each one q and one v entry).

    Build with `RomeoModel.build()` (the true robot) or `app.robot.bias.believed_model(bias)`
    (what the controller believes). `q` is always the full configuration of this model,
    shape `(nq,)` in `joint_names` order; build one from names with `q_from_dict`.
    """

    model: pin.Model
    """The pinocchio model; its world frame is the torso frame t. Do not modify."""
    joint_names: tuple[str, ...]
    """The joints in configuration order (`q[i]` is joint `joint_names[i]`)."""
    _q_index: dict[str, int] = field(repr=False)
    _frame_ids: dict[str, int] = field(repr=False)
    _columns: dict[tuple[str, ...], np.ndarray] = field(repr=False)

    # ------------------------------------------------------------------ building
    @classmethod
    def build(cls, urdf_text: str | None = None) -> RomeoModel:
        """The model from `urdf_text` (default: the nominal derived URDF), reduced and re-rooted at t."""
        full = pin.buildModelFromXML(urdf_text if urdf_text is not None else romeo_urdf_text())
        missing = [n for n in ACTIVE_JOINTS if not full.existJointName(n)]
        if missing:
            raise ModelError(f"the URDF lacks Romeo's joints {missing}")
        lock = [full.getJointId(n) for n in full.names[1:] if n not in ACTIVE_JOINTS]
        model = pin.buildReducedModel(full, lock, pin.neutral(full))
        _reroot_at_frame(model, TORSO_FRAME)
        names = tuple(model.names[1:])
        for j in range(1, model.njoints):
            if model.nqs[j] != 1 or model.nvs[j] != 1:  # pragma: no cover - URDF invariant
                raise ModelError(f"joint {model.names[j]!r} is not a 1-dof joint")
        q_index = {n: model.idx_qs[model.getJointId(n)] for n in names}
        frame_ids = {model.frames[i].name: i for i in range(model.nframes)}
        return cls(model=model, joint_names=names, _q_index=q_index, _frame_ids=frame_ids, _columns={})

    def create_data(self) -> pin.Data:
        """A fresh scratch `pin.Data` (one per thread)."""
        return self.model.createData()

    # ------------------------------------------------------------------ names and indices
    @property
    def nq(self) -> int:
        """Size of a configuration q (= nv: all joints are revolute)."""
        return self.model.nq

    @property
    def nv(self) -> int:
        """Size of a velocity q̇."""
        return self.model.nv

    def q_index(self, name: str) -> int:
        """Index of joint `name` in q; ValueError listing the joints if unknown."""
        try:
            return self._q_index[name]
        except KeyError:
            raise ModelError(f"unknown joint {name!r}; Romeo's model has {', '.join(self.joint_names)}") from None

    def v_index(self, name: str) -> int:
        """Index of joint `name` in q̇ (same as `q_index`: revolute joints only)."""
        return self.q_index(name)

    def indices(self, chain: Sequence[str]) -> np.ndarray:
        """Indices (len(chain),) in q (and q̇) of the chain's joints, in the chain's order; cached."""
        key = tuple(chain)
        cols = self._columns.get(key)
        if cols is None:
            if not key:
                raise ModelError("a chain needs at least one joint name")
            if len(set(key)) != len(key):
                raise ModelError(f"chain has repeated joints: {key}")
            cols = np.array([self.q_index(n) for n in key], dtype=np.intp)
            cols.setflags(write=False)
            self._columns[key] = cols
        return cols

    def frame_id(self, frame: str) -> int:
        """pinocchio index of frame `frame`; ValueError if unknown."""
        try:
            return self._frame_ids[frame]
        except KeyError:
            raise ModelError(f"unknown frame {frame!r}; e.g. 'l_wrist', 'r_wrist', "
                             f"'CameraLeftEye_optical_frame', 'torso' ({len(self._frame_ids)} frames)") from None

    # ------------------------------------------------------------------ configurations
    def neutral(self) -> np.ndarray:
        """All joints at 0 (nq,)."""
        return np.zeros(self.nq)

    def q_from_dict(self, mapping: Mapping[str, float], base: np.ndarray | None = None) -> np.ndarray:
        """A configuration (nq,) with the named joints set (rad), the others from `base` (default 0)."""
        q = self.neutral() if base is None else self.check_q(base).copy()
        for name, value in mapping.items():
            value = float(value)
            if not np.isfinite(value):
                raise ModelError(f"joint {name!r} must have a finite angle, got {value!r}")
            q[self.q_index(name)] = value
        return q

    def q_to_dict(self, q: np.ndarray) -> dict[str, float]:
        """{joint name: angle (rad)} of a configuration q (nq,)."""
        q = self.check_q(q)
        return {n: float(q[i]) for n, i in self._q_index.items()}

    def check_q(self, q: np.ndarray, what: str = "q") -> np.ndarray:
        """`q` as a float array if it has shape (nq,) and is finite; otherwise a ValueError."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.nq,):
            raise ModelError(f"{what} must have shape ({self.nq},) (joints {self.joint_names[0]}…), got {q.shape}")
        if not np.isfinite(q).all():
            bad = [self.joint_names[i] for i in np.flatnonzero(~np.isfinite(q))]
            raise ModelError(f"{what} must be finite; non-finite at {bad}")
        return q

    # ------------------------------------------------------------------ limits
    def q_min(self, chain: Sequence[str] | None = None) -> np.ndarray:
        """Lower joint limits (rad) of `chain` (default: all joints, q order)."""
        return self._select(self.model.lowerPositionLimit, chain)

    def q_max(self, chain: Sequence[str] | None = None) -> np.ndarray:
        """Upper joint limits (rad) of `chain` (default: all joints, q order)."""
        return self._select(self.model.upperPositionLimit, chain)

    def v_max(self, chain: Sequence[str] | None = None) -> np.ndarray:
        """Joint speed limits (rad/s, > 0) of `chain` (default: all joints, q̇ order)."""
        return self._select(self.model.velocityLimit, chain)

    def limits(self) -> dict[str, tuple[float, float, float]]:
        """{joint name: (q_min rad, q_max rad, v_max rad/s)}."""
        lo, hi, vm = self.q_min(), self.q_max(), self.v_max()
        return {n: (float(lo[i]), float(hi[i]), float(vm[i])) for n, i in self._q_index.items()}

    def _select(self, values: np.ndarray, chain: Sequence[str] | None) -> np.ndarray:
        values = np.array(values, dtype=float)
        return values if chain is None else values[self.indices(chain)]

    def random_q(self, rng: np.random.Generator, margin: float = 0.0) -> np.ndarray:
        """A configuration drawn uniformly within the limits shrunk by `margin` (rad) at each end."""
        lo, hi = self.q_min() + margin, self.q_max() - margin
        if np.any(lo > hi):
            raise ModelError(f"margin {margin} rad is larger than half a joint's range")
        return rng.uniform(lo, hi)

    # ------------------------------------------------------------------ kinematics
    def forward(self, data: pin.Data, q: np.ndarray) -> None:
        """Kinematics at q (nq,) into `data`: joint placements, frame placements, joint Jacobians.

        One `pin.computeJointJacobians` (which includes forward kinematics) and one
        `pin.updateFramePlacements`; after it, `tMf` and `frame_jacobian` only read `data`.
        """
        q = self.check_q(q)
        pin.computeJointJacobians(self.model, data, q)
        pin.updateFramePlacements(self.model, data)

    def tMf(self, data: pin.Data, frame: str) -> pin.SE3:
        """Pose of `frame` in the torso frame t, as of the last `forward(data, q)` (a copy)."""
        return pin.SE3(data.oMf[self.frame_id(frame)])

    def frame_jacobian(self, data: pin.Data, frame: str, chain: Sequence[str],
                       reference: pin.ReferenceFrame = pin.LOCAL) -> np.ndarray:
        """Jacobian (6, len(chain)) of `frame`, columns in `chain` order, as of the last `forward`.

        Rows are the twist (v, ω): linear velocity of the frame's origin, then angular velocity.
        reference = pin.LOCAL gives it in the frame itself (`wJw` for a wrist, `cJc` for a camera);
        pin.WORLD in the torso frame t, as the spatial velocity at t's origin (`tJ`);
        pin.LOCAL_WORLD_ALIGNED the frame origin's velocity in t's axes.
        """
        if reference not in _REFERENCES:
            raise ModelError(f"reference must be pin.LOCAL, pin.WORLD or pin.LOCAL_WORLD_ALIGNED, got {reference!r}")
        J = pin.getFrameJacobian(self.model, data, self.frame_id(frame), reference)
        return J[:, self.indices(chain)]

    def frame_jacobians(self, data: pin.Data, frames: Iterable[tuple[str, Sequence[str]]],
                        reference: pin.ReferenceFrame = pin.LOCAL) -> list[np.ndarray]:
        """`frame_jacobian` for several (frame, chain) pairs, as of the last `forward`."""
        return [self.frame_jacobian(data, f, c, reference) for f, c in frames]


def _reroot_at_frame(model: pin.Model, frame_name: str) -> None:
    """Move the world frame of `model` onto frame `frame_name`, which must be fixed to the universe.

    Afterwards data.oMf / data.oMi are poses in that frame: the placements of the universe's child
    joints and of the frames attached to the universe are left-multiplied by fMo = oMf⁻¹.
    """
    fid = model.getFrameId(frame_name)
    if fid >= model.nframes or model.frames[fid].parentJoint != 0:  # pragma: no cover - URDF invariant
        raise ModelError(f"frame {frame_name!r} is not fixed to the universe of the reduced model")
    fMo = model.frames[fid].placement.inverse()
    for j in range(1, model.njoints):
        if model.parents[j] == 0:
            model.jointPlacements[j] = fMo * model.jointPlacements[j]
    for i in range(model.nframes):
        frame = model.frames[i]
        if frame.parentJoint == 0 and i != 0:
            frame.placement = fMo * frame.placement
            model.frames[i] = frame
