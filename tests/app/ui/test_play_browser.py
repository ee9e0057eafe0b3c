"""End to end: `romeo-maze play` in a real headless Chromium (Debian's, driven by Playwright).

The page's eye view updates, "You play" hands the tray to the person, a held tilt control tilts
the tray and rolls the ball (read back from the page's readouts), and Ctrl-C stops the server
cleanly. A screenshot of each run is kept in artifacts/ui/.
"""

from __future__ import annotations

import re
import time

import pytest

from tests.app.ui.conftest import start_play

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

COUNT_FRAMES = """
() => {
  window.__frames = 0;
  const seen = new Set();
  const tick = () => {
    for (const img of document.querySelectorAll('img[src^="blob:"]')) {
      if (!seen.has(img.src)) { seen.add(img.src); window.__frames += 1; }
    }
  };
  new MutationObserver(tick).observe(document.body, {subtree: true, attributes: true, childList: true,
                                                     attributeFilter: ["src"]});
  tick();
}
"""


HOLD_BUTTON = """
(label) => {
  const button = [...document.querySelectorAll("button")].find((b) => b.textContent.trim() === label);
  button.click();
  window.__hold = setInterval(() => button.click(), 150);
}
"""


def readouts(page) -> dict[str, float]:
    """The tray tilt (deg) and the ball position (mm) shown by the page."""
    text = page.inner_text("body")
    tilt = re.search(r"tray tilt: x ([+-]\d+\.\d)° y ([+-]\d+\.\d)°", text)
    asked = re.search(r"asked tilt: x ([+-]\d+\.\d)° y ([+-]\d+\.\d)°", text)
    ball = re.search(r"ball: ([+-]\d+\.\d), ([+-]\d+\.\d) mm", text)
    assert tilt and ball and asked, f"no readouts on the page:\n{text[:2000]}"
    return {"tilt_x": float(tilt[1]), "tilt_y": float(tilt[2]), "asked_x": float(asked[1]),
            "asked_y": float(asked[2]), "ball_x": float(ball[1]), "ball_y": float(ball[2])}


def eye_sources(page) -> set[str]:
    return set(page.eval_on_selector_all('img[src^="blob:"]', "els => els.map(e => e.src)"))


def wait_for(predicate, timeout: float = 30.0, period: float = 0.2):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(period)
    raise AssertionError("timed out")


def test_person_tilts_the_tray_and_rolls_the_ball_in_the_browser(browser, play_no_robot, artifacts):
    page = browser.new_page(viewport={"width": 1200, "height": 800})
    page.goto(play_no_robot.url, timeout=30_000)
    page.get_by_text("asked tilt:").first.wait_for(timeout=30_000)
    # The eye view updates at the camera's rate.
    first = wait_for(lambda: eye_sources(page))
    wait_for(lambda: eye_sources(page) - first, timeout=10)
    page.evaluate(COUNT_FRAMES)
    time.sleep(2.0)
    assert page.evaluate("window.__frames") >= 2  # software GL on a shared CPU: a few frames/s at least

    page.get_by_role("button", name="You play").click()
    page.get_by_role("button", name="Restart").click()
    wait_for(lambda: "You play ·" in page.inner_text("body"))
    time.sleep(1.0)  # the tray levels (lag 0.3 s)
    before = readouts(page)
    assert abs(before["tilt_y"]) < 1.0
    # Hold "→": the page clicks it every 0.15 s (each click holds it 0.5 s, re-armed by the next).
    page.evaluate(HOLD_BUTTON, "→")
    during = wait_for(lambda: (r := readouts(page))["tilt_y"] < -5.0 and r, timeout=20)
    assert during["asked_y"] < -5.0       # rolling right = a negative tilt about the maze's y
    rolled = wait_for(lambda: (r := readouts(page))["ball_x"] > before["ball_x"] + 5.0 and r, timeout=20)
    page.screenshot(path=str(artifacts / "play_no_robot.png"))
    page.evaluate("clearInterval(window.__hold)")
    assert rolled["ball_x"] > before["ball_x"] + 5.0  # the ball rolled right

    # The keyboard: a held ← auto-repeats key-downs; it tilts the tray the other way.
    page.mouse.click(300, 300)  # focus the page, not a form field
    def hold_left():
        for _ in range(5):
            page.keyboard.down("ArrowLeft")
            time.sleep(0.03)
        return (r := readouts(page))["asked_y"] > 5.0 and r
    wait_for(hold_left, timeout=20, period=0.0)
    page.keyboard.up("ArrowLeft")
    page.close()

    assert play_no_robot.interrupt() == 0
    assert "stopped" in play_no_robot.output()


def test_several_tabs_and_a_closed_tab_leave_the_game_running(browser, tmp_path):
    play_no_robot = start_play(tmp_path, "--no-robot", "--no-3d-robot")  # the robot's meshes are not the point here
    a = browser.new_page(viewport={"width": 800, "height": 600})
    b = browser.new_page(viewport={"width": 800, "height": 600})
    for page in (a, b):
        page.goto(play_no_robot.url, timeout=30_000)
        page.get_by_text("asked tilt:").first.wait_for(timeout=30_000)
    wait_for(lambda: eye_sources(a) and eye_sources(b))
    b.get_by_role("button", name="You play").click()   # one tab steers…
    b.evaluate(HOLD_BUTTON, "↓")
    b.close()                                           # …and goes away mid-game
    a.bring_to_front()
    seen = eye_sources(a)
    wait_for(lambda: eye_sources(a) - seen, timeout=10)  # the other still receives frames
    wait_for(lambda: "You play ·" in a.inner_text("body"), timeout=10)
    a.close()
    assert play_no_robot.proc.poll() is None
    assert play_no_robot.interrupt() == 0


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
