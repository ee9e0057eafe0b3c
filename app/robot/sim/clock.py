"""The simulation clock: time advances by physics steps, paced to the wall clock only if asked.

Headless (`realtime=False`) the simulation runs as fast as it can and nothing depends on the
wall clock, so a seeded run is reproducible. Interactive (`realtime=True`) `advance` sleeps so
that simulated time never runs ahead of the wall time elapsed since the clock started.
"""

from __future__ import annotations

import time


class SimClock:
    """Simulated time t = steps · dt (s)."""

    __slots__ = ("dt", "realtime", "steps", "_wall_start")

    def __init__(self, dt: float, *, realtime: bool = False) -> None:
        """dt: physics step (s, > 0). realtime: pace `advance` to the wall clock."""
        if not dt > 0:
            raise ValueError(f"clock step dt must be > 0 s, got {dt!r}")
        self.dt = float(dt)
        self.realtime = bool(realtime)
        self.steps = 0
        self._wall_start: float | None = None

    def time(self) -> float:
        """Simulated time since start (s)."""
        return self.steps * self.dt

    def advance(self, steps: int = 1, *, pace: bool = True) -> float:
        """Count `steps` physics steps; interactive (and pace), wait until the wall clock catches up.

        Returns time(). Pass pace=False inside a camera frame and pace once at its end.
        """
        self.steps += steps
        if self.realtime and pace:
            now = time.perf_counter()
            if self._wall_start is None:
                self._wall_start = now - self.time()
            ahead = self.time() - (now - self._wall_start)
            if ahead > 0:
                time.sleep(ahead)
        return self.time()
