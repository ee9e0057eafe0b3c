"""Fixtures of the game's tests: small levels written as TOML text."""

from pathlib import Path

import pytest

from assets import ASSETS_DIR
from game.level import parse_level

FIRST_STEPS = '''name = "first steps"
cell = 0.012
ball_radius = 0.005
grid = """
#########
#S..#..G#
#.#.#.#.#
#.#...#O#
#########
"""
'''

SHIPPED_LEVELS = sorted((ASSETS_DIR / "levels").glob("*.toml"))


def open_room(rows: int = 9, cols: int = 13, cell: float = 0.018, ball_radius: float = 0.005):
    """A walled empty room with S at the centre and G in a corner: room to roll freely."""
    grid = ["#" * cols] + ["#" + "." * (cols - 2) + "#" for _ in range(rows - 2)] + ["#" * cols]
    grid[rows // 2] = grid[rows // 2][: cols // 2] + "S" + grid[rows // 2][cols // 2 + 1 :]
    grid[1] = "#G" + grid[1][2:]
    text = f'cell = {cell}\nball_radius = {ball_radius}\ngrid = """\n' + "\n".join(grid) + '\n"""\n'
    return parse_level(text, path="<open room>")


@pytest.fixture
def first_steps():
    return parse_level(FIRST_STEPS, path="first_steps.toml")


@pytest.fixture
def room():
    return open_room()


def shipped_ids(paths: list[Path]) -> list[str]:
    return [p.stem for p in paths]
