import json
import subprocess
import sys


def test_bench_game_reports_physics_rate_and_solve_figures():
    proc = subprocess.run(
        [sys.executable, "-m", "app.cli", "bench", "game", "--json", "--quick"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["physics_rate_hz"] >= 240 and out["physics_steps_per_s"] > 0
    assert out["solve_rate"] == 1.0 and out["levels"] == 5
    assert out["median_solve_time_s"] > 0 and out["falls_total"] >= 0
    assert out["shipped_solved"] == out["shipped_levels"] >= 5
