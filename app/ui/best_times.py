"""Best solve times per level and player, kept across restarts in a small local JSON file.

The file is `$ROMEO_MAZE_DATA/best_times.json` when the environment variable `ROMEO_MAZE_DATA`
names a folder (tests), otherwise `~/.local/share/romeo-maze/best_times.json`; written atomically
(a temporary file in the same folder, then `os.replace`). A missing or unreadable file counts as
empty (and is replaced at the next record), so a damaged file never stops a game. Format:

    {"version": 1, "levels": {"first_steps": {"human": 12.3, "auto": 9.8}, "seed:7": {...}}}

>>> import tempfile, pathlib
>>> store = BestTimes(pathlib.Path(tempfile.mkdtemp()) / "best.json")
>>> store.record("first_steps", "human", 12.5), store.record("first_steps", "human", 14.0)
(True, False)
>>> store.best("first_steps", "human")
12.5
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import threading
from pathlib import Path

from app.errors import UsageError

ENV_VAR = "ROMEO_MAZE_DATA"
PLAYERS = ("human", "auto")


def default_path() -> Path:
    """Where best times live: $ROMEO_MAZE_DATA/best_times.json or ~/.local/share/romeo-maze/best_times.json."""
    folder = os.environ.get(ENV_VAR)
    base = Path(folder) if folder else Path.home() / ".local" / "share" / "romeo-maze"
    return base / "best_times.json"


class BestTimes:
    """The best time (s) per (level key, player), backed by a JSON file (thread-safe)."""

    def __init__(self, path: Path | None = None):
        self.path = default_path() if path is None else Path(path)
        self._lock = threading.Lock()
        self._levels = self._read()

    def _read(self) -> dict[str, dict[str, float]]:
        try:
            data = json.loads(self.path.read_text(encoding="utf-8"))
            levels = data["levels"]
        except (OSError, ValueError, KeyError, TypeError):
            return {}
        out: dict[str, dict[str, float]] = {}
        if isinstance(levels, dict):
            for key, entry in levels.items():
                if isinstance(entry, dict):
                    good = {p: float(t) for p, t in entry.items()
                            if p in PLAYERS and isinstance(t, int | float) and math.isfinite(t) and t > 0}
                    if good:
                        out[str(key)] = good
        return out

    def best(self, level_key: str, player: str) -> float | None:
        """The best time (s) of `player` ("human" or "auto") on `level_key`, or None."""
        with self._lock:
            return self._levels.get(level_key, {}).get(player)

    def record(self, level_key: str, player: str, time_s: float) -> bool:
        """Record a solve time (s); True if it is a new best (then the file is rewritten)."""
        if player not in PLAYERS:
            raise UsageError(f"unknown player {player!r}; accepted: {', '.join(PLAYERS)}")
        t = float(time_s)
        if not (math.isfinite(t) and t > 0):
            raise UsageError(f"a solve time must be a finite number of seconds > 0, got {time_s!r}")
        with self._lock:
            entry = self._levels.setdefault(str(level_key), {})
            if player in entry and entry[player] <= t:
                return False
            entry[player] = t
            self._write()
            return True

    def _write(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        text = json.dumps({"version": 1, "levels": self._levels}, indent=1, sort_keys=True)
        fd, tmp = tempfile.mkstemp(prefix=".best_times.", suffix=".tmp", dir=self.path.parent)
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                f.write(text)
            os.replace(tmp, self.path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
