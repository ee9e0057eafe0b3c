import subprocess
import sys


def test_help_lists_the_subcommands():
    out = subprocess.run(
        [sys.executable, "-m", "app.cli", "--help"], capture_output=True, text=True, check=True
    ).stdout
    assert "bench" in out


def test_unknown_bench_is_a_one_line_error():
    proc = subprocess.run(
        [sys.executable, "-m", "app.cli", "bench", "nosuch"], capture_output=True, text=True
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
