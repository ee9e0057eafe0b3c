"""PBVS of a hand (or any frame carried by an arm), eq. (9) of [Claudio16].

The hand target h is fixed on the wrist w (constant wMh, so hVw = twist_transform(hMw)); the
feature is the pose hdMh of the current hand frame seen from the desired one:

    e, L = pose_error(hdMh)                                 eq. (7)-(8)
    J = L · hVw · wJw                                       eq. (9), (6, n)

with wJw the wrist Jacobian in the wrist frame (pinocchio `LOCAL`). `arm_velocity` closes the loop
with the law and the secondary tasks (`servo.tasks.task.task_velocity`).
"""

from __future__ import annotations

import numpy as np

from servo.features.pbvs import pose_error
from servo.gain import Gain
from servo.geometry import as_homogeneous, check_array
from servo.law import ContinuityTerm
from servo.redundancy import JointLimits
from servo.tasks.task import Command, Task, _task_velocity, task_velocity


def pbvs_task(hdMh: object, hVw: object, wJw: object, *, check: bool = True) -> Task:
    """Task(e (6,), J = L·hVw·wJw (6, n)) of the PBVS of frame h, eq. (9) of [Claudio16].

    hdMh: current h seen from the desired h* (4×4 or `pin.SE3`); hVw: twist transformation (6, 6)
    from the wrist to h (`twist_transform(hMw)`); wJw: wrist Jacobian (6, n) in the wrist frame.
    With `check=False` the arguments must already be valid float arrays (fast path).
    """
    if check:
        hdMh = as_homogeneous(hdMh, "hdMh")
        hVw = check_array(hVw, (6, 6), "hVw")
        wJw = check_array(wJw, (6, None), "wJw")
    e, L = pose_error(hdMh, check=False)
    return Task(e, L @ (hVw @ wJw))


def arm_velocity(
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
    """Joint velocities (`Command`) of one arm's PBVS, with the large projection operator and
    joint-limit avoidance when `q` and `limits` are given. Arguments as in `pbvs_task` and
    `servo.tasks.task.task_velocity`; `check=False` skips all validation (fast path).
    """
    task = pbvs_task(hdMh, hVw, wJw, check=check)
    if check:
        return task_velocity(task, gain, q=q, limits=limits, continuity=continuity, t=t, e0=e0, e1=e1)
    return _task_velocity(task.J, task.e, gain, q, limits, None, None, continuity, t, e0, e1)


def straight_line_twist(hdMh: object) -> np.ndarray:
    """The twist (v, ω) of h in h (6,) that PBVS asks for at unit gain: v_h = -L⁺e, eq. (10).

    With this (t, θu) feature, v = -hdRhᵀ·hdth: h's origin moves along the straight line to h*'s.
    """
    e, L = pose_error(hdMh)
    return -np.linalg.solve(L, e)
