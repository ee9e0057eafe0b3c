"""The maze sequence's state machine on the simulated robot (short runs)."""

import numpy as np
import pinocchio as pin

from app.control.maze_demo import MazeDemo
from app.control.perception import MazePerception
from app.control.run import JointHistory, default_level
from app.robot.romeo import SIDES
from app.robot.sim.backend import SimConfig, SimRobot


def _frames(sim, demo, history, n, *, covered=False):
    out = None
    for _ in range(n):
        sim.step_frame()
        frame = sim.image("left_eye")
        if covered:
            frame = frame._replace(image=np.full_like(frame.image, 40))
        history.add(sim.joint_state(demo.model.joint_names))
        out = demo.step(frame, history.at(frame.stamp))
        sim.set_joint_velocities(out.names, out.q_dot)
    return out


def test_a_restart_while_the_tray_is_lost_plays_a_new_game_once_it_is_seen_again():
    sim = SimRobot(SimConfig(latency_frames=1))
    try:
        model = sim.model()
        demo = MazeDemo(model, {s: pin.SE3(sim.hand_target_pose(s)) for s in SIDES},
                        MazePerception(sim.intrinsics("left_eye")), default_level())
        history = JointHistory()
        for _ in range(120):
            if _frames(sim, demo, history, 1).phase == "play":
                break
        assert demo.phase == "play"
        _frames(sim, demo, history, 20)
        out = _frames(sim, demo, history, 3, covered=True)
        assert out.phase == "lost" and not np.any(out.q_dot[:14])  # the arms stop at once
        demo.restart_game()
        _frames(sim, demo, history, 5)
        assert demo.phase == "play" and demo.game_thread is not None
        before = demo.game_state.stamp
        _frames(sim, demo, history, 10)
        assert demo.game_state.stamp > before  # the new game runs
    finally:
        demo.close()
        sim.shutdown()
