"""End to end: `romeo-maze grasp can --robot tcp://…` against a fresh `romeo-maze naoqi-sim --preset grasp`.

naoqi-sim's grasp scene is the box demo's (the box at the grasp spot, the can parked out of reach);
the run sets the can demo's scene through naoqi-sim's `RomeoMazeScene` service, as in-process.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from tests.app.naoqi.conftest import ROOT, SimServer, python_env

RATE = 2.0
"""naoqi-sim's pace (× real time): the can demo takes ~25 s of robot time, ~13 s here."""


def test_the_can_is_put_back_through_the_bridge():
    server = SimServer("--preset", "grasp", "--rate", str(RATE))
    try:
        result = subprocess.run([sys.executable, "-m", "app.cli", "grasp", "can", "--robot", server.url, "--json",
                                 "--max-time", "45"], capture_output=True, text=True, env=python_env(), cwd=ROOT,
                                timeout=120)
    finally:
        server.stop()
    assert result.returncode == 0, (result.stdout, result.stderr)
    out = json.loads(result.stdout)
    assert out["phase"] == "done" and out["failure"] is None, out
    assert out["grasped"] is None and out["put_back"] is None  # no simulator truth through the bridge
    assert out["final_error_mm"] < 7.0 and out["track_losses"] == 0
    assert 0.02 < out["arm_path_m"] < 1.0  # the believed hand's path, from the encoders
    assert "[W]" not in result.stdout + result.stderr  # qi's warnings are not the user's business


def test_the_scene_service_refuses_a_bad_place_with_its_reason(grasp_server, raw_client_of):
    scene = raw_client_of(grasp_server).session.service("RomeoMazeScene")
    with pytest.raises(RuntimeError, match="not on the table"):
        scene.placeObject("can", 3.0, 0.0, 0.0)
    with pytest.raises(RuntimeError, match="only box, can"):
        scene.placeObject("tray", 0.5, 0.0, 0.0)
    assert raw_client_of(grasp_server).angles(["NeckYaw"])  # the simulation goes on
