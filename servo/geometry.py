"""Rigid transforms: validation at the library's edge, and conversions built on pinocchio.

A pose `aMb` (the pose of frame b in frame a) is accepted as a 4×4 homogeneous matrix or a
`pinocchio.SE3`; the twist transformation `aVb` (6×6) maps a twist of b expressed in b to the
same motion expressed in a, with twists ordered (v, ω):

    aVb = [[aRb, [atb]× aRb],
           [0,   aRb      ]]

which is pinocchio's `SE3.action`. Public functions of `servo` validate with these helpers once,
at their entry; the hot inner helpers of the tasks skip the checks.

>>> import numpy as np
>>> aMb = np.eye(4); aMb[:3, 3] = [0.1, 0.0, 0.0]
>>> twist_transform(aMb) @ [0, 0, 0, 0, 0, 1.0]   # b spins about its z, 0.1 m along a's x
array([ 0. , -0.1,  0. ,  0. ,  0. ,  1. ])
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from servo.errors import ServoError

#: Largest accepted ‖RᵀR - I‖∞ and |last row - (0, 0, 0, 1)| of a rigid transform.
RIGID_TOLERANCE = 1e-6


def check_array(x: object, shape: tuple[int | None, ...], name: str) -> np.ndarray:
    """`x` as a float array of `shape` (None: any size on that axis), finite; else `ServoError`.

    >>> check_array([1, 2, 3], (3,), "t")
    array([1., 2., 3.])
    """
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ServoError(f"{name} must be a numeric array of shape {_shape_str(shape)}, got {type(x).__name__}") from None
    if a.ndim != len(shape) or any(s is not None and s != n for s, n in zip(shape, a.shape)):
        raise ServoError(f"{name} must have shape {_shape_str(shape)}, got {a.shape}")
    if not np.isfinite(a).all():
        raise ServoError(f"{name} must be finite, got {a!r}")
    return a


def check_positive(x: float, name: str, *, allow_zero: bool = False) -> float:
    """`x` as a finite float > 0 (≥ 0 with `allow_zero`); else `ServoError`."""
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise ServoError(f"{name} must be a number, got {x!r}") from None
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        bound = "≥ 0" if allow_zero else "> 0"
        raise ServoError(f"{name} must be finite and {bound}, got {x!r}")
    return v


def _shape_str(shape: tuple[int | None, ...]) -> str:
    return "(" + ", ".join("n" if s is None else str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"


def check_rotation(R: object, name: str = "R") -> np.ndarray:
    """`R` as a 3×3 rotation matrix (orthonormal, det = +1 within `RIGID_TOLERANCE`); else `ServoError`."""
    R = check_array(R, (3, 3), name)
    if np.abs(R.T @ R - np.eye(3)).max() > RIGID_TOLERANCE:
        raise ServoError(f"{name} is not orthonormal (RᵀR ≠ I): {R.tolist()}")
    r = R.ravel().tolist()
    det = (
        r[0] * (r[4] * r[8] - r[5] * r[7])
        - r[1] * (r[3] * r[8] - r[5] * r[6])
        + r[2] * (r[3] * r[7] - r[4] * r[6])
    )
    if det < 0:
        raise ServoError(f"{name} is a reflection (det = {det:.3f}), not a rotation")
    return R


def as_homogeneous(aMb: object, name: str = "aMb") -> np.ndarray:
    """A rigid transform (4×4 array or `pin.SE3`) as a validated 4×4 float array; else `ServoError`.

    Accepted: finite, rotation block orthonormal with det = +1, last row (0, 0, 0, 1).
    """
    if isinstance(aMb, pin.SE3):
        M = aMb.homogeneous
        if not np.isfinite(M).all():
            raise ServoError(f"{name} must be finite, got {M.tolist()}")
    else:
        M = check_array(aMb, (4, 4), name)
        if np.abs(M[3] - (0.0, 0.0, 0.0, 1.0)).max() > RIGID_TOLERANCE:
            raise ServoError(f"{name} is not a rigid transform: last row must be (0, 0, 0, 1), got {M[3].tolist()}")
    check_rotation(M[:3, :3], f"{name}[:3, :3]")
    return M


def as_se3(aMb: object, name: str = "aMb") -> pin.SE3:
    """A rigid transform (4×4 array or `pin.SE3`) as a validated `pin.SE3`; else `ServoError`."""
    M = as_homogeneous(aMb, name)
    return pin.SE3(M[:3, :3].copy(), M[:3, 3].copy())


def twist_transform(aMb: object) -> np.ndarray:
    """aVb (6, 6): the twist transformation of the rigid transform aMb (pinocchio's `SE3.action`).

    v_a = aVb @ v_b, with v_b = (v, ω) the twist of a moving frame expressed in b and v_a the same
    motion expressed in a (at a's origin).
    """
    return as_se3(aMb, "aMb").action


def inverse(aMb: object) -> np.ndarray:
    """bMa (4, 4), the inverse of the rigid transform aMb: [[aRbᵀ, -aRbᵀ atb], [0, 1]]."""
    M = as_homogeneous(aMb, "aMb")
    out = np.eye(4)
    R_T = M[:3, :3].T
    out[:3, :3] = R_T
    out[:3, 3] = -R_T @ M[:3, 3]
    return out


def exp6(v: object) -> np.ndarray:
    """The 4×4 rigid transform exp([v]) of a twist v = (v, ω) (6,) integrated over 1 s (pinocchio `exp6`).

    Moving a frame a by a body twist v (expressed in a) for dt gives aMa' = exp6(v·dt).
    """
    return pin.exp6(check_array(v, (6,), "v")).homogeneous


def log6(aMb: object) -> np.ndarray:
    """The twist (v, ω) (6,) with exp6(twist) = aMb (pinocchio `log6`)."""
    return np.array(pin.log6(as_se3(aMb, "aMb")).vector)
