"""game — the augmented-reality ball-in-maze: levels, physics, auto-player, engine, overlay.

Frames (DESIGN.md): the maze frame m is the tray picture's frame o (origin at its centre, x along
the columns, y along the rows from the far edge, z into the tray); t is Romeo's torso (z up).

A game-only loop, as `game.solve.solve_level` runs it::

    from game import AutoPlayer, GameEngine, load_level, tilted_pose

    level = load_level("assets/levels/01_first_steps.toml")
    engine, player = GameEngine(level), AutoPlayer(level)
    state = engine.state()
    while state.status != "won":
        tilt = player.command(state.ball_m, state.ball_v_m)     # Tilt(about_x, about_y), rad
        engine.set_tray_pose(engine.time, tilted_pose(tilt))    # tMm, stamped (s)
        state = engine.step(1 / 15)

With the robot, `tilt_rotation(tilt)` is the desired tray rotation oRo* and the tray pose comes
from vision: tMm = tMc · cMo · oMm.
"""

from game.autoplayer import AutoPlayer as AutoPlayer
from game.autoplayer import PlayerConfig as PlayerConfig
from game.engine import EngineHandle as EngineHandle
from game.engine import GameEngine as GameEngine
from game.engine import GameEvent as GameEvent
from game.engine import GameState as GameState
from game.engine import desired_tray_pose as desired_tray_pose
from game.engine import levelled as levelled
from game.engine import tilted_pose as tilted_pose
from game.engine import tMm_FLAT as tMm_FLAT
from game.errors import GameError as GameError
from game.errors import LevelError as LevelError
from game.generator import generate_level as generate_level
from game.generator import level_to_toml as level_to_toml
from game.gravity import Tilt as Tilt
from game.gravity import gravity_from_tilt as gravity_from_tilt
from game.gravity import gravity_in_maze as gravity_in_maze
from game.gravity import tilt_for_acceleration as tilt_for_acceleration
from game.gravity import tilt_from_gravity as tilt_from_gravity
from game.gravity import tilt_rotation as tilt_rotation
from game.level import MAZE_AREA as MAZE_AREA
from game.level import LevelSpec as LevelSpec
from game.level import cell_to_maze as cell_to_maze
from game.level import load_level as load_level
from game.level import maze_to_cell as maze_to_cell
from game.level import parse_level as parse_level
from game.overlay import draw_maze as draw_maze
from game.overlay import maze_to_image as maze_to_image
from game.physics import BallPhysics as BallPhysics
from game.physics import PhysicsConfig as PhysicsConfig
from game.solve import SolveConfig as SolveConfig
from game.solve import SolveResult as SolveResult
from game.solve import solve_level as solve_level
