"""End to end: `romeo-maze solve --robot tcp://…` against `romeo-maze naoqi-sim`, both subprocesses."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from tests.app.naoqi.conftest import ROOT, SimServer, python_env

RATE = 1.0
"""naoqi-sim's pace (× real time): the default level takes ~20 s of robot time, ~20 s here. The
controller keeps wall-clock time against it, so on a loaded machine it sees fewer frames per
robot second and needs more robot time: --max-time leaves room for that. At 2× real time the
run failed twice in the clean-clone suite at a08e455 (124-142 s in the suite, ~10 s
alone): the simulation and the controller at twice the pace beside three busy workers."""


@pytest.mark.long(40)
def test_the_default_level_is_solved_through_the_bridge_with_the_paper_bias():
    server = SimServer("--preset", "maze", "--rate", str(RATE))
    try:
        result = subprocess.run([sys.executable, "-m", "app.cli", "solve", "--robot", server.url, "--bias", "paper",
                                 "--json", "--max-time", "150"], capture_output=True, text=True, env=python_env(),
                                cwd=ROOT, timeout=600)  # a failure's bound: 240 s ran out at load 20
    finally:
        server.stop()
    assert server.proc.returncode == 0, server.err[-2000:]  # naoqi-sim stops cleanly on SIGTERM
    assert result.returncode == 0, (result.stderr[-2000:], result.stdout[-2000:])  # the run's JSON says why
    out = json.loads(result.stdout)
    assert out["solved"] and out["phase"] == "done" and out["failure"] is None
    assert out["robot"] == server.url
    assert out["max_internal_force_n"] is None  # no simulator truth through the bridge
    assert out["start_pose_error_mm"] < 5.0 and out["start_pose_error_deg"] < 2.0
    # The bridge never sends a target outside the limits, but NAOqi's trapezoid reaches a target
    # near a limit with a little overshoot (seen once: −0.56 mrad)
    assert out["min_joint_limit_margin_rad"] > -0.005
