"""The 5-DOF task of an object with an axis of revolution, eq. (11)-(12) of [Claudio16].

Like `servo.tasks.pbvs`, with the cylinder feature: the hand (or grasped object) frame h has its
z axis along the revolution axis; the rotation about it is left free (rank-5 Jacobian, the 6th
row is zero and e[5] = 0), which the redundancy uses for the secondary tasks.

    e, L = cylinder_error(hdMh);  J = L · hVw · wJw   (6, n), rank ≤ 5
"""

from __future__ import annotations

from servo.features.cylinder import cylinder_error
from servo.gain import Gain
from servo.geometry import as_homogeneous, shaped_array
from servo.law import ContinuityTerm
from servo.redundancy import JointLimits
from servo.tasks.task import Command, Task, _task_velocity, check_jacobian_product, check_options


def cylinder_task(hdMh: object, hVw: object, wJw: object, *, check: bool = True) -> Task:
    """Task(e (6,), J = L·hVw·wJw (6, n), rank ≤ 5) of the cylinder feature of hdMh, eq. (11)-(12).

    Arguments as in `servo.tasks.pbvs.pbvs_task`.
    """
    if not check:
        e, L = cylinder_error(hdMh, check=False)
        return Task(e, L @ (hVw @ wJw))  # type: ignore[operator]
    M = as_homogeneous(hdMh, "hdMh")
    hVw = shaped_array(hVw, (6, 6), "hVw")
    wJw = shaped_array(wJw, (6, None), "wJw")
    e, L = cylinder_error(M, check=False)
    J = L @ (hVw @ wJw)
    check_jacobian_product(J, hVw=hVw, wJw=wJw)
    return Task(e, J)


def cylinder_velocity(
    hdMh: object,
    hVw: object,
    wJw: object,
    gain: Gain,
    *,
    q: object | None = None,
    limits: JointLimits | None = None,
    continuity: ContinuityTerm | None = None,
    t: float | None = None,
    e0: float = 0.1,
    e1: float = 0.7,
    check: bool = True,
) -> Command:
    """Joint velocities (`Command`) of the cylinder task, with LPO + joint-limit avoidance when
    `q` and `limits` are given (see `servo.tasks.pbvs.arm_velocity`)."""
    e, J = cylinder_task(hdMh, hVw, wJw, check=check)
    if check:
        q = check_options(J.shape[1], q, limits, continuity, t, e0, e1)
    return _task_velocity(J, e, gain, q, limits, None, None, continuity, t, e0, e1)  # type: ignore[arg-type]
