"""`romeo-maze play`'s arguments: the level, the session it builds, refused values."""

from __future__ import annotations

import pytest

from app.cli import build_parser, main
from app.commands.play import choose_level, make_session
from app.control.ideal_session import IdealSession


def parse(*argv: str):
    return build_parser().parse_args(["play", *argv])


def test_default_level_is_the_first_shipped_one_and_seed_gives_a_generated_one():
    level, key = choose_level(parse())
    assert key == "first_steps" and level.name == "first steps"
    level, key = choose_level(parse("--seed", "7"))
    assert key == "seed:7" and level.rows == 9


def test_maze_by_shipped_name_or_path_keys_by_the_shipped_name(tmp_path):
    _, key = choose_level(parse("--maze", "zigzag"))
    assert key == "zigzag"
    path = tmp_path / "mine.toml"
    path.write_text('grid = """\n####\n#SG#\n####\n"""\n')
    level, key = choose_level(parse("--maze", str(path)))
    assert key == str(path.resolve()) and level.start == (1, 1)


def test_no_robot_builds_the_ideal_session_in_the_asked_mode():
    session = make_session(parse("--no-robot", "--mode", "human", "--seed", "3"))
    try:
        assert isinstance(session, IdealSession)
        snap = session.snapshot()
        assert snap.mode == "human" and snap.level_key == "seed:3"
    finally:
        session.close()


@pytest.mark.parametrize(("argv", "message"), [
    (["--port", "0"], "--port"),
    (["--seed", "-1", "--no-robot"], "--seed"),
    (["--maze", "no_such_level", "--no-robot"], "no_such_level"),
])
def test_bad_arguments_print_one_line_and_exit_2(capsys, argv, message):
    assert main(["play", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]


def test_play_refuses_a_host_this_machine_cannot_serve_on():
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-m", "app.cli", "play", "--no-robot", "--host", "10.255.255.1"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and "--host" in proc.stderr
