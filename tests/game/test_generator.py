import pytest

from game.errors import GameError
from game.generator import generate_level, level_to_toml, most_rooms
from game.level import distances_to_goal, parse_level


def test_same_seed_gives_the_same_level_and_another_seed_another():
    a = generate_level(5, rows=4, cols=6, loops=2, holes=3)
    assert generate_level(5, rows=4, cols=6, loops=2, holes=3) == a
    assert generate_level(6, rows=4, cols=6, loops=2, holes=3).grid != a.grid


@pytest.mark.parametrize("seed", range(40))
def test_generated_level_is_solvable_and_round_trips_through_toml(seed):
    spec = generate_level(seed, rows=2 + seed % 4, cols=3 + seed % 5, loops=seed % 3, holes=seed % 5)
    assert spec.start in distances_to_goal(spec)
    again = parse_level(level_to_toml(spec))
    for field in ("grid", "cell", "ball_radius", "name"):
        assert getattr(again, field) == getattr(spec, field)


def test_generated_level_has_the_requested_size_and_holes():
    spec = generate_level(1, rows=5, cols=7, loops=3, holes=6)
    assert (spec.rows, spec.cols) == (11, 15)
    assert len(spec.holes) == 6
    assert spec.start == (1, 1) and len(spec.goals) == 1


def test_loops_open_extra_passages():
    """A perfect maze of n rooms has n − 1 passages; each loop adds one."""

    def passages(spec):
        return sum(
            spec.grid[r][c] != "#"
            for r in range(1, spec.rows - 1)
            for c in range(1, spec.cols - 1)
            if (r % 2) != (c % 2)
        )

    assert passages(generate_level(3, rows=4, cols=5, loops=0, holes=0)) == 4 * 5 - 1
    assert passages(generate_level(3, rows=4, cols=5, loops=3, holes=0)) == 4 * 5 - 1 + 3


def test_generated_holes_never_block_the_goal():
    for seed in range(30):
        spec = generate_level(seed, rows=3, cols=3, loops=0, holes=20)  # asks for more than can fit
        assert spec.start in distances_to_goal(spec)


def test_generator_refuses_bad_sizes():
    with pytest.raises(GameError, match="rows"):
        generate_level(0, rows=0, cols=4)
    with pytest.raises(GameError, match="holes"):
        generate_level(0, rows=3, cols=4, holes=-1)


def test_too_many_rooms_are_refused_with_the_largest_that_fits():
    """The default cell fills the tray and the default ball shrinks with it: past most_rooms() the
    ball would be smaller than the smallest one played; the error says how many rooms fit."""
    rows, cols = most_rooms()
    assert (rows, cols) == (31, 41)
    generate_level(1, rows=rows, cols=cols, loops=0, holes=0)  # the largest fits
    for too_many in ({"rows": rows + 1, "cols": 1}, {"rows": 1, "cols": cols + 1}):
        with pytest.raises(GameError, match=rf"too many rooms .* the largest that fits is rows={rows}, cols={cols}"):
            generate_level(1, **too_many)
