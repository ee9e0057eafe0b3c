"""The game engine: the ball's physics on a clock, fed with timestamped tray poses.

It reads the latest tray pose tMm (the maze frame m in the torso frame t) whose timestamp is ≤ the
physics time, computes gravity in the maze plane (game.gravity), steps the physics at its fixed
rate, and publishes a frozen `GameState` (ball, status, falls, elapsed time, events).

Two ways to run it, both on the *simulation* clock (seconds):

- synchronously, `engine.step(dt)` or `engine.advance_to(t)`: deterministic, for tests and the
  headless solver;
- in a thread, `handle = engine.start(clock)` … `handle.stop()` (or `with engine.start(clock):`),
  which keeps the physics caught up with `clock()`.

>>> from game.level import parse_level
>>> level = parse_level('cell = 0.02\\ngrid = \"\"\"\\n#####\\n#S.G#\\n#####\\n\"\"\"')
>>> engine = GameEngine(level)
>>> engine.set_tray_pose(0.0, tilted_pose(Tilt(0.0, -0.1)))   # rolls the ball toward +x
>>> state = engine.step(1.0)
>>> state.status, state.falls, [e.kind for e in state.events]
('won', 0, ['start', 'goal'])
"""

from __future__ import annotations

import bisect
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from game.errors import GameError
from game.gravity import Pose, Tilt, as_matrix, gravity_in_maze, tilt_rotation, tRm_FLAT
from game.level import LevelSpec
from game.physics import BallPhysics, PhysicsConfig

Status = Literal["ready", "playing", "won"]
EventKind = Literal["start", "fall", "goal"]

#: A flat tray in front of Romeo: tMm with tRm_FLAT, 0.3 m ahead of and 0.1 m below the torso origin.
tMm_FLAT = np.eye(4)
tMm_FLAT[:3, :3] = tRm_FLAT
tMm_FLAT[:3, 3] = (0.3, 0.0, -0.1)
_G_FLAT = gravity_in_maze(tMm_FLAT)


def tilted_pose(tilt: Tilt | tuple[float, float], tMm0: np.ndarray = tMm_FLAT) -> np.ndarray:
    """tMm* (4, 4) = tMm0 · [mRm*(tilt) | 0]: the start pose tMm0 tilted by `tilt` about its own axes."""
    M = np.eye(4)
    M[:3, :3] = tilt_rotation(tilt)
    return np.asarray(tMm0, dtype=float) @ M


def levelled(tMm: Pose) -> np.ndarray:
    """tMm with its rotation levelled (4, 4): z of m straight down (−z of t), x of m keeping its heading.

    The tilt the auto-player commands is relative to a level tray; a measured start pose is never
    exactly level, so the desired pose is built on the levelled start pose.
    """
    M = as_matrix(tMm).copy()
    x = M[:3, 0] - M[2, 0] * np.array([0.0, 0.0, 1.0])
    if np.linalg.norm(x) < 1e-6:
        raise GameError("cannot level a tray standing on its edge (its x axis is vertical)")
    x /= np.linalg.norm(x)
    z = np.array([0.0, 0.0, -1.0])
    M[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    return M


def desired_tray_pose(
    tMo0: Pose, tilt: Tilt | tuple[float, float], oMm: Pose | None = None, *, level: bool = True
) -> np.ndarray:
    """tMo* (4, 4): the tray picture's desired pose, its start pose tMo0 tilted by `tilt` about the maze centre.

    tMo* = L(tMo0 · oMm) · [mRm*(tilt) | 0] · oMm⁻¹, where L levels the start pose (`levelled`; with
    level=False, L is the identity), so tMm* = tMo* · oMm and the game's gravity on it is exactly
    `gravity_from_tilt(tilt)`. oMm: the level's `LevelSpec.oMm` (None: identity). This is the
    target o* of the dual-arm PBVS.
    """
    tMo0 = as_matrix(tMo0)
    oMm_ = np.eye(4) if oMm is None else as_matrix(oMm)
    tMm0 = tMo0 @ oMm_
    return tilted_pose(tilt, levelled(tMm0) if level else tMm0) @ np.linalg.inv(oMm_)


@dataclass(frozen=True, slots=True)
class GameEvent:
    """Something that happened in the game, at simulation time `stamp` (seconds)."""

    stamp: float
    """Simulation time of the event (seconds)."""
    kind: EventKind
    """'start' (physics began), 'fall' (the ball fell in a hole and restarted), 'goal' (level won)."""
    elapsed: float
    """Time since the start (seconds) at the event; for 'goal' the solve time."""


@dataclass(frozen=True, slots=True, kw_only=True)
class GameState:
    """A snapshot of the game, published by the engine after each batch of steps."""

    stamp: float
    """Simulation time of the snapshot (seconds)."""
    ball_m: np.ndarray
    """The ball's centre (x, y) in the maze frame m (metres)."""
    ball_v_m: np.ndarray
    """The ball's velocity (x, y) in the maze frame m (m/s)."""
    status: Status
    """'ready' (not stepped yet), 'playing', 'won' (the ball reached a goal; physics stopped)."""
    falls: int
    """Number of falls into holes since the start."""
    elapsed: float
    """Time since the start (seconds), falls included; frozen at the solve time once won."""
    events: tuple[GameEvent, ...]
    """All events since the start, oldest first."""
    g_m: np.ndarray
    """Gravity in the maze frame used by the last step (m/s², (3,))."""


class EngineHandle:
    """A running engine thread; `stop()` ends it (also on leaving a `with` block)."""

    def __init__(self, thread: threading.Thread, stop_event: threading.Event):
        self._thread, self._stop = thread, stop_event

    def stop(self, timeout: float = 2.0) -> None:
        """Stop the thread and wait for it (seconds)."""
        self._stop.set()
        self._thread.join(timeout)

    @property
    def running(self) -> bool:
        """True while the thread runs."""
        return self._thread.is_alive()

    def __enter__(self) -> EngineHandle:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


class GameEngine:
    """Steps a level's ball physics on the simulation clock from timestamped tray poses."""

    #: How many tray poses are kept for look-up by timestamp.
    POSE_BUFFER = 256

    def __init__(self, level: LevelSpec, config: PhysicsConfig | None = None, *, start_time: float = 0.0):
        self.level = level
        self.physics = BallPhysics(level, config)
        self._lock = threading.RLock()
        self._stamps: list[float] = []
        self._poses: list[np.ndarray] = []
        self._gravities: list[np.ndarray] = []
        self._time = float(start_time)
        self._requested = self._time
        self._t_start: float | None = None
        self._stepped = False
        self._status: Status = "ready"
        self._falls = 0
        self._events: list[GameEvent] = []
        self._elapsed = 0.0
        self._g_m = _G_FLAT
        self._state = self._snapshot()

    # --- inputs -------------------------------------------------------------------------------
    def set_tray_pose(self, stamp: float, tMm: Pose) -> None:
        """Record the tray's maze pose tMm (4×4 or SE3) measured at simulation time `stamp` (s).

        Thread-safe. The physics uses, at each step, the pose with the latest stamp ≤ its time
        (before the first pose: a flat tray).
        """
        if not np.isfinite(stamp):
            raise GameError(f"a tray pose's stamp must be finite seconds, got {stamp!r}")
        M = as_matrix(tMm)
        g_m = gravity_in_maze(M)  # checks the shape and the rotation
        if M.shape != (4, 4):
            raise GameError(f"tMm must be a 4×4 pose or a pinocchio SE3, got shape {M.shape}")
        with self._lock:
            i = bisect.bisect_right(self._stamps, stamp)
            self._stamps.insert(i, float(stamp))
            self._poses.insert(i, M)
            self._gravities.insert(i, g_m)
            if len(self._stamps) > self.POSE_BUFFER:
                del self._stamps[0], self._poses[0], self._gravities[0]

    def _gravity_at(self, t: float) -> np.ndarray:
        """g_m of the pose with the latest stamp ≤ t (a flat tray before the first pose)."""
        i = bisect.bisect_right(self._stamps, t)
        return self._gravities[i - 1] if i > 0 else _G_FLAT

    # --- stepping -----------------------------------------------------------------------------
    @property
    def time(self) -> float:
        """The physics time (seconds of the simulation clock)."""
        return self._time

    def step(self, dt: float) -> GameState:
        """Advance the physics by dt seconds (whole fixed steps; the remainder carries over)."""
        if not (np.isfinite(dt) and dt >= 0):
            raise GameError(f"dt must be ≥ 0 seconds, got {dt!r}")
        return self.advance_to(self._requested + dt)

    def advance_to(self, t: float) -> GameState:
        """Step the physics in fixed steps until its time reaches t (seconds); return the state.

        The physics time is a whole number of steps: it stays within one step below t, and the
        remainder counts toward the next call.
        """
        if not np.isfinite(t):
            raise GameError(f"the time must be finite seconds, got {t!r}")
        h = self.physics.config.dt
        with self._lock:
            self._requested = max(self._requested, float(t))
            if not self._stepped:
                self._stepped = True
                self._t_start = self._time
                self._status = "playing"
                self._events.append(GameEvent(self._time, "start", 0.0))
            n = int(np.floor((self._requested - self._time) / h + 1e-9))
            for _ in range(max(n, 0)):
                if self._status == "won":
                    self._time += h
                    continue
                self._g_m = self._gravity_at(self._time)
                result = self.physics.step(self._g_m)
                self._time += h
                self._elapsed = self._time - self._t_start
                if result.fell:
                    self._falls += 1
                    self._events.append(GameEvent(self._time, "fall", self._elapsed))
                elif result.arrived:
                    self._status = "won"
                    self._events.append(GameEvent(self._time, "goal", self._elapsed))
            self._state = self._snapshot()
            return self._state

    def restart(self) -> None:
        """Start the level again: ball at the start, no falls, no events, status 'ready'."""
        with self._lock:
            self.physics.reset()
            self._stepped, self._status, self._falls, self._elapsed = False, "ready", 0, 0.0
            self._events = []
            self._state = self._snapshot()

    def _snapshot(self) -> GameState:
        return GameState(
            stamp=self._time,
            ball_m=self.physics.position_m,
            ball_v_m=self.physics.velocity_m,
            status=self._status,
            falls=self._falls,
            elapsed=self._elapsed,
            events=tuple(self._events),
            g_m=np.array(self._g_m),
        )

    def state(self) -> GameState:
        """The latest published state (thread-safe; frozen)."""
        return self._state

    # --- thread -------------------------------------------------------------------------------
    def start(self, clock: Callable[[], float], *, period: float = 1 / 240) -> EngineHandle:
        """Run the physics in a thread that keeps it caught up with `clock()` (seconds).

        The physics time jumps to `clock()` if it was never stepped. `period` is the thread's wake-up
        interval in wall seconds.
        """
        stop_event = threading.Event()
        with self._lock:
            if not self._stepped:
                self._time = self._requested = float(clock())

        def loop() -> None:
            while not stop_event.is_set():
                self.advance_to(float(clock()))
                time.sleep(period)

        thread = threading.Thread(target=loop, name="game-engine", daemon=True)
        thread.start()
        return EngineHandle(thread, stop_event)
