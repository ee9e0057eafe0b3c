"""Fixtures for vision tests: the eye camera, shipped textures, seeded views rendered with exact truth."""

from __future__ import annotations

import cv2
import numpy as np
import pinocchio as pin
import pytest

from assets import ASSETS_DIR
from servo.camera import CameraIntrinsics
from servo.vision.render import TexturedPlane, clutter_background, look_at, render

EYE = CameraIntrinsics(px=342.643, py=342.729, u0=167.266, v0=122.068, width=320, height=240)


def texture(name: str) -> np.ndarray:
    img = cv2.imread(str(ASSETS_DIR / "textures" / name), cv2.IMREAD_COLOR)
    assert img is not None, name
    return img


def view_pose(rng: np.random.Generator, *, distance=(0.3, 0.5), tilt_deg=(0.0, 50.0), spread=0.08,
              facing_azimuth: float | None = None) -> pin.SE3:
    """cMo of a camera `distance` m from the target's centre, `tilt_deg` off its normal (-z_o)."""
    d = rng.uniform(*distance)
    tilt = np.radians(rng.uniform(*tilt_deg))
    az = rng.uniform(0, 2 * np.pi) if facing_azimuth is None else facing_azimuth + rng.uniform(-0.5, 0.5)
    eye = d * np.array([np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), -np.cos(tilt)])
    up = np.array([np.sin(rng.uniform(-0.6, 0.6)), -1.0, 0.0])
    cMo = look_at(eye, up_o=up)
    shift = pin.SE3(np.eye(3), np.array([rng.uniform(-spread, spread) * d, rng.uniform(-0.7, 0.7) * spread * d, 0]))
    return shift * cMo


def render_view(items, rng: np.random.Generator, *, noise=2.0, blur=0.5) -> np.ndarray:
    bg = clutter_background(EYE, rng, supersample=2)
    return render(EYE, items, background=bg, noise_std=noise, blur_sigma_px=blur, rng=rng)


def empty_views(n: int, seed: int = 99) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [render_view([], rng) for _ in range(n)]


@pytest.fixture
def eye() -> CameraIntrinsics:
    return EYE


@pytest.fixture(scope="session")
def tray_texture() -> np.ndarray:
    return texture("tray_picture.png")


@pytest.fixture(scope="session")
def tray_plane(tray_texture) -> TexturedPlane:
    return TexturedPlane.centred(tray_texture, 0.24, 0.18)
