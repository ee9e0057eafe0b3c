"""The person's tilt input: held direction keys and buttons, two sliders, a dead-band and a clamp.

A person asks the ball to roll in a direction of the maze as seen in Romeo's eye view (the far
edge, maze row 0, at the top): "up" (toward the far edge, −y_m), "down" (toward Romeo, +y_m),
"left" (−x_m), "right" (+x_m). With the tilt convention of `game.gravity` (a positive about_x
rolls the ball toward +y_m, a positive about_y toward −x_m), a held set of directions gives

    about_x = strength·limit·(down − up),     about_y = strength·limit·(left − right)

Browsers give key-downs only through viser (no key-ups), but a held key auto-repeats: a key counts
as held for `first_hold_s` after its first key-down (longer than the browser's repeat delay,
≈ 0.5 s), then for `repeat_hold_s` after each repeat. An on-screen button holds its direction for
`button_hold_s` per click, re-armed by each further click. With no direction held, the two sliders
give the tilt (degrees, positive = the ball rolls right / toward Romeo). Everything passes through
`app.control.session.clamp_tilt` (dead-band, ±limit), so no out-of-range value ever leaves here.

>>> pad = TiltInput()
>>> pad.press("right", now=0.0, source="button")
>>> pad.desired(now=0.1, limit=0.3)
Tilt(about_x=0.0, about_y=-0.18)
>>> pad.desired(now=1.0, limit=0.3)                    # the hold ran out
Tilt(about_x=0.0, about_y=0.0)
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from typing import Literal

from app.control.session import clamp_tilt
from app.errors import UsageError
from game.gravity import Tilt

Direction = Literal["up", "down", "left", "right"]
"""Where the person wants the ball to roll, as seen in the eye view (up = the far edge)."""
DIRECTIONS: tuple[Direction, ...] = ("up", "down", "left", "right")
Source = Literal["key", "button"]

#: Keyboard keys (viser hotkey names) → direction.
KEYS: dict[str, Direction] = {
    "arrowup": "up", "W": "up", "arrowdown": "down", "S": "down",
    "arrowleft": "left", "A": "left", "arrowright": "right", "D": "right",
}


@dataclass(frozen=True, slots=True, kw_only=True)
class ControlConfig:
    """How key presses, button clicks and sliders become a tilt."""

    strength: float = 0.6
    """Fraction of the tilt limit a held direction asks (0 … 1; 0.6: brisk but controllable)."""
    dead_band: float = math.radians(0.5)
    """Tilts within ±dead_band of level are sent as 0 (rad, 0 … 0.05)."""
    first_hold_s: float = 0.6
    """How long a first key-down holds its direction (s; > the browser's auto-repeat delay)."""
    repeat_hold_s: float = 0.15
    """How long each auto-repeated key-down extends the hold (s; > the repeat interval, ≈ 0.03 s)."""
    button_hold_s: float = 0.5
    """How long one click of a direction button holds it (s)."""

    def __post_init__(self) -> None:
        if not 0 <= self.strength <= 1:
            raise UsageError(f"strength must be in [0, 1], got {self.strength!r}")
        if not 0 <= self.dead_band <= 0.05:
            raise UsageError(f"dead_band must be in [0, 0.05] rad, got {self.dead_band!r}")
        for name in ("first_hold_s", "repeat_hold_s", "button_hold_s"):
            if not 0 < getattr(self, name) <= 5:
                raise UsageError(f"{name} must be in (0, 5] s, got {getattr(self, name)!r}")


class TiltInput:
    """The person's current wish, from several tabs at once (thread-safe); `desired()` reads it."""

    def __init__(self, config: ControlConfig | None = None):
        self.config = ControlConfig() if config is None else config
        self._lock = threading.Lock()
        self._until: dict[Direction, float] = {d: -math.inf for d in DIRECTIONS}
        self._sliders_deg = (0.0, 0.0)

    def press(self, direction: str, *, now: float, source: Source = "key") -> None:
        """A key-down or a click for `direction` at time `now` (s, any monotonic clock)."""
        if direction not in DIRECTIONS:
            raise UsageError(f"unknown direction {direction!r}; accepted: {', '.join(DIRECTIONS)}")
        now = float(now)
        cfg = self.config
        with self._lock:
            until = self._until[direction]  # type: ignore[index]
            if source == "button":
                new = now + cfg.button_hold_s
            elif until >= now:  # an auto-repeat of a held key
                new = max(until, now + cfg.repeat_hold_s)
            else:
                new = now + cfg.first_hold_s
            self._until[direction] = new  # type: ignore[index]

    def set_sliders(self, right_deg: float, near_deg: float) -> None:
        """The sliders' tilt: the ball rolls right (+x_m) / toward Romeo (+y_m) for positive degrees.

        Non-finite or non-numeric values are ignored (the sliders keep their last value).
        """
        try:
            r, n = float(right_deg), float(near_deg)
        except (TypeError, ValueError):
            return
        if math.isfinite(r) and math.isfinite(n):
            with self._lock:
                self._sliders_deg = (r, n)

    def level(self) -> None:
        """Release every held direction and centre the sliders."""
        with self._lock:
            self._until = {d: -math.inf for d in DIRECTIONS}
            self._sliders_deg = (0.0, 0.0)

    def held(self, now: float) -> tuple[Direction, ...]:
        """The directions held at time `now`."""
        with self._lock:
            return tuple(d for d in DIRECTIONS if self._until[d] >= now)

    def desired(self, *, now: float, limit: float) -> Tilt:
        """The tilt (rad) to command at time `now`: held directions, else the sliders; clamped to ±limit."""
        held = self.held(now)
        if held:
            k = self.config.strength * limit
            about_x = k * (("down" in held) - ("up" in held))
            about_y = k * (("left" in held) - ("right" in held))
        else:
            with self._lock:
                right_deg, near_deg = self._sliders_deg
            about_x, about_y = math.radians(near_deg), -math.radians(right_deg)
        tilt = clamp_tilt(about_x, about_y, limit, dead_band=self.config.dead_band)
        return Tilt(0.0, 0.0) if tilt is None else Tilt(round(tilt.about_x, 12) + 0.0, round(tilt.about_y, 12) + 0.0)
