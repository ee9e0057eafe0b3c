"""Exceptions of the maze game."""

from __future__ import annotations

from pathlib import Path


class GameError(Exception):
    """Base class of the game's errors; the CLI prints it on one line and exits with status 2."""


class LevelError(GameError):
    """A malformed level: carries the file, the line (1-based, or None) and the problem."""

    def __init__(self, problem: str, *, path: str | Path | None = None, line: int | None = None):
        self.problem = problem
        self.path = None if path is None else str(path)
        self.line = line
        where = self.path or "<level>"
        if line is not None:
            where += f":{line}"
        super().__init__(f"{where}: {problem}")
