"""A maze level: the grid, its scale on the tray, and the checks that refuse a malformed one.

A level is a TOML file (format in `game/LEVELS.md`)::

    name = "first steps"
    cell = 0.012          # metres per grid cell (optional: absent = scaled to fill the maze area)
    ball_radius = 0.005   # metres (optional)
    grid = \"\"\"
    #########
    #S..#..G#
    #.#.#.#.#
    #.#...#O#
    #########
    \"\"\"

Maze frame m (= the tray picture's frame o): origin at the picture's centre, x along the grid's
columns (to Romeo's right), y along its rows from row 0 (the far edge) toward Romeo, z into the
tray. The grid is centred on the origin, so cell (r, c) has its centre at

    x = (c + ½ − cols/2)·cell,   y = (r + ½ − rows/2)·cell        (metres)
"""

from __future__ import annotations

import re
import textwrap
import tomllib
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from game.errors import LevelError

#: The maze area on the tray: the picture's width (x) and depth (y), metres.
MAZE_AREA = (0.24, 0.18)
#: The tray plate the picture lies on, centred on it: along x (between the handles), y, thickness (m).
TRAY_SIZE = (0.25, 0.20, 0.012)
#: Ball radius when a level does not give one (metres); capped at BALL_CELL_FRACTION·cell for small cells.
DEFAULT_BALL_RADIUS = 0.005
BALL_CELL_FRACTION = 0.35
#: The smallest ball a level may have (metres): the physics plays it in 5 substeps per step.
MIN_BALL_RADIUS = 0.001

WALL, FLOOR, START, GOAL, HOLE = "#", ".", "S", "G", "O"
SYMBOLS = {WALL: "wall", FLOOR: "floor", START: "start", GOAL: "goal", HOLE: "hole"}
KEYS = ("name", "cell", "ball_radius", "offset", "grid")

Cell = tuple[int, int]
"""A grid cell (row, column), row 0 at the far edge."""


@dataclass(frozen=True, slots=True, kw_only=True)
class LevelSpec:
    """A checked level: build it with `parse_level`/`load_level` (or directly: it checks itself).

    >>> spec = parse_level('grid = \"\"\"\\n####\\n#SG#\\n####\\n\"\"\"')
    >>> spec.rows, spec.cols, spec.start, sorted(spec.goals)
    (3, 4, (1, 1), [(1, 2)])
    """

    name: str
    """Shown to people."""
    grid: tuple[str, ...]
    """The rows of the grid, row 0 at the far edge; symbols `# . S G O`."""
    cell: float
    """Side of a square grid cell (metres)."""
    ball_radius: float
    """The ball's radius (metres); the ball's diameter must fit a one-cell corridor."""
    offset: tuple[float, float] = (0.0, 0.0)
    """Where the grid's centre lies in the picture frame o (x, y metres): oMm is this translation."""
    path: str | None = None
    """The file it was read from (for messages), or None."""
    grid_lines: tuple[int, ...] | None = field(default=None, compare=False)
    """The 1-based line of each grid row in `path` (for messages), or None."""

    def __post_init__(self) -> None:
        _check(self)

    @property
    def oMm(self) -> np.ndarray:
        """The maze frame m in the picture frame o (4, 4): a translation by `offset` in the picture plane."""
        M = np.eye(4)
        M[:2, 3] = self.offset
        return M

    @property
    def rows(self) -> int:
        """Number of grid rows."""
        return len(self.grid)

    @property
    def cols(self) -> int:
        """Number of grid columns."""
        return len(self.grid[0])

    @property
    def size_m(self) -> tuple[float, float]:
        """Width (x) and depth (y) of the grid on the tray (metres)."""
        return self.cols * self.cell, self.rows * self.cell

    def cells(self, symbol: str) -> frozenset[Cell]:
        """All cells holding `symbol`."""
        return frozenset((r, c) for r, row in enumerate(self.grid) for c, s in enumerate(row) if s == symbol)

    @property
    def start(self) -> Cell:
        """The start cell `S`."""
        (start,) = self.cells(START)
        return start

    @property
    def goals(self) -> frozenset[Cell]:
        """The goal cells `G`."""
        return self.cells(GOAL)

    @property
    def holes(self) -> frozenset[Cell]:
        """The hole cells `O`."""
        return self.cells(HOLE)

    def symbol(self, cell: Cell) -> str:
        """The symbol at `cell`; outside the grid counts as wall."""
        r, c = cell
        if 0 <= r < self.rows and 0 <= c < self.cols:
            return self.grid[r][c]
        return WALL

    def is_open(self, cell: Cell) -> bool:
        """True if the ball may roll over `cell` safely (floor, start or goal: not wall, not hole)."""
        return self.symbol(cell) in (FLOOR, START, GOAL)


def cell_to_maze(level: LevelSpec, cell: Cell | np.ndarray) -> np.ndarray:
    """Centre (x, y) in the maze frame m (metres), shape (…, 2), of cell(s) (row, col) (…, 2).

    >>> spec = parse_level('cell = 0.01\\ngrid = \"\"\"\\n###\\n#S#\\n#G#\\n###\\n\"\"\"')
    >>> [round(float(a), 4) for a in cell_to_maze(spec, (0, 0))]
    [-0.01, -0.015]
    """
    rc = np.asarray(cell, dtype=float)
    x = (rc[..., 1] + 0.5 - level.cols / 2) * level.cell
    y = (rc[..., 0] + 0.5 - level.rows / 2) * level.cell
    return np.stack([x, y], axis=-1)


def maze_to_cell(level: LevelSpec, p_m: np.ndarray) -> Cell:
    """The cell (row, col) containing the point p_m = (x, y) of the maze frame m (metres).

    The result may lie outside the grid (negative or ≥ rows/cols) for a point off the maze.
    """
    p_m = np.asarray(p_m, dtype=float)
    if p_m.shape != (2,) or not np.all(np.isfinite(p_m)):
        raise LevelError(f"a maze point must be 2 finite numbers (x, y) in metres, got {p_m!r}")
    c = int(np.floor(p_m[0] / level.cell + level.cols / 2))
    r = int(np.floor(p_m[1] / level.cell + level.rows / 2))
    return r, c


def neighbours(cell: Cell) -> tuple[Cell, ...]:
    """The 4-connected neighbours of `cell`: up (far), down (near), left, right."""
    r, c = cell
    return (r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)


def distances_to_goal(level: LevelSpec) -> dict[Cell, int]:
    """Grid distance (cells, 4-connected) from every open cell to the nearest goal, avoiding holes.

    Cells that cannot reach a goal are absent.
    """
    dist = {g: 0 for g in level.goals}
    queue = deque(level.goals)
    while queue:
        cell = queue.popleft()
        for n in neighbours(cell):
            if n not in dist and level.is_open(n):
                dist[n] = dist[cell] + 1
                queue.append(n)
    return dist


def parse_level(text: str, *, path: str | Path | None = None) -> LevelSpec:
    """Read a level from TOML `text`; raise LevelError naming `path`, the line and the problem."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"line (\d+)", str(exc))
        raise LevelError(f"not valid TOML: {exc}", path=path, line=int(m.group(1)) if m else None) from None
    lines = text.splitlines()

    def line_of(key: str) -> int | None:
        for i, line in enumerate(lines):
            if re.match(rf"\s*{re.escape(key)}\s*=", line):
                return i + 1
        return None

    unknown = sorted(set(data) - set(KEYS))
    if unknown:
        raise LevelError(
            f"unknown key {unknown[0]!r}; a level accepts {', '.join(KEYS)}", path=path, line=line_of(unknown[0])
        )
    if "grid" not in data:
        raise LevelError("no 'grid' key: a level needs a grid of # . S G O", path=path)
    grid_text = data["grid"]
    if not isinstance(grid_text, str):
        raise LevelError(
            f"'grid' must be a multi-line string, got {type(grid_text).__name__}", path=path, line=line_of("grid")
        )
    # Where the grid's rows are in the file: after the line of `grid =`, skipping the newline that
    # TOML drops right after an opening triple quote.
    grid_line = line_of("grid") or 1
    opens_alone = re.match(r'\s*grid\s*=\s*("""|\'\'\')\s*(#.*)?$', lines[grid_line - 1]) is not None
    first = grid_line + 1 if opens_alone else grid_line
    rows, row_lines = [], []
    for i, row in enumerate(textwrap.dedent(grid_text).split("\n")):
        if row.strip():
            rows.append(row.rstrip())
            row_lines.append(first + i)

    name = data.get("name", Path(path).stem if path is not None else "unnamed")
    if not isinstance(name, str):
        raise LevelError(f"'name' must be a string, got {name!r}", path=path, line=line_of("name"))
    numbers = {}
    for key in ("cell", "ball_radius"):
        if key in data:
            value = data[key]
            if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value) or value <= 0:
                raise LevelError(
                    f"{key!r} must be a positive number of metres, got {value!r}", path=path, line=line_of(key)
                )
            if value > 1.0:
                raise LevelError(
                    f"{key!r} = {value} is in metres and larger than the tray (did you mean {value / 1000}?)",
                    path=path,
                    line=line_of(key),
                )
            numbers[key] = float(value)
    offset = data.get("offset", [0.0, 0.0])
    if (
        not isinstance(offset, list)
        or len(offset) != 2
        or not all(isinstance(v, int | float) and not isinstance(v, bool) and np.isfinite(v) for v in offset)
    ):
        raise LevelError(
            f"'offset' must be two numbers [x, y] in metres, got {offset!r}", path=path, line=line_of("offset")
        )
    offset = (float(offset[0]), float(offset[1]))
    if not rows:
        raise LevelError("the grid is empty", path=path, line=grid_line)
    width = len(rows[0])
    for row, line in zip(rows, row_lines):
        if len(row) != width:
            raise LevelError(
                f"ragged grid: this row has {len(row)} columns, the first row has {width}", path=path, line=line
            )
    room = (MAZE_AREA[0] - 2 * abs(offset[0]), MAZE_AREA[1] - 2 * abs(offset[1]))
    if room[0] <= 0 or room[1] <= 0:
        raise LevelError(
            f"'offset' {list(offset)} puts the maze's centre off the tray's maze area "
            f"({MAZE_AREA[0] * 1000:.0f}×{MAZE_AREA[1] * 1000:.0f} mm)",
            path=path,
            line=line_of("offset"),
        )
    cell = numbers.get("cell", min(room[0] / width, room[1] / len(rows)))
    ball_radius = numbers.get("ball_radius", min(DEFAULT_BALL_RADIUS, BALL_CELL_FRACTION * cell))
    return LevelSpec(
        name=name,
        grid=tuple(rows),
        cell=cell,
        ball_radius=ball_radius,
        offset=offset,
        path=None if path is None else str(path),
        grid_lines=tuple(row_lines),
    )


def load_level(path: str | Path) -> LevelSpec:
    """Read and check the level file at `path` (see `parse_level`)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise LevelError("no such level file", path=path) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise LevelError(f"cannot read the level file: {exc}", path=path) from None
    return parse_level(text, path=path)


def _check(level: LevelSpec) -> None:
    """Refuse a malformed level (LevelError with path and line)."""

    def fail(problem: str, row: int | None = None) -> None:
        line = None
        if level.grid_lines is not None:
            line = level.grid_lines[row] if row is not None else level.grid_lines[0] - 1 or None
        raise LevelError(problem, path=level.path, line=line)

    if not level.grid or not level.grid[0]:
        fail("the grid is empty")
    for r, row in enumerate(level.grid):
        if len(row) != len(level.grid[0]):
            fail(f"ragged grid: row {r} has {len(row)} columns, row 0 has {len(level.grid[0])}", r)
        for c, s in enumerate(row):
            if s not in SYMBOLS:
                accepted = ", ".join(f"{k!r} {v}" for k, v in SYMBOLS.items())
                fail(f"unknown symbol {s!r} at column {c + 1}; accepted: {accepted}", r)
    for name in ("cell", "ball_radius"):
        value = getattr(level, name)
        if not np.isfinite(value) or value <= 0:
            fail(f"{name} must be a positive number of metres, got {value!r}")
    starts = sorted(level.cells(START))
    if not starts:
        fail("no start: the grid needs exactly one 'S'")
    if len(starts) > 1:
        second = starts[1]
        fail(f"{len(starts)} starts: the grid needs exactly one 'S' (second at column {second[1] + 1})", second[0])
    if not level.goals:
        fail("no goal: the grid needs at least one 'G'")
    width, depth = level.size_m
    ox, oy = level.offset
    if width + 2 * abs(ox) > MAZE_AREA[0] + 1e-9 or depth + 2 * abs(oy) > MAZE_AREA[1] + 1e-9:
        shifted = f" shifted by ({ox * 1000:g}, {oy * 1000:g}) mm" if (ox, oy) != (0.0, 0.0) else ""
        fail(
            f"the maze is larger than the tray: {level.cols}×{level.rows} cells of {level.cell * 1000:g} mm "
            f"= {width * 1000:.0f}×{depth * 1000:.0f} mm{shifted}, the tray's maze area is "
            f"{MAZE_AREA[0] * 1000:.0f}×{MAZE_AREA[1] * 1000:.0f} mm"
        )
    if level.ball_radius < MIN_BALL_RADIUS:
        fail(
            f"the ball (radius {level.ball_radius * 1000:g} mm) is smaller than the smallest one played "
            f"({MIN_BALL_RADIUS * 1000:g} mm): use a larger ball_radius or a larger cell"
        )
    if 2 * level.ball_radius >= level.cell:
        fail(
            f"the corridors ({level.cell * 1000:g} mm, one cell) are narrower than the ball "
            f"(diameter {2 * level.ball_radius * 1000:g} mm): use a larger cell or a smaller ball_radius"
        )
    if level.start not in distances_to_goal(level):
        row = level.start[0]
        fail(f"unreachable goal: no path from the start (row {row}) to a goal avoiding holes", row)


def wall_boxes(level: LevelSpec) -> list[tuple[float, float, float, float]]:
    """The walls as rectangles (x0, y0, x1, y1) in the maze plane (metres): runs of wall cells per row."""
    s, boxes = level.cell, []
    for r, row in enumerate(level.grid):
        c = 0
        while c < level.cols:
            if row[c] != WALL:
                c += 1
                continue
            c0 = c
            while c < level.cols and row[c] == WALL:
                c += 1
            (x0, y0), (x1, y1) = cell_to_maze(level, (r, c0)) - s / 2, cell_to_maze(level, (r, c - 1)) + s / 2
            boxes.append((float(x0), float(y0), float(x1), float(y1)))
    return boxes
