"""A seeded maze generator that writes the level format and only produces solvable levels.

The maze has `rows × cols` rooms on a (2·rows + 1) × (2·cols + 1) grid (rooms at odd rows and
columns, walls between). A randomised depth-first search carves a perfect maze; `loops` extra
walls between rooms are then opened (each adds a cycle); the start is the far-left room and the
goal the room farthest from it. `holes` holes go on open cells off the shortest route, preferably
next to it (where a careless ball falls in), never cutting the last route to the goal: each is kept
only if the goal stays reachable. Every result passes `LevelSpec`'s checks.

>>> spec = generate_level(7, rows=3, cols=4, loops=1, holes=2)
>>> spec.rows, spec.cols, len(spec.holes)
(7, 9, 2)
>>> generate_level(7, rows=3, cols=4, loops=1, holes=2) == spec   # same seed, same level
True
"""

from __future__ import annotations

from collections import deque

import numpy as np

from game.errors import GameError
from game.level import BALL_CELL_FRACTION, MAZE_AREA, MIN_BALL_RADIUS, LevelSpec, neighbours, parse_level


def _bfs(grid: list[list[str]], start: tuple[int, int]) -> dict[tuple[int, int], tuple[int, int] | None]:
    parent: dict[tuple[int, int], tuple[int, int] | None] = {start: None}
    queue = deque([start])
    while queue:
        cell = queue.popleft()
        for r, c in neighbours(cell):
            if 0 <= r < len(grid) and 0 <= c < len(grid[0]) and grid[r][c] not in "#O" and (r, c) not in parent:
                parent[(r, c)] = cell
                queue.append((r, c))
    return parent


def most_rooms() -> tuple[int, int]:
    """The most rows and cols of rooms that fit the tray with the default cell and ball.

    The default cell fills the maze area, and the default ball (`BALL_CELL_FRACTION` of a small
    cell) must stay at least `MIN_BALL_RADIUS`: 2·rows + 1 cells of ≥ MIN / FRACTION along the depth.
    """
    smallest_cell = MIN_BALL_RADIUS / BALL_CELL_FRACTION
    depth, width = (int((side / smallest_cell + 1e-9 - 1) // 2) for side in (MAZE_AREA[1], MAZE_AREA[0]))
    return depth, width


def _check_rooms_fit(rows: int, cols: int) -> None:
    """GameError unless rows × cols rooms fit the tray with the default cell and ball (see `most_rooms`)."""
    max_rows, max_cols = most_rooms()
    if rows > max_rows or cols > max_cols:
        raise GameError(
            f"too many rooms for the tray: rows={rows}, cols={cols} make cells too small for the ball "
            f"(radius ≥ {MIN_BALL_RADIUS * 1000:g} mm); the largest that fits is rows={max_rows}, cols={max_cols}"
        )


def generate_level(
    seed: int,
    *,
    rows: int = 4,
    cols: int = 6,
    loops: int = 2,
    holes: int = 2,
    cell: float | None = None,
    ball_radius: float | None = None,
    name: str | None = None,
) -> LevelSpec:
    """A solvable level of rows × cols rooms with `loops` cycles and up to `holes` holes, from `seed`.

    cell: metres per grid cell (None: fill the tray's maze area); ball_radius: metres (None: the
    level format's default). Raises GameError for sizes that cannot fit the tray.
    """
    for label, value, low in (("rows", rows, 1), ("cols", cols, 1), ("loops", loops, 0), ("holes", holes, 0)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
            raise GameError(f"{label} must be an integer ≥ {low}, got {value!r}")
    if rows * cols < 2:
        raise GameError(f"a maze needs at least 2 rooms, got rows={rows}, cols={cols}")
    R, C = 2 * rows + 1, 2 * cols + 1
    if cell is None:
        cell = min(MAZE_AREA[0] / C, MAZE_AREA[1] / R)
        if ball_radius is None:
            _check_rooms_fit(rows, cols)
    rng = np.random.default_rng(seed)
    grid = [["#"] * C for _ in range(R)]

    def room(i: int, j: int) -> tuple[int, int]:
        return 2 * i + 1, 2 * j + 1

    # Perfect maze: randomised depth-first search over the rooms.
    visited = np.zeros((rows, cols), dtype=bool)
    stack = [(0, 0)]
    visited[0, 0] = True
    grid[1][1] = "."
    while stack:
        i, j = stack[-1]
        options = [(i + di, j + dj) for di, dj in ((-1, 0), (1, 0), (0, -1), (0, 1))]
        options = [(a, b) for a, b in options if 0 <= a < rows and 0 <= b < cols and not visited[a, b]]
        if not options:
            stack.pop()
            continue
        a, b = options[rng.integers(len(options))]
        visited[a, b] = True
        (r0, c0), (r1, c1) = room(i, j), room(a, b)
        grid[r1][c1] = "."
        grid[(r0 + r1) // 2][(c0 + c1) // 2] = "."
        stack.append((a, b))
    # Loops: open walls that separate two rooms.
    closed = [
        (r, c)
        for r in range(1, R - 1)
        for c in range(1, C - 1)
        if grid[r][c] == "#" and ((r % 2 == 1 and c % 2 == 0) or (r % 2 == 0 and c % 2 == 1))
    ]
    for k in rng.permutation(len(closed))[:loops]:
        r, c = closed[k]
        grid[r][c] = "."
    # Start at the far-left room; goal at the room farthest from it.
    start = room(0, 0)
    parent = _bfs(grid, start)
    depth: dict[tuple[int, int], int] = {}
    for cell_ in parent:  # BFS order: parents come first
        p = parent[cell_]
        depth[cell_] = 0 if p is None else depth[p] + 1
    rooms = [room(i, j) for i in range(rows) for j in range(cols)]
    goal = max(rooms, key=lambda rc: (depth[rc], rc))
    grid[start[0]][start[1]] = "S"
    grid[goal[0]][goal[1]] = "G"
    # Holes: off the shortest route, next to it first, each kept only if the goal stays reachable.
    route, c_ = set(), goal
    while c_ is not None:
        route.add(c_)
        c_ = parent[c_]
    free = [(r, c) for r in range(R) for c in range(C) if grid[r][c] == "." and (r, c) not in route]
    beside = [rc for rc in free if any(n in route for n in neighbours(rc))]
    others = [rc for rc in free if rc not in beside]
    candidates = [beside[k] for k in rng.permutation(len(beside))] + [others[k] for k in rng.permutation(len(others))]
    placed = 0
    for r, c in candidates:
        if placed == holes:
            break
        grid[r][c] = "O"
        if goal in _bfs(grid, start):
            placed += 1
        else:
            grid[r][c] = "."
    text = level_to_toml(
        name=name or f"generated {seed} ({rows}×{cols}, {loops} loops, {holes} holes)",
        grid=["".join(row) for row in grid],
        cell=cell,
        ball_radius=ball_radius,
    )
    return parse_level(text, path=f"<generated seed {seed}>")


def level_to_toml(
    level: LevelSpec | None = None,
    *,
    name: str | None = None,
    grid: list[str] | tuple[str, ...] | None = None,
    cell: float | None = None,
    ball_radius: float | None = None,
) -> str:
    """The level format's TOML text of `level` (or of the given fields); `parse_level` reads it back."""
    offset = None
    if level is not None:
        name, grid, cell, ball_radius = level.name, level.grid, level.cell, level.ball_radius
        offset = level.offset if level.offset != (0.0, 0.0) else None
    if grid is None:
        raise GameError("level_to_toml needs a level or a grid")
    lines = [f"name = {_toml_string(name or 'unnamed')}"]
    if cell is not None:
        lines.append(f"cell = {float(cell)!r}   # metres per grid cell")
    if ball_radius is not None:
        lines.append(f"ball_radius = {float(ball_radius)!r}   # metres")
    if offset is not None:
        lines.append(f"offset = [{offset[0]!r}, {offset[1]!r}]   # metres: the grid's centre in the picture")
    lines.append('grid = """')
    lines.extend(grid)
    lines.append('"""')
    return "\n".join(lines) + "\n"


def _toml_string(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'
