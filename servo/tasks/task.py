"""A task (e, J) and the redundant solver shared by every task: primary law + secondary tasks.

    q̇1 = -λ(‖J⁺e‖∞)·J⁺e - J⁺·∂e/∂t [+ continuity]          (`servo.law`)
    P  = large_projection_operator(J, e, e0, e1)            (`servo.redundancy`)
    q̇2 = joint_limit_avoidance(q, q̇1, P, limits) + P·q̇_extra
    q̇  = q̇1 + q̇2

J⁺ is computed once per iteration and shared by the law and P.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from servo.errors import ServoError
from servo.gain import Gain
from servo.geometry import check_array
from servo.law import ContinuityTerm, _control_law, _pinv, check_task
from servo.redundancy import (
    JointLimits,
    _active_joints,
    _avoidance_from_columns,
    _joint_limit_avoidance,
    _large_projection_operator,
    _projector_columns,
)


class Task(NamedTuple):
    """A task's error e (k,) and Jacobian J (k, n): ė = J q̇ (+ ∂e/∂t)."""

    e: npt.NDArray[np.float64]
    """Task error (k,)."""
    J: npt.NDArray[np.float64]
    """Task Jacobian (k, n), joint velocities to error rate."""


class Command(NamedTuple):
    """One iteration's joint velocities and what made them."""

    q_dot: npt.NDArray[np.float64]
    """Joint velocities to send, q̇1 + q̇2 (n,) (rad/s)."""
    q_dot_primary: npt.NDArray[np.float64]
    """q̇1 (n,): the primary task's law."""
    q_dot_secondary: npt.NDArray[np.float64]
    """q̇2 (n,): the projected secondary tasks (zeros when there are none)."""
    e: npt.NDArray[np.float64]
    """The task error (k,) of this iteration."""
    lam: float
    """The gain λ used (1/s)."""


def task_velocity(
    task: Task,
    gain: Gain,
    *,
    q: npt.ArrayLike | None = None,
    limits: JointLimits | None = None,
    q_dot_extra: npt.ArrayLike | None = None,
    de_dt: npt.ArrayLike | None = None,
    continuity: ContinuityTerm | None = None,
    t: float | None = None,
    e0: float = 0.1,
    e1: float = 0.7,
) -> Command:
    """Joint velocities of `task` with its secondary tasks projected by the large projection operator.

    task: Task(e (k,), J (k, n)); gain: λ(x); q (n,) with limits: add the joint-limit avoidance;
    q_dot_extra (n,): any other desired joint motion, projected (P·q̇_extra); de_dt (k,):
    feed-forward ∂e/∂t; continuity with t (s): smooth start; e0 < e1: LPO band (units of e).
    """
    e, J = task
    J, e, de_dt = check_task(J, e, de_dt)
    if q_dot_extra is not None:
        q_dot_extra = check_array(q_dot_extra, (J.shape[1],), "q_dot_extra")
    q = check_options(J.shape[1], q, limits, continuity, t, e0, e1)
    return _task_velocity(J, e, gain, q, limits, q_dot_extra, de_dt, continuity, t, e0, e1)


def check_options(
    n: int,
    q: npt.ArrayLike | None,
    limits: JointLimits | None,
    continuity: ContinuityTerm | None,
    t: float | None,
    e0: float,
    e1: float,
    side: str = "",
) -> npt.NDArray[np.float64] | None:
    """Validate the solver's options for a chain of n joints; returns q as a float array (or None)."""
    if limits is not None:
        if q is None:
            raise ServoError(f"joint-limit avoidance{side} needs the joint positions q")
        q = np.asarray(q, dtype=float)
        if q.shape != (n,):
            raise ServoError(f"q{side} must have shape ({n},) like the task Jacobian's columns, got {q.shape}")
        if not math.isfinite(sum(q.tolist())):
            raise ServoError(f"q{side} must be finite, got {q!r}")
        if not isinstance(limits, JointLimits):
            raise ServoError(f"limits{side} must be a servo.JointLimits, got {type(limits).__name__}")
        if limits.n != n:
            raise ServoError(f"limits{side} are for {limits.n} joints, the task Jacobian has {n} columns")
    elif q is not None:
        q = np.asarray(q, dtype=float)
    if continuity is not None and (t is None or not math.isfinite(t)):
        raise ServoError(f"the continuity term needs a finite time t (s), got {t!r}")
    if not (0.0 <= e0 < e1 and math.isfinite(e1)):
        raise ServoError(f"need 0 ≤ e0 < e1 (the projection operator's band), got e0={e0!r}, e1={e1!r}")
    return q  # type: ignore[return-value]


def check_jacobian_product(J: npt.NDArray[np.float64], **factors: npt.NDArray[np.float64]) -> None:
    """Raise `ServoError` naming the non-finite factor if the product J is not finite.

    One finiteness test of the product covers its factors (a NaN or ∞ in a factor reaches J).
    """
    if not np.isfinite(J).all():
        for name, value in factors.items():
            if not np.isfinite(value).all():
                raise ServoError(f"{name} must be finite, got {value!r}")
        raise ServoError("the task Jacobian overflowed (not finite)")


def _task_velocity(
    J: npt.NDArray[np.float64],
    e: npt.NDArray[np.float64],
    gain: Gain,
    q: npt.NDArray[np.float64] | None,
    limits: JointLimits | None,
    q_dot_extra: npt.NDArray[np.float64] | None,
    de_dt: npt.NDArray[np.float64] | None,
    continuity: ContinuityTerm | None,
    t: float | None,
    e0: float,
    e1: float,
) -> Command:
    J_pinv = _pinv(J)
    q_dot_1, lam = _control_law(J, J_pinv, e, gain, de_dt, continuity, t)
    if limits is None and q_dot_extra is None:
        return Command(q_dot_1, q_dot_1, np.zeros_like(q_dot_1), e, lam)
    if q_dot_extra is not None:  # the full P is needed
        P = _large_projection_operator(J, e, e0, e1, J_pinv)
        q_dot_2 = P @ q_dot_extra
        if limits is not None:
            q_dot_2 += _joint_limit_avoidance(q, q_dot_1, P, limits)  # type: ignore[arg-type]
        return Command(q_dot_1 + q_dot_2, q_dot_1, q_dot_2, e, lam)
    active = _active_joints(q, limits)  # type: ignore[arg-type]
    if not active:  # no joint near its limits: no secondary task, P is not needed
        return Command(q_dot_1, q_dot_1, np.zeros_like(q_dot_1), e, lam)
    P_cols = _projector_columns(J, J_pinv, e, e0, e1, [a[0] for a in active])
    q_dot_2 = _avoidance_from_columns(active, q_dot_1, P_cols, limits.lambda_tune)  # type: ignore[union-attr]
    return Command(q_dot_1 + q_dot_2, q_dot_1, q_dot_2, e, lam)
