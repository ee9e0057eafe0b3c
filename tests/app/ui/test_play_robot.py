"""End to end with the robot session: Romeo in the PyBullet simulation, seen in the browser."""

from __future__ import annotations

import pytest

from tests.app.ui.conftest import start_play
from tests.app.ui.page import eye_sources, wait_for

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


def test_robot_session_plays_in_the_browser(browser, tmp_path, artifacts):
    pytest.importorskip("app.control.robot_session", reason="the robot session (app.control.robot_session) does not exist yet")
    play = start_play(tmp_path, timeout=120)
    try:
        page = browser.new_page(viewport={"width": 1400, "height": 900})
        page.goto(play.url, timeout=30_000)
        first = wait_for(lambda: eye_sources(page), timeout=60)
        wait_for(lambda: eye_sources(page) - first, timeout=30)
        page.screenshot(path=str(artifacts / "play_robot.png"))
        page.close()
    finally:
        assert play.interrupt(timeout=30) == 0
    assert "stopped" in play.output()
