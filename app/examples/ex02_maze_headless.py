"""Romeo plays the first maze level in simulation, vision in the loop, with the paper's bias.

Key concepts: the whole sequence of `app.control.maze_demo` — gaze IBVS (eq. 17-18), the grasp
calibration hMo = cMh⁻¹·cMo (eq. 13), the master/slave dual-arm PBVS (eq. 14-16) with the large
projection operator and joint-limit avoidance, the game engine thread on the tracked tray pose —
and its evaluation against the simulator's ground truth. The same as `romeo-maze solve`.
"""

from __future__ import annotations

from app.control.run import MazeRunConfig, MazeRunResult, default_level, run_maze


def main(max_sim_time_s: float = 60.0, verbose: bool = True) -> MazeRunResult:
    """Play the default level; the run's summary."""
    result = run_maze(MazeRunConfig(level=default_level(), bias="paper", max_sim_time_s=max_sim_time_s))
    if verbose:
        print(f"solved: {result.solved}  game time: {result.game_time_s} s  falls: {result.falls}")
        print(f"start pose error: {result.start_pose_error_mm:.1f} mm, {result.start_pose_error_deg:.2f}°"
              if result.start_pose_error_mm is not None else "start pose not reached")
        print(f"loop: {result.loop_hz:.0f} Hz   largest internal force: {result.max_internal_force_n:.1f} N")
    return result


if __name__ == "__main__":
    main()
