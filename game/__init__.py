"""game — the augmented-reality ball-in-maze: levels, physics, auto-player, engine, overlay."""

from game.errors import GameError as GameError
from game.errors import LevelError as LevelError
