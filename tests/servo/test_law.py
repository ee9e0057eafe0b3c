"""The control law, its pseudo-inverse, gains and the continuity term."""

from __future__ import annotations

import math

import numpy as np
import pytest

from servo import AdaptiveGain, ConstantGain, ContinuityTerm, ServoError, control_law, pseudo_inverse


def matrix_with_singular_values(rng, k, n, s):
    U, _ = np.linalg.qr(rng.normal(size=(k, k)))
    V, _ = np.linalg.qr(rng.normal(size=(n, n)))
    S = np.zeros((k, n))
    S[: len(s), : len(s)] = np.diag(s)
    return U @ S @ V.T


@pytest.mark.parametrize(
    "k, n, s",
    [
        (6, 7, [3.0, 2.0, 1.0, 0.5, 0.2, 0.1]),  # an arm's PBVS
        (2, 6, [1.5, 0.3]),  # gaze
        (6, 7, [2.0, 1.0, 1.0, 0.5, 0.2, 0.0]),  # cylinder: rank 5
        (6, 7, [2.0, 1.0, 1.0, 0.5, 0.2, 1e-9]),  # below the threshold: dropped
        (6, 7, [2.0, 1.0, 1.0, 0.5, 0.2, 1e-5]),  # ill-conditioned but kept (SVD path)
        (7, 6, [3.0, 2.0, 1.0, 0.5, 0.2, 0.1]),  # tall
        (6, 6, [1.0] * 6),
    ],
)
def test_pseudo_inverse_equals_numpy_pinv_with_relative_threshold(rng, k, n, s):
    J = matrix_with_singular_values(rng, k, n, s)
    expected = np.linalg.pinv(J, rcond=1e-6)
    np.testing.assert_allclose(pseudo_inverse(J), expected, atol=1e-8 * np.abs(expected).max() + 1e-12)


def test_pseudo_inverse_of_zero_is_zero():
    np.testing.assert_array_equal(pseudo_inverse(np.zeros((6, 7))), np.zeros((7, 6)))


def test_control_law_is_minus_gain_times_pseudo_inverse_times_error(rng):
    J, e = rng.normal(size=(6, 7)), rng.normal(size=6)
    np.testing.assert_allclose(control_law(J, e, ConstantGain(0.7)), -0.7 * np.linalg.pinv(J) @ e, atol=1e-12)


def test_control_law_error_decreases_exponentially_on_identity_task():
    e, lam, dt = np.array([0.3, -0.2, 0.1]), 2.0, 1e-3
    start = e.copy()
    for _ in range(1000):
        e = e + dt * control_law(np.eye(3), e, ConstantGain(lam))
    np.testing.assert_allclose(e, start * (1 - lam * dt) ** 1000, rtol=1e-12)  # Euler steps of exp(-λt)
    np.testing.assert_allclose(e, start * math.exp(-lam * 1.0), rtol=3e-3)


def test_control_law_gain_is_evaluated_at_infinity_norm_of_command(rng):
    J, e = rng.normal(size=(6, 7)), rng.normal(size=6)
    gain = AdaptiveGain(4.0, 0.4, 30.0)
    J_pinv_e = np.linalg.pinv(J) @ e
    lam = gain(np.abs(J_pinv_e).max())
    np.testing.assert_allclose(control_law(J, e, gain), -lam * J_pinv_e, atol=1e-12)


def test_feed_forward_cancels_known_error_rate(rng):
    J, de_dt = rng.normal(size=(2, 6)), rng.normal(size=2)
    q_dot = control_law(J, np.zeros(2), ConstantGain(1.0), de_dt=de_dt)
    np.testing.assert_allclose(J @ q_dot + de_dt, 0.0, atol=1e-12)


def test_adaptive_gain_follows_its_formula():
    gain = AdaptiveGain(4.0, 0.4, 30.0)
    for x in (0.0, 0.01, 0.1, 1.0):
        assert gain(x) == pytest.approx(3.6 * math.exp(-30.0 * x / 3.6) + 0.4)
    # slope at 0 is -slope_0
    assert (gain(1e-7) - gain(0.0)) / 1e-7 == pytest.approx(-30.0, rel=1e-4)


def test_adaptive_gain_with_equal_ends_is_constant():
    gain = AdaptiveGain(1.5, 1.5, 30.0)
    assert [gain(x) for x in (0.0, 1.0, 1e9)] == [1.5, 1.5, 1.5]


@pytest.mark.parametrize("args", [(0.4, 4.0, 30.0), (-1.0, -1.0, 1.0), (1.0, 0.5, -3.0), (np.nan, 0.5, 1.0)])
def test_adaptive_gain_refuses_bad_parameters(args):
    with pytest.raises(ServoError, match="lambda|slope"):
        AdaptiveGain(*args)


def test_continuity_term_starts_the_motion_from_rest_and_fades(rng):
    J, e = rng.normal(size=(6, 7)), rng.normal(size=6)
    term = ContinuityTerm(mu=4.0)
    gain = ConstantGain(1.0)
    q_dot_0 = control_law(J, e, gain, continuity=term, t=5.0)
    np.testing.assert_allclose(q_dot_0, 0.0, atol=1e-12)
    plain = control_law(J, e, gain)
    late = control_law(J, e, gain, continuity=term, t=7.0)
    np.testing.assert_allclose(late, plain * (1 - math.exp(-8.0)), atol=1e-12)
    term.reset()
    assert not term.started
    np.testing.assert_allclose(control_law(J, e, gain, continuity=term, t=9.0), 0.0, atol=1e-12)
    assert term.t0 == 9.0


def test_continuity_term_refuses_time_before_start():
    term = ContinuityTerm()
    term(np.ones(3), 1.0, t=1.0)
    with pytest.raises(ServoError, match="before"):
        term(np.ones(3), 1.0, t=0.5)


@pytest.mark.parametrize(
    "J, e, message",
    [
        (np.ones((6, 7)), np.ones(5), "e must have shape"),
        (np.ones(6), np.ones(6), "J must have shape"),
        (np.full((6, 7), np.nan), np.ones(6), "J must be finite"),
        (np.ones((6, 7)), np.array([1, 2, 3, 4, 5, np.inf]), "e must be finite"),
    ],
)
def test_control_law_refuses_bad_shapes_and_non_finite_values(J, e, message):
    with pytest.raises(ServoError, match=message):
        control_law(J, e, ConstantGain(1.0))


def test_control_law_with_continuity_needs_time():
    with pytest.raises(ServoError, match="time"):
        control_law(np.eye(2), np.ones(2), ConstantGain(1.0), continuity=ContinuityTerm())


@pytest.mark.parametrize("s", [[1.5, 0.3], [1.0, 1.0], [2.0, 1e-3], [2.0, 1e-5], [2.0, 1e-9], [1.0, 0.0]])
def test_pseudo_inverse_of_two_row_jacobian_equals_numpy_pinv(rng, s):
    J = matrix_with_singular_values(rng, 2, 6, s)
    expected = np.linalg.pinv(J, rcond=1e-6)
    np.testing.assert_allclose(pseudo_inverse(J), expected, atol=1e-8 * np.abs(expected).max() + 1e-12)
