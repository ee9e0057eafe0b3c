import numpy as np
import pytest

from game.errors import LevelError
from game.level import MAZE_AREA, cell_to_maze, distances_to_goal, load_level, maze_to_cell, parse_level
from tests.game.conftest import FIRST_STEPS, SHIPPED_LEVELS, shipped_ids


def _error(text: str) -> LevelError:
    with pytest.raises(LevelError) as info:
        parse_level(text, path="bad.toml")
    return info.value


def test_first_steps_has_its_start_goal_and_hole(first_steps):
    assert (first_steps.rows, first_steps.cols) == (5, 9)
    assert first_steps.start == (1, 1)
    assert first_steps.goals == {(1, 7)}
    assert first_steps.holes == {(3, 7)}
    assert first_steps.cell == 0.012 and first_steps.ball_radius == 0.005
    assert first_steps.grid_lines == (5, 6, 7, 8, 9)


def test_grid_is_centred_on_the_picture_frame(first_steps):
    corners = cell_to_maze(first_steps, np.array([(0, 0), (4, 8)]))
    np.testing.assert_allclose(corners, [[-0.048, -0.024], [0.048, 0.024]], atol=1e-12)
    np.testing.assert_allclose(cell_to_maze(first_steps, (2, 4)), [0.0, 0.0], atol=1e-12)


def test_maze_to_cell_inverts_cell_to_maze(first_steps, rng):
    for _ in range(50):
        rc = (int(rng.integers(0, 5)), int(rng.integers(0, 9)))
        offset = rng.uniform(-0.49, 0.49, 2) * first_steps.cell
        assert maze_to_cell(first_steps, cell_to_maze(first_steps, rc) + offset) == rc


def test_row_zero_is_the_far_edge_at_negative_y(first_steps):
    assert cell_to_maze(first_steps, (0, 4))[1] < 0 < cell_to_maze(first_steps, (4, 4))[1]
    assert cell_to_maze(first_steps, (2, 0))[0] < 0 < cell_to_maze(first_steps, (2, 8))[0]


def test_absent_cell_scales_the_grid_to_fill_the_maze_area():
    spec = parse_level(FIRST_STEPS.replace("cell = 0.012\n", "").replace("ball_radius = 0.005\n", ""))
    assert spec.cell == pytest.approx(min(MAZE_AREA[0] / 9, MAZE_AREA[1] / 5))
    assert spec.size_m[0] == pytest.approx(MAZE_AREA[0])
    assert 0 < 2 * spec.ball_radius < spec.cell


def test_level_with_ragged_rows_names_the_line():
    err = _error(FIRST_STEPS.replace("#.#.#.#.#", "#.#.#.#."))
    assert (err.path, err.line) == ("bad.toml", 7)
    assert "ragged" in err.problem and "8 columns" in err.problem


def test_level_with_unknown_symbol_names_line_symbol_and_accepted_ones():
    err = _error(FIRST_STEPS.replace("#S..#", "#S.x#"))
    assert err.line == 6
    assert "'x'" in err.problem and "column 4" in err.problem and "'O' hole" in err.problem
    assert str(err).startswith("bad.toml:6:")


def test_level_without_start_is_refused():
    assert "no start" in _error(FIRST_STEPS.replace("S", ".")).problem


def test_level_with_two_starts_is_refused():
    err = _error(FIRST_STEPS.replace("#.#...#O#", "#S#...#O#"))
    assert "2 starts" in err.problem and err.line == 8


def test_level_without_goal_is_refused():
    assert "no goal" in _error(FIRST_STEPS.replace("G", ".")).problem


def test_level_whose_goal_only_holes_reach_is_refused():
    err = _error(FIRST_STEPS.replace("#.#.#.#.#", "#.#.#O#.#"))
    assert "unreachable goal" in err.problem


def test_level_with_corridor_narrower_than_ball_is_refused():
    err = _error(FIRST_STEPS.replace("ball_radius = 0.005", "ball_radius = 0.006"))
    assert "narrower than the ball" in err.problem and "12 mm" in err.problem


def test_level_larger_than_the_tray_is_refused():
    err = _error(FIRST_STEPS.replace("cell = 0.012", "cell = 0.03"))
    assert "larger than the tray" in err.problem and "270×150 mm" in err.problem


def test_level_with_unknown_key_names_its_line():
    err = _error("speed = 3\n" + FIRST_STEPS)
    assert err.line == 1 and "'speed'" in err.problem


def test_level_with_bad_toml_names_its_line():
    err = _error(FIRST_STEPS.replace('name = "first steps"', 'name = first steps'))
    assert err.line == 1 and "TOML" in err.problem


def test_level_with_negative_cell_is_refused():
    err = _error(FIRST_STEPS.replace("cell = 0.012", "cell = -0.012"))
    assert err.line == 2 and "positive" in err.problem


def test_missing_level_file_names_the_file(tmp_path):
    with pytest.raises(LevelError, match="nosuch.toml"):
        load_level(tmp_path / "nosuch.toml")


def test_distances_to_goal_avoid_holes(first_steps):
    dist = distances_to_goal(first_steps)
    assert dist[first_steps.start] == 10
    assert (3, 7) not in dist


@pytest.mark.parametrize("path", SHIPPED_LEVELS, ids=shipped_ids(SHIPPED_LEVELS))
def test_shipped_level_loads_and_fits_the_tray(path):
    spec = load_level(path)
    assert spec.size_m[0] <= MAZE_AREA[0] + 1e-9 and spec.size_m[1] <= MAZE_AREA[1] + 1e-9
    assert spec.start in distances_to_goal(spec)


def test_there_are_shipped_levels_of_increasing_difficulty():
    specs = [load_level(p) for p in SHIPPED_LEVELS]
    assert len(specs) >= 5
    holes = [len(s.holes) for s in specs]
    cells = [s.cell for s in specs]
    assert holes == sorted(holes) and holes[-1] > holes[0]
    assert cells[-1] < cells[0]


def test_offset_shifts_the_maze_frame_in_the_picture():
    spec = parse_level(FIRST_STEPS.replace("grid =", "offset = [0.02, -0.01]\ngrid ="))
    np.testing.assert_allclose(spec.oMm[:3, 3], [0.02, -0.01, 0.0])
    np.testing.assert_allclose(spec.oMm[:3, :3], np.eye(3))


def test_offset_that_pushes_the_maze_off_the_tray_is_refused():
    err = _error(FIRST_STEPS.replace("grid =", "offset = [0.1, 0.0]\ngrid ="))
    assert "larger than the tray" in err.problem and "shifted by (100, 0) mm" in err.problem


def test_offset_must_be_two_numbers():
    err = _error(FIRST_STEPS.replace("grid =", "offset = [0.1]\ngrid ="))
    assert err.line == 4 and "two numbers" in err.problem
