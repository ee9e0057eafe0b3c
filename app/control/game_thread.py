"""The game engine thread, in lock-step with the control thread on the game clock.

The control thread hands over, once per camera frame, the tracked tray pose tMm with its stamp on
the *game* clock (the simulation clock less the time spent paused); the engine thread steps the
ball's physics (game.engine.GameEngine, fixed 240 Hz+ steps) up to that stamp and publishes the
state. `advance(stamp, tMm)` returns that state, so both threads see the same data at the same
stamps whatever the machine's scheduling: a headless run with a fixed seed is reproducible.
"""

from __future__ import annotations

import queue
import threading

import numpy as np

from game.engine import GameEngine, GameState
from game.errors import GameError


class GameThread:
    """Runs a `GameEngine` in its own thread; `advance` hands over a pose and waits for the state."""

    def __init__(self, engine: GameEngine) -> None:
        self.engine = engine
        self._requests: queue.Queue = queue.Queue(maxsize=1)
        self._results: queue.Queue = queue.Queue(maxsize=1)
        self._thread = threading.Thread(target=self._loop, name="game-engine", daemon=True)
        self._closed = False
        self._thread.start()

    def _loop(self) -> None:
        while True:
            request = self._requests.get()
            if request is None:
                return
            stamp, tMm, restart = request
            try:
                if restart:
                    self.engine.restart()
                if tMm is not None:
                    self.engine.set_tray_pose(stamp, tMm)
                state = self.engine.advance_to(stamp) if stamp > self.engine.time else self.engine.state()
                self._results.put(state)
            except Exception as exc:  # handed back to the control thread, raised there
                self._results.put(exc)

    def _call(self, request: tuple) -> GameState:
        if self._closed:
            raise GameError("the game thread is closed")
        self._requests.put(request)
        result = self._results.get(timeout=30.0)
        if isinstance(result, Exception):
            raise result
        return result

    def advance(self, stamp: float, tMm: np.ndarray | None) -> GameState:
        """Give the tray pose tMm (4×4, None = unchanged) at `stamp` (game clock, s) and step to it."""
        return self._call((float(stamp), tMm, False))

    def restart(self, stamp: float) -> GameState:
        """Restart the level (ball at the start, falls and clock reset)."""
        return self._call((float(stamp), None, True))

    def state(self) -> GameState:
        """The latest published state (thread-safe)."""
        return self.engine.state()

    def close(self) -> None:
        """End the thread; harmless twice."""
        if not self._closed:
            self._closed = True
            self._requests.put(None)
            self._thread.join(timeout=5.0)
