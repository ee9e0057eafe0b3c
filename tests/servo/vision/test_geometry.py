"""PnP helpers, edge-based corners, ECC refinement and the renderer, on exact synthetic data."""

import cv2
import numpy as np
import pinocchio as pin
import pytest

from servo.errors import ServoError
from servo.vision.edges import refine_quad_corners
from servo.vision.pose import pose_error, project, reprojection_rms, solve_pnp, solve_pnp_ransac
from servo.vision.refine import PlateTemplate, homography_from_pose, refine_plate_pose
from servo.vision.render import TexturedPlane, look_at, render
from servo.vision.targets import ArucoTarget

from .conftest import EYE, render_view


def random_pose(rng) -> pin.SE3:
    return pin.SE3(pin.exp3(rng.normal(0, 0.4, 3)), np.array([rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05),
                                                                rng.uniform(0.3, 0.6)]))


@pytest.mark.parametrize("method", ["ippe", "sqpnp", "iterative"])
def test_pnp_recovers_the_pose_from_exact_projections(method, rng):
    for _ in range(10):
        cMo = random_pose(rng)
        planar = method == "ippe"
        X = rng.uniform(-0.05, 0.05, (12, 3)) * ([1, 1, 0] if planar else 1)
        sol = solve_pnp(X, project(cMo, X, EYE), EYE, method=method,
                        guess=cMo * pin.exp6(pin.Motion(rng.normal(0, 0.01, 6))) if method == "iterative" else None)
        assert sol is not None
        dt, dr = pose_error(sol[0], cMo)
        assert dt < 1e-6 and dr < 1e-6 and sol[1] < 1e-6


def test_ransac_pnp_rejects_outliers_and_returns_the_inliers(rng):
    cMo = random_pose(rng)
    X = rng.uniform(-0.05, 0.05, (60, 3))
    uv = project(cMo, X, EYE)
    bad = rng.choice(60, 20, replace=False)
    uv[bad] += rng.uniform(20, 60, (20, 2))
    cMo_est, inliers, rms = solve_pnp_ransac(X, uv, EYE)
    assert set(np.nonzero(~inliers)[0]) == set(bad)
    dt, dr = pose_error(cMo_est, cMo)
    assert dt < 1e-6 and dr < 1e-5 and rms < 1e-5


def test_pnp_refuses_mismatched_or_too_few_points():
    with pytest.raises(ServoError, match="4 model points but 3"):
        solve_pnp(np.zeros((4, 3)), np.zeros((3, 2)), EYE)
    with pytest.raises(ServoError, match="at least 4"):
        solve_pnp(np.zeros((3, 3)), np.zeros((3, 2)), EYE)


def test_reprojection_rms_is_the_pixel_error():
    cMo = look_at(np.array([0.0, 0.0, -0.4]))
    X = np.array([[0.0, 0.0, 0.0], [0.01, 0.0, 0.0]])
    uv = project(cMo, X, EYE) + [[3.0, 4.0], [3.0, 4.0]]
    assert reprojection_rms(cMo, X, uv, EYE) == pytest.approx(5.0)


def test_renderer_puts_a_plane_corner_on_its_projected_pixel():
    tex = np.zeros((100, 100, 3), np.uint8)
    tex[:50, :50] = 255  # white top-left quadrant: its inner corner is the plane's centre
    cMo = look_at(np.array([0.03, -0.02, -0.4]))
    img = cv2.cvtColor(render(EYE, [(cMo, TexturedPlane.centred(tex, 0.1, 0.1))], supersample=4), cv2.COLOR_BGR2GRAY)
    u, v = project(cMo, np.zeros((1, 3)), EYE)[0]
    # the 50 % crossing of the quadrant's vertical edge, along the row just above the centre
    row = img[int(round(v)) - 5].astype(float)
    j = int(np.nonzero(row[:int(u) + 3] > 127)[0].max())
    crossing = j + (row[j] - 127.5) / (row[j] - row[j + 1])
    assert abs(crossing - u) < 0.1


def test_edges_locate_marker_corners_to_a_tenth_of_a_pixel():
    rng = np.random.default_rng(4)
    target = ArucoTarget()
    cMh = look_at(np.array([0.06, 0.08, -0.33]))
    img = render_view([(cMh, TexturedPlane.centred(target.texture(400), 0.04, 0.04))], rng)
    truth = project(cMh, target.corners_h, EYE)
    rough = truth + rng.uniform(-0.7, 0.7, truth.shape)
    refined = refine_quad_corners(cv2.cvtColor(img, cv2.COLOR_BGR2GRAY), rough)
    assert refined is not None
    assert np.abs(refined - truth).max() < 0.1 < np.abs(rough - truth).max()


def test_edges_refuse_a_quad_with_no_edges():
    assert refine_quad_corners(np.full((60, 60), 128, np.uint8), np.array([[10, 10], [40, 10], [40, 40], [10, 40]])) is None


def plate_corners_px(H: np.ndarray) -> np.ndarray:
    c = np.array([[-0.02, -0.02, 1.0], [0.02, -0.02, 1.0], [0.02, 0.02, 1.0], [-0.02, 0.02, 1.0]]) @ H.T
    return c[:, :2] / c[:, 2:3]


def test_ecc_refinement_keeps_the_true_plate_homography_and_reduces_an_error():
    rng = np.random.default_rng(6)
    tex = ArucoTarget().texture(400)
    cMh = look_at(np.array([0.05, 0.1, -0.3]))
    gray = cv2.cvtColor(render_view([(cMh, TexturedPlane.centred(tex, 0.04, 0.04))], rng), cv2.COLOR_BGR2GRAY)
    template = PlateTemplate(tex, 0.04, 0.04)
    H_true = homography_from_pose(EYE.K, cMh.rotation, cMh.translation)
    np.testing.assert_allclose(plate_corners_px(H_true), project(cMh, ArucoTarget(side=0.04, plate_size=0.05).corners_h, EYE))
    kept = template.refine(gray, H_true)
    assert np.abs(plate_corners_px(kept) - plate_corners_px(H_true)).max() < 0.1
    off = cMh * pin.exp6(pin.Motion(np.array([0.0005, -0.0005, 0.0, 0.0, 0.0, 0.0])))
    H_off = homography_from_pose(EYE.K, off.rotation, off.translation)
    refined = template.refine(gray, H_off)
    before = np.abs(plate_corners_px(H_off) - plate_corners_px(H_true)).max()
    after = np.abs(plate_corners_px(refined) - plate_corners_px(H_true)).max()
    assert after < 0.7 * before
    assert refine_plate_pose(template, gray, EYE.K, off) is not None


def test_ecc_refinement_declines_a_plate_outside_the_image():
    template = PlateTemplate(ArucoTarget().texture(400), 0.04, 0.04)
    cMh = pin.SE3(np.eye(3), np.array([0.5, 0.0, 0.3]))  # far to the right of the image
    H = homography_from_pose(EYE.K, cMh.rotation, cMh.translation)
    assert template.refine(np.zeros((240, 320), np.uint8), H) is None
