import subprocess
import sys

import pytest

from app.cli import build_parser, main


def _cli(*args: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "app.cli", *args], capture_output=True, text=True,
                          timeout=120, **kw)


def test_help_lists_the_subcommands():
    out = _cli("--help").stdout
    assert "bench" in out


def test_unknown_bench_is_a_one_line_error():
    proc = _cli("bench", "nosuch")
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr


def test_no_command_prints_the_help_with_status_2(capsys):
    assert main([]) == 2
    assert "COMMAND" in capsys.readouterr().out


@pytest.mark.parametrize(("argv", "message"), [
    (["solve", "--bias", "bogus"], "argument --bias: invalid choice: 'bogus'"),
    (["solve", "--seed", "abc"], "argument --seed:"),
    (["solve", "--maze", "X", "--seed", "3"], "argument --seed: not allowed with argument --maze"),
    (["solve", "--no-such-flag"], "unrecognized arguments: --no-such-flag"),
    (["play", "--port", "x"], "argument --port:"),
    (["bench"], "the following arguments are required: name"),
    (["nosuch"], "argument COMMAND: invalid choice: 'nosuch'"),
])
def test_argparse_mistakes_are_one_line_naming_the_command_and_its_help(capsys, argv, message):
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    prog = "romeo-maze" if argv[0] == "nosuch" else f"romeo-maze {argv[0]}"
    assert len(err) == 1, err
    assert err[0].startswith(f"{prog}: error: ") and message in err[0]
    assert err[0].endswith(f"(see {prog} --help)")


def test_every_subparser_is_the_one_line_parser():
    from app.cli import Parser

    parser = build_parser()
    subparsers = next(a for a in parser._actions if a.dest == "command")
    assert subparsers.choices and all(isinstance(p, Parser) for p in subparsers.choices.values())


def test_a_closed_stdout_ends_quietly_with_status_141():
    """`romeo-maze … | head -1`: the reader goes away; no BrokenPipeError traceback."""
    proc = subprocess.Popen([sys.executable, "-m", "app.cli", "solve", "--maze", "06_labyrinth", "--game-only"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    proc.stdout.close()  # the reader is gone before the command prints
    err = proc.stderr.read()
    assert proc.wait(timeout=120) == 141, err
    assert err == ""
