"""Pose from known 3-D model points and their pixels: PnP (OpenCV) + Levenberg–Marquardt refinement.

The model points X_o (N, 3) are in the target's frame o (metres); their pixels uv (N, 2) come
from a detector; the intrinsics K are the given (possibly biased) calibration, with no distortion.
The result cMo (pinocchio SE3) minimises the reprojection error
    Σ_i ‖ π(K, cMo · X_o,i) − uv_i ‖²,
starting from IPPE (planar points, any order: `cv2.SOLVEPNP_IPPE`; OpenCV's IPPE_SQUARE wants
its own corner order, y up, which is not our image-like frames') or SQPnP (non-planar), refined by
`cv2.solvePnPRefineLM`.
"""

from __future__ import annotations

from typing import Literal

import cv2
import numpy as np
import pinocchio as pin

from servo.camera import CameraIntrinsics
from servo.errors import ServoError

PnPMethod = Literal["ippe", "iterative", "sqpnp"]
_FLAGS = {
    "ippe": cv2.SOLVEPNP_IPPE,
    "iterative": cv2.SOLVEPNP_ITERATIVE,
    "sqpnp": cv2.SOLVEPNP_SQPNP,
}
_NO_DISTORTION = np.zeros(5)


def se3_from_rvec(rvec: np.ndarray, tvec: np.ndarray) -> pin.SE3:
    """cMo from OpenCV's Rodrigues vector (3,) and translation (3,)."""
    R, _ = cv2.Rodrigues(np.asarray(rvec, dtype=float).reshape(3, 1))
    return pin.SE3(R, np.asarray(tvec, dtype=float).reshape(3))


def rvec_from_se3(cMo: pin.SE3) -> tuple[np.ndarray, np.ndarray]:
    """OpenCV's (rvec (3, 1), tvec (3, 1)) of cMo."""
    rvec, _ = cv2.Rodrigues(np.ascontiguousarray(cMo.rotation))
    return rvec.reshape(3, 1), cMo.translation.reshape(3, 1).copy()


def project(cMo: pin.SE3, X_o: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
    """Pixels (N, 2) of model points X_o (N, 3) under cMo; points behind the camera give NaN."""
    X_c = np.asarray(X_o, dtype=float).reshape(-1, 3) @ cMo.rotation.T + cMo.translation
    Z = X_c[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = intrinsics.u0 + intrinsics.px * X_c[:, 0] / Z
        v = intrinsics.v0 + intrinsics.py * X_c[:, 1] / Z
    uv = np.stack([u, v], axis=1)
    uv[Z <= 1e-9] = np.nan
    return uv


def reprojection_errors(cMo: pin.SE3, X_o: np.ndarray, uv: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
    """Per-point reprojection error norms (N,) in pixels."""
    return np.linalg.norm(project(cMo, X_o, intrinsics) - np.asarray(uv, dtype=float).reshape(-1, 2), axis=1)


def reprojection_rms(cMo: pin.SE3, X_o: np.ndarray, uv: np.ndarray, intrinsics: CameraIntrinsics) -> float:
    """RMS reprojection error (pixels) of model points X_o (N, 3) against pixels uv (N, 2)."""
    e = reprojection_errors(cMo, X_o, uv, intrinsics)
    return float(np.sqrt(np.mean(e**2))) if len(e) else float("nan")


def solve_pnp(
    X_o: np.ndarray,
    uv: np.ndarray,
    intrinsics: CameraIntrinsics,
    *,
    method: PnPMethod = "ippe",
    guess: pin.SE3 | None = None,
    refine: bool = True,
) -> tuple[pin.SE3, float] | None:
    """cMo and its reprojection RMS (pixels) from model points X_o (N, 3) and pixels uv (N, 2).

    With `guess`, starts from it (iterative LM) instead of a closed-form solution. Returns None
    if OpenCV finds no solution or the pose puts a point behind the camera.
    """
    X_o = np.ascontiguousarray(np.asarray(X_o, dtype=np.float64).reshape(-1, 3))
    uv = np.ascontiguousarray(np.asarray(uv, dtype=np.float64).reshape(-1, 2))
    if len(X_o) != len(uv):
        raise ServoError(f"solve_pnp: {len(X_o)} model points but {len(uv)} pixels")
    if len(X_o) < 4:
        raise ServoError(f"solve_pnp needs at least 4 points, got {len(X_o)}")
    if method not in _FLAGS:
        raise ServoError(f"PnP method must be one of {tuple(_FLAGS)}, got {method!r}")
    K = intrinsics.K
    if guess is not None:
        rvec, tvec = rvec_from_se3(guess)
        ok, rvec, tvec = cv2.solvePnP(X_o, uv, K, _NO_DISTORTION, rvec, tvec, True, cv2.SOLVEPNP_ITERATIVE)
    else:
        ok, rvec, tvec = cv2.solvePnP(X_o, uv, K, _NO_DISTORTION, flags=_FLAGS[method])
    if not ok or not np.all(np.isfinite(rvec)) or not np.all(np.isfinite(tvec)):
        return None
    if refine:
        rvec, tvec = cv2.solvePnPRefineLM(X_o, uv, K, _NO_DISTORTION, rvec, tvec)
    cMo = se3_from_rvec(rvec, tvec)
    X_c = X_o @ cMo.rotation.T + cMo.translation
    if np.any(X_c[:, 2] <= 0):
        return None
    return cMo, reprojection_rms(cMo, X_o, uv, intrinsics)


def solve_pnp_ransac(
    X_o: np.ndarray,
    uv: np.ndarray,
    intrinsics: CameraIntrinsics,
    *,
    threshold_px: float = 3.0,
    min_inliers: int = 8,
    guess: pin.SE3 | None = None,
) -> tuple[pin.SE3, np.ndarray, float] | None:
    """Robust cMo from putative matches: (cMo, inlier mask (N,) bool, inlier RMS px) or None.

    RANSAC (EPnP on minimal samples, or LM from `guess`) with a `threshold_px` reprojection threshold,
    then LM refinement on the inliers; None when fewer than `min_inliers` agree.
    """
    X_o = np.ascontiguousarray(np.asarray(X_o, dtype=np.float64).reshape(-1, 3))
    uv = np.ascontiguousarray(np.asarray(uv, dtype=np.float64).reshape(-1, 2))
    if len(X_o) < max(min_inliers, 6):
        return None
    K = intrinsics.K
    if np.linalg.norm(X_o.std(axis=0)) < 1e-4:  # all matches on (nearly) one model point
        return None
    try:
        if guess is not None:
            rvec, tvec = rvec_from_se3(guess)
            ok, rvec, tvec, inl = cv2.solvePnPRansac(
                X_o, uv, K, _NO_DISTORTION, rvec, tvec, True, 200, threshold_px, 0.999, None, cv2.SOLVEPNP_ITERATIVE
            )
        else:
            ok, rvec, tvec, inl = cv2.solvePnPRansac(
                X_o, uv, K, _NO_DISTORTION, iterationsCount=500, reprojectionError=threshold_px,
                confidence=0.999, flags=cv2.SOLVEPNP_EPNP,
            )
    except cv2.error:  # degenerate samples
        return None
    if not ok or inl is None or len(inl) < min_inliers:
        return None
    mask = np.zeros(len(X_o), bool)
    mask[inl.ravel()] = True
    rvec, tvec = cv2.solvePnPRefineLM(X_o[mask], uv[mask], K, _NO_DISTORTION, rvec, tvec)
    cMo = se3_from_rvec(rvec, tvec)
    err = reprojection_errors(cMo, X_o, uv, intrinsics)
    mask = err < threshold_px
    if mask.sum() < min_inliers or np.any((X_o[mask] @ cMo.rotation.T + cMo.translation)[:, 2] <= 0):
        return None
    return cMo, mask, float(np.sqrt(np.mean(err[mask] ** 2)))


def pose_error(cMo_est: pin.SE3, cMo_true: pin.SE3) -> tuple[float, float]:
    """(position error m, rotation error rad) between an estimate and the truth, both in c."""
    dt = float(np.linalg.norm(cMo_est.translation - cMo_true.translation))
    dR = cMo_true.rotation.T @ cMo_est.rotation
    return dt, float(np.linalg.norm(pin.log3(dR)))
