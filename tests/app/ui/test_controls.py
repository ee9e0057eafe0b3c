"""The person's tilt input: held keys and buttons, sliders, dead-band and clamp."""

from __future__ import annotations

import math

import pytest

from app.errors import UsageError
from app.ui.controls import ControlConfig, TiltInput

LIMIT = 0.28


def test_first_key_down_holds_past_the_browsers_repeat_delay():
    pad = TiltInput()
    pad.press("up", now=10.0)
    assert pad.held(10.55) == ("up",)
    assert pad.held(10.65) == ()


def test_auto_repeated_key_downs_keep_the_key_held_and_release_soon_after_the_last():
    pad = TiltInput(ControlConfig(first_hold_s=0.6, repeat_hold_s=0.15))
    pad.press("left", now=0.0)
    for k in range(1, 60):  # the browser repeats every 33 ms after its 0.5 s delay
        pad.press("left", now=0.5 + k * 0.033)
    last = 0.5 + 59 * 0.033
    assert pad.held(last + 0.14) == ("left",)
    assert pad.held(last + 0.16) == ()


def test_button_click_holds_for_its_time_and_each_click_rearms_it():
    pad = TiltInput(ControlConfig(button_hold_s=0.5))
    pad.press("down", now=0.0, source="button")
    pad.press("down", now=0.4, source="button")
    assert pad.held(0.85) == ("down",)
    assert pad.held(0.95) == ()


@pytest.mark.parametrize(("direction", "expected"), [
    ("right", (0.0, -1.0)), ("left", (0.0, 1.0)), ("up", (-1.0, 0.0)), ("down", (1.0, 0.0))])
def test_directions_roll_the_ball_that_way_in_the_maze(direction, expected):
    """a ≈ (5/7)·g·(−sin about_y, sin about_x): right = +x_m, down (toward Romeo) = +y_m."""
    pad = TiltInput(ControlConfig(strength=0.5))
    pad.press(direction, now=0.0)
    tilt = pad.desired(now=0.1, limit=LIMIT)
    assert tilt == pytest.approx((0.5 * LIMIT * expected[0], 0.5 * LIMIT * expected[1]))
    ax, ay = -math.sin(tilt.about_y), math.sin(tilt.about_x)
    assert {"right": ax > 0, "left": ax < 0, "up": ay < 0, "down": ay > 0}[direction]


def test_sliders_give_the_tilt_when_no_direction_is_held_and_are_clamped_to_the_limit():
    pad = TiltInput()
    pad.set_sliders(5.0, -3.0)
    assert pad.desired(now=0.0, limit=LIMIT) == pytest.approx((math.radians(-3.0), math.radians(-5.0)))
    pad.set_sliders(1e9, -1e9)
    assert pad.desired(now=0.0, limit=LIMIT) == pytest.approx((-LIMIT, -LIMIT))


def test_non_finite_or_non_numeric_slider_values_are_ignored():
    pad = TiltInput()
    pad.set_sliders(4.0, 2.0)
    for bad in (float("nan"), float("inf"), "x", None):
        pad.set_sliders(bad, 1.0)
        pad.set_sliders(1.0, bad)
    assert pad.desired(now=0.0, limit=LIMIT) == pytest.approx((math.radians(2.0), math.radians(-4.0)))


def test_small_tilts_within_the_dead_band_are_level():
    pad = TiltInput(ControlConfig(dead_band=math.radians(0.5)))
    pad.set_sliders(0.4, -0.3)
    assert pad.desired(now=0.0, limit=LIMIT) == (0.0, 0.0)


def test_level_releases_everything():
    pad = TiltInput()
    pad.press("right", now=0.0, source="button")
    pad.set_sliders(5.0, 5.0)
    pad.level()
    assert pad.desired(now=0.1, limit=LIMIT) == (0.0, 0.0)


def test_unknown_direction_is_refused_naming_it():
    with pytest.raises(UsageError, match="'sideways'.*up, down, left, right"):
        TiltInput().press("sideways", now=0.0)


def test_config_out_of_range_is_refused():
    with pytest.raises(UsageError, match="strength"):
        ControlConfig(strength=1.5)
