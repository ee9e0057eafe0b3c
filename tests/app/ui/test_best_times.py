"""The best-time file: per level and player, kept across restarts, written atomically."""

from __future__ import annotations

import json

import pytest

from app.errors import UsageError
from app.ui.best_times import BestTimes, default_path


def test_best_time_is_the_smallest_recorded_and_survives_a_restart(tmp_path):
    path = tmp_path / "best.json"
    store = BestTimes(path)
    assert store.record("first_steps", "human", 20.0)
    assert store.record("first_steps", "human", 15.5)
    assert not store.record("first_steps", "human", 17.0)
    assert store.record("seed:7", "auto", 9.0)
    again = BestTimes(path)
    assert again.best("first_steps", "human") == 15.5
    assert again.best("first_steps", "auto") is None
    assert again.best("seed:7", "auto") == 9.0


def test_file_is_written_atomically_without_leftovers(tmp_path):
    store = BestTimes(tmp_path / "sub" / "best.json")
    store.record("a", "human", 3.0)
    assert sorted(p.name for p in (tmp_path / "sub").iterdir()) == ["best.json"]
    assert json.loads((tmp_path / "sub" / "best.json").read_text())["levels"] == {"a": {"human": 3.0}}


@pytest.mark.parametrize("text", ["not json", "[1, 2]", '{"levels": {"a": {"human": "fast", "auto": -1}}}'])
def test_damaged_file_counts_as_empty_and_is_replaced(tmp_path, text):
    path = tmp_path / "best.json"
    path.write_text(text)
    store = BestTimes(path)
    assert store.best("a", "human") is None
    assert store.record("a", "human", 4.0)
    assert BestTimes(path).best("a", "human") == 4.0


def test_env_var_moves_the_file(tmp_path, monkeypatch):
    monkeypatch.setenv("ROMEO_MAZE_DATA", str(tmp_path))
    assert default_path() == tmp_path / "best_times.json"


@pytest.mark.parametrize(("player", "t"), [("robot", 1.0), ("human", float("nan")), ("human", -2.0)])
def test_bad_records_are_refused(tmp_path, player, t):
    with pytest.raises(UsageError):
        BestTimes(tmp_path / "b.json").record("a", player, t)
