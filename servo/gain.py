"""Gains λ(x) of the control law: constant, or adaptive to the size of the command.

An adaptive gain ([ViSP] `vpAdaptiveGain`) is high near convergence, where the error is small,
and low far from it, where a high gain would saturate the joints:

    λ(x) = (λ0 - λ∞) · exp(-λ'0 · x / (λ0 - λ∞)) + λ∞

with x ≥ 0 the size of the command (the law uses ‖J⁺e‖∞), λ0 = λ(0), λ∞ = λ(∞), λ'0 = -dλ/dx(0)
the slope at 0. A constant gain is λ0 = λ∞.

>>> gain = AdaptiveGain(4.0, 0.4, 30.0)
>>> round(gain(0.0), 6), round(gain(1e6), 6)
(4.0, 0.4)
>>> ConstantGain(0.5)(123.0)
0.5
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

from servo.errors import ServoError


class Gain(Protocol):
    """A gain: λ = gain(x) for the size x ≥ 0 of the command."""

    def __call__(self, x: float) -> float: ...


def _positive(value: object, name: str, *, allow_zero: bool) -> float:
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ServoError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise ServoError(f"{name} must be finite and {'≥' if allow_zero else '>'} 0, got {value!r}")
    return v


@dataclass(frozen=True, slots=True)
class ConstantGain:
    """λ(x) = lam for every x."""

    lam: float
    """The gain λ > 0 (1/s); typical 0.5-2: the error decays as exp(-λ t)."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "lam", _positive(self.lam, "lam", allow_zero=False))

    def __call__(self, x: float) -> float:
        return self.lam


@dataclass(frozen=True, slots=True)
class AdaptiveGain:
    """λ(x) = (λ0 - λ∞)·exp(-λ'0·x/(λ0 - λ∞)) + λ∞, ViSP's `vpAdaptiveGain`.

    λ0 = λ∞ gives a constant gain (and then `slope_0` is ignored).
    """

    lambda_0: float
    """λ0 = λ(0) > 0 (1/s): the gain at convergence, typically 2-4."""
    lambda_inf: float
    """λ∞ = λ(∞), 0 < λ∞ ≤ λ0 (1/s): the gain for large commands, typically 0.2-1."""
    slope_0: float
    """λ'0 ≥ 0: the slope -dλ/dx at x = 0; larger makes λ fall faster towards λ∞. Typical 30."""
    _span: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        l0 = _positive(self.lambda_0, "lambda_0", allow_zero=False)
        linf = _positive(self.lambda_inf, "lambda_inf", allow_zero=False)
        slope = _positive(self.slope_0, "slope_0", allow_zero=True)
        if linf > l0:
            raise ServoError(f"lambda_inf must be ≤ lambda_0, got lambda_inf={linf} > lambda_0={l0}")
        object.__setattr__(self, "lambda_0", l0)
        object.__setattr__(self, "lambda_inf", linf)
        object.__setattr__(self, "slope_0", slope)
        object.__setattr__(self, "_span", l0 - linf)

    def __call__(self, x: float) -> float:
        span = self._span
        if span == 0.0:
            return self.lambda_inf
        return span * math.exp(-self.slope_0 * x / span) + self.lambda_inf
