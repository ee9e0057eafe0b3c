"""Romeo plays the maze: the control thread's sequence, once per camera frame.

The sequence of [Claudio16] §V-B, each step a phase:

1. ``gaze``: the gaze IBVS (eq. 17-18) brings the tray picture's centre to the image centre —
   its predicted position from the believed kinematics (the hands' midpoint) until the picture is
   detected, then the tracked one.
2. ``calibrate``: eq. (13), for each hand (right, then left): the gaze goes to where the believed
   kinematics put the hand's target; when the target and the picture are both seen, hMo = cMh⁻¹·cMo
   is stored (mean of a few frames).
3. ``to_start``: the dual-arm master/slave PBVS (eq. 14-16, left arm master) moves the tray from
   where it is to the level's start pose — the same position, parallel to the ground — with the
   gaze keeping the picture in view (feed-forward of the tray's motion, eq. 18). Converged within
   6 mm and 2° for a few frames.
4. ``play``: the game engine thread steps the ball on the maze registered to the tracked picture,
   with gravity from tMo = tMc(q)·cMo (vision composed with the head's believed kinematics); the
   auto-player's (or a person's) tilt gives the desired pose tMo* = tMo_start·[R(tilt) | 0]
   (about the maze's centre, `game.engine.desired_tray_pose`).
5. ``lost``: the picture is not tracked: the arms stop at once, the game pauses, the tracker
   re-detects; the previous phase resumes when the picture is seen again.
6. ``won`` → ``returning``: the tray goes back to the start pose, then ``done``.

Only images, joint encoders and the believed model are used here; never simulator truth.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, NamedTuple

import numpy as np
import pinocchio as pin

from app.control.game_thread import GameThread
from app.control.perception import MazePerception, se3_mean
from app.control.session import Mode, Phase, clamp_tilt
from app.robot.base import Frame, JointState
from app.robot.model import RomeoModel
from app.robot.romeo import ARM, CAMERA_FRAME, GAZE, SIDES, WRIST_FRAME, Side
from game.autoplayer import AutoPlayer, PlayerConfig
from game.engine import GameEngine, GameState, desired_tray_pose, levelled
from game.gravity import Tilt
from game.level import LevelSpec
from servo.features.pbvs import pose_error
from servo.gain import AdaptiveGain
from servo.law import ContinuityTerm
from servo.redundancy import JointLimits
from servo.tasks.dual_arm import master_slave_velocities, object_twist_transform
from servo.tasks.gaze import gaze_velocity
from servo.tasks.pbvs import pbvs_task
from servo.tasks.task import Task, task_velocity

SlaveScheme = Literal["master_slave", "independent"]


@dataclass(frozen=True, slots=True, kw_only=True)
class MazeDemoConfig:
    """Tuning of the maze sequence (defaults: the paper's demo at 15 frames/s)."""

    arm_gain: AdaptiveGain = AdaptiveGain(lambda_0=2.5, lambda_inf=0.6, slope_0=15.0)
    """λ(‖J⁺e‖∞) of the dual-arm PBVS (1/s): high near convergence, lower for large motions."""
    gaze_gain: AdaptiveGain = AdaptiveGain(lambda_0=2.0, lambda_inf=1.0, slope_0=10.0)
    """λ of the gaze IBVS (1/s)."""
    start_tolerance_m: float = 0.006
    """The start pose is reached when the translation error is below this (m) …"""
    start_tolerance_rad: float = np.deg2rad(2.0)
    """… and the rotation error below this (rad) …"""
    converge_frames: int = 5
    """… for this many consecutive frames."""
    gaze_tolerance: float = 0.04
    """The gaze is on its point when the normalised image error is below this (≈ 14 px)."""
    calibration_frames: int = 5
    """Frames averaged for each hand's hMo."""
    calibration_timeout_s: float = 12.0
    """A hand target not seen within this time stops the sequence (s)."""
    resume_frames: int = 2
    """Consecutive frames with the picture tracked before a lost phase resumes."""
    tilt_limit: float = 0.28
    """Largest tilt of the tray from its start pose about each axis (rad), for both players."""
    human_dead_band: float = 0.01
    """Tilts a person asks below this are taken as 0 (rad)."""
    scheme: SlaveScheme = "master_slave"
    """"master_slave" (eq. 16), or "independent": the slave servoes its own hand (eq. 9) to where
    the object's desired pose puts it, from its believed kinematics — the comparison."""
    master: Side = "left"
    """The master arm."""
    rho: float = 0.1
    """Joint-limit avoidance ρ (fraction of each joint's range where it starts)."""
    speed_fraction: float = 0.5
    """Commands are scaled into this fraction of each joint's velocity limit (0, 1]."""
    acceleration_limit: float = 4.0
    """Largest change of a joint velocity command per second (rad/s²); the whole command vector is
    scaled alike, so the master/slave coupling is kept. Stopping (target lost) is immediate."""

    def __post_init__(self) -> None:
        if self.scheme not in ("master_slave", "independent"):
            raise ValueError(f"scheme must be 'master_slave' or 'independent', got {self.scheme!r}")
        if self.master not in SIDES:
            raise ValueError(f"master must be 'left' or 'right', got {self.master!r}")
        if not 0.0 < self.speed_fraction <= 1.0:
            raise ValueError(f"speed_fraction must be in (0, 1], got {self.speed_fraction!r}")
        if not self.acceleration_limit > 0:
            raise ValueError(f"acceleration_limit must be > 0 rad/s², got {self.acceleration_limit!r}")
        if not 0.01 <= self.tilt_limit <= 0.5:
            raise ValueError(f"tilt_limit must be in [0.01, 0.5] rad, got {self.tilt_limit!r}")


class ControlOutput(NamedTuple):
    """What the control thread sends for one frame, and what made it."""

    names: tuple[str, ...]
    """The joints commanded (arms and gaze), all at once."""
    q_dot: np.ndarray
    """Their velocities (rad/s), already scaled into the velocity limits."""
    phase: Phase
    """The phase after this frame."""
    e: np.ndarray | None
    """The dual-arm PBVS error (t, θu) (6,) of this frame, None when it did not run."""
    tracked: bool
    """Whether the tray picture was tracked in this frame."""


def scale_into_limits(q_dot: np.ndarray, v_max: np.ndarray) -> np.ndarray:
    """q̇ scaled as a whole so that every |q̇_i| ≤ v_max_i: the direction (hence the task) is kept."""
    ratio = float(np.max(np.abs(q_dot) / v_max)) if q_dot.size else 0.0
    return q_dot / ratio if ratio > 1.0 else q_dot


@dataclass(slots=True)
class _Calibration:
    side_index: int = 0
    samples: list = field(default_factory=list)
    started_at: float | None = None


class MazeDemo:
    """The maze sequence's state and its per-frame step (the control thread owns one)."""

    def __init__(self, model: RomeoModel, wMh: dict[Side, pin.SE3], perception: MazePerception,
                 level: LevelSpec, config: MazeDemoConfig | None = None, *,
                 player: PlayerConfig | None = None) -> None:
        self.config = MazeDemoConfig() if config is None else config
        self.model = model
        self.data = model.create_data()
        self.wMh = {side: pin.SE3(np.asarray(wMh[side].homogeneous if isinstance(wMh[side], pin.SE3) else wMh[side]))
                    for side in SIDES}
        self.perception = perception
        self.intrinsics = perception.intrinsics
        self.names: tuple[str, ...] = ARM["left"] + ARM["right"] + GAZE
        self._arm_idx = {side: model.indices(ARM[side]) for side in SIDES}
        self._gaze_idx = model.indices(GAZE)
        self._limits = {side: JointLimits(q_min=model.q_min(ARM[side]), q_max=model.q_max(ARM[side]), rho=self.config.rho)
                        for side in SIDES}
        self._gaze_limits = JointLimits(q_min=model.q_min(GAZE), q_max=model.q_max(GAZE), rho=self.config.rho)
        self.v_max = self.config.speed_fraction * np.concatenate(
            [model.v_max(ARM["left"]), model.v_max(ARM["right"]), model.v_max(GAZE)])
        self._q_dot_prev = np.zeros(len(self.names))
        self.player_config = PlayerConfig(tilt_limit=self.config.tilt_limit) if player is None else player
        self.load_level(level)
        self.mode: Mode = "auto"
        self.human_tilt = Tilt(0.0, 0.0)
        self.paused = False
        self.phase: Phase = "gaze"
        self._resume_phase: Phase = "gaze"
        self._seen_frames = 0
        self._converged_frames = 0
        self._gaze_ok_frames = 0
        self._calib = _Calibration()
        self.hMo: dict[Side, pin.SE3] = {}
        self.tMo_start: pin.SE3 | None = None
        self.continuity = {side: ContinuityTerm(mu=4.0) for side in SIDES}
        self.game_clock = 0.0
        self.game_thread: GameThread | None = None
        self.game_state: GameState | None = None
        # what the last frame measured, for display, recording and the session
        self.stamp = 0.0
        self.tMo: pin.SE3 | None = None
        self.cMo: pin.SE3 | None = None
        self.tilt_command = Tilt(0.0, 0.0)
        self.last_e: np.ndarray | None = None
        self.start_pose_error: tuple[float, float] | None = None
        self.track_losses = 0
        self.message = "looking for the tray"
        self.failed: str | None = None
        self._last_stamp: float | None = None
        self._dt = 1.0 / 15.0

    # --- commands from outside (UI, CLI) -----------------------------------------------------
    def load_level(self, level: LevelSpec) -> None:
        """Play `level` (from the start pose, if the tray is already there)."""
        self.level = level
        self.player = AutoPlayer(level, self.player_config)
        if getattr(self, "game_thread", None) is not None:
            self.game_thread.close()
            self.game_thread = None
            self.game_state = None
        phase = getattr(self, "phase", None)
        if phase in ("play", "won", "returning", "done"):
            self._enter_play()
        elif phase == "lost" and self._resume_phase in ("play", "won", "returning", "done"):
            self._enter_play()  # a new game, which starts when the tray is tracked again
            self.phase, self._resume_phase = "lost", "play"

    def restart_game(self) -> None:
        """The ball back at the start: a new engine on the same level (phase play if calibrated)."""
        self.load_level(self.level)

    def set_human_tilt(self, about_x: float, about_y: float) -> None:
        """A person's desired tilt (rad), dead-band and clamp applied; non-finite values ignored."""
        tilt = clamp_tilt(about_x, about_y, self.config.tilt_limit, self.config.human_dead_band)
        if tilt is not None:
            self.human_tilt = tilt

    def close(self) -> None:
        """End the game thread."""
        if self.game_thread is not None:
            self.game_thread.close()
            self.game_thread = None

    # --- one frame ---------------------------------------------------------------------------
    def step(self, frame: Frame, joints: JointState) -> ControlOutput:
        """One control iteration: image + encoders → vision → features → laws → joint velocities.

        The command is scaled into the velocity limits and its change per frame into the
        acceleration limit (the whole vector alike); a lost target stops the arms at once.
        """
        out = self._step(frame, joints)
        q_dot = out.q_dot.copy()
        stop_arms = out.phase == "lost" or self.failed is not None or out.phase == "done"
        if stop_arms:
            q_dot[:14] = 0.0  # the arms stop at once
        limited = slice(14, None) if stop_arms else slice(None)
        delta = q_dot[limited] - self._q_dot_prev[limited]
        ratio = float(np.max(np.abs(delta))) / (self.config.acceleration_limit * max(self._dt, 1e-3))
        if ratio > 1.0:
            q_dot[limited] = self._q_dot_prev[limited] + delta / ratio
        self._q_dot_prev = q_dot
        return out._replace(q_dot=q_dot)

    def _step(self, frame: Frame, joints: JointState) -> ControlOutput:
        self._dt = 1.0 / 15.0 if self._last_stamp is None else max(frame.stamp - self._last_stamp, 0.0)
        self._last_stamp = self.stamp = frame.stamp
        q = self._configuration(joints)
        model, data = self.model, self.data
        model.forward(data, q)
        tMc = model.tMf(data, CAMERA_FRAME["left"])
        det = self.perception.update_tray(frame.image, frame.stamp)
        tracked = bool(det.found and det.cMo is not None)
        self.cMo = det.cMo if tracked else None
        self.tMo = tMc * det.cMo if tracked else None
        q_dot = np.zeros(len(self.names))
        e = None

        if self.phase in ("done",) or self.failed:
            return ControlOutput(self.names, q_dot, self.phase, None, tracked)

        needs_tray = self.phase in ("calibrate", "to_start", "play", "won", "returning")
        if self.phase == "lost":
            if tracked:
                self._seen_frames += 1
                if self._seen_frames >= self.config.resume_frames:
                    self.phase = self._resume_phase
                    for term in self.continuity.values():
                        term.reset()
                    self.message = f"tray found again: {self.phase}"
            else:
                self._seen_frames = 0
            if self.phase == "lost":
                # the arms stay still; the gaze looks where the believed kinematics put the tray
                q_dot[14:] = self._gaze(q, self._predicted_tray_c(tMc), None)
                return ControlOutput(self.names, scale_into_limits(q_dot, self.v_max), self.phase, None, tracked)
        elif needs_tray and not tracked:
            self._resume_phase = self.phase
            self.phase = "lost"
            self._seen_frames = 0
            self.track_losses += 1
            self.message = "tray lost: arms stopped, game paused"
            return ControlOutput(self.names, q_dot, self.phase, None, tracked)

        if self.phase == "gaze":
            point = self.cMo.translation if tracked else self._predicted_tray_c(tMc)
            q_dot[14:] = self._gaze(q, point, None)
            if tracked and self._gaze_error(point) < self.config.gaze_tolerance:
                self._gaze_ok_frames += 1
            else:
                self._gaze_ok_frames = 0
            if self._gaze_ok_frames >= 3:
                self.phase = "calibrate"
                self._calib = _Calibration(started_at=frame.stamp)
            self.message = "gaze: bringing the tray into view" if not tracked else "gaze: tray tracked"
        elif self.phase == "calibrate":
            q_dot[14:] = self._calibrate(frame, q, tMc)
        elif self.phase in ("to_start", "play", "won", "returning"):
            tMod = self._desired_pose()
            q_arms, e, v_o = self._dual_arm(q, tMod, self.tMo, frame.stamp)
            q_dot[:14] = q_arms
            V_c = self.cMo.action @ v_o
            q_dot[14:] = self._gaze(q, self.cMo.translation, V_c)
            self.last_e = e
            self._after_servo(e, frame.stamp)
        q_dot = scale_into_limits(q_dot, self.v_max) if self.config.scheme == "master_slave" else self._scale_each(q_dot)
        return ControlOutput(self.names, q_dot, self.phase, e, tracked)

    # --- phases ------------------------------------------------------------------------------
    def _calibrate(self, frame: Frame, q: np.ndarray, tMc: pin.SE3) -> np.ndarray:
        cfg, cal = self.config, self._calib
        side: Side = ("right", "left")[cal.side_index]
        other: Side = "left" if side == "right" else "right"
        cMh_pred = tMc.inverse() * self.model.tMf(self.data, WRIST_FRAME[side]) * self.wMh[side]
        cMh_other = tMc.inverse() * self.model.tMf(self.data, WRIST_FRAME[other]) * self.wMh[other]
        self.message = f"calibrating: {side} hand ({len(cal.samples)}/{cfg.calibration_frames})"
        if cMh_pred.translation[2] <= 0.05:
            self.failed = f"the {side} hand target is behind the camera"
            return np.zeros(len(GAZE))
        det = self.perception.update_hand(frame.image, frame.stamp, side, cMh_pred, cMh_other)
        point = det.cMo.translation if det.found and det.cMo is not None else cMh_pred.translation
        if det.found and det.cMo is not None and self.cMo is not None:
            cal.samples.append(det.cMo.inverse() * self.cMo)
        if len(cal.samples) >= cfg.calibration_frames:
            self.hMo[side] = se3_mean(cal.samples)
            if cal.side_index == 0:
                self._calib = _Calibration(side_index=1, started_at=frame.stamp)
            else:
                self._enter_to_start()
        elif frame.stamp - (cal.started_at or frame.stamp) > cfg.calibration_timeout_s:
            self.failed = f"the {side} hand target was not seen within {cfg.calibration_timeout_s:.0f} s"
            self.message = self.failed
        return self._gaze(q, point, None)

    def _enter_to_start(self) -> None:
        self.tMo_start = pin.SE3(levelled(self.tMo.homogeneous))
        self.phase = "to_start"
        self._converged_frames = 0
        for term in self.continuity.values():
            term.reset()
        self.message = "moving the tray to the start pose"

    def _enter_play(self) -> None:
        self.phase = "play"
        self.player.reset()
        engine = GameEngine(self.level, start_time=self.game_clock)
        self.game_thread = GameThread(engine)
        self.game_state = engine.state()
        self.message = "playing"

    def _desired_pose(self) -> pin.SE3:
        assert self.tMo_start is not None
        if self.phase != "play":
            self.tilt_command = Tilt(0.0, 0.0)
            return self.tMo_start
        if self.paused:
            return self.tMo if self.tMo is not None else self.tMo_start
        if self.mode == "human":
            self.tilt_command = self.human_tilt
        elif self.game_state is not None:
            gs = self.game_state
            self.tilt_command = self.player.command(gs.ball_m, gs.ball_v_m, gs.stamp, gs.g_m)
        return pin.SE3(desired_tray_pose(self.tMo_start.homogeneous, self.tilt_command, self.level.oMm))

    def _after_servo(self, e: np.ndarray, stamp: float) -> None:
        cfg = self.config
        t_err, r_err = float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))
        if self.phase in ("to_start", "returning"):
            ok = t_err < cfg.start_tolerance_m and r_err < cfg.start_tolerance_rad
            self._converged_frames = self._converged_frames + 1 if ok else 0
            if self._converged_frames >= cfg.converge_frames:
                if self.phase == "to_start":
                    self.start_pose_error = (t_err, r_err)
                    self._enter_play()
                else:
                    self.phase = "done"
                    self.message = "done: the tray is back at the start pose"
            return
        if self.phase == "play" and self.game_thread is not None and not self.paused:
            self.game_clock += self._dt
            tMm = self.tMo.homogeneous @ self.level.oMm  # the maze registered to the tracked picture
            self.game_state = self.game_thread.advance(self.game_clock, tMm)
            if self.game_state.status == "won":
                self.phase = "won"
                self.message = f"goal in {self.game_state.elapsed:.1f} s, {self.game_state.falls} falls"
        elif self.phase == "won":
            self.phase = "returning"
            self._converged_frames = 0

    # --- laws --------------------------------------------------------------------------------
    def _configuration(self, joints: JointState) -> np.ndarray:
        q = dict(zip(joints.names, joints.q))
        return self.model.q_from_dict(q)

    def _dual_arm(self, q: np.ndarray, tMod: pin.SE3, tMo: pin.SE3, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q̇ of both arms (14,) left then right, e (6,), the object twist v_o (6,)), eq. (14)-(16)."""
        cfg, model, data = self.config, self.model, self.data
        odMo = tMod.inverse() * tMo
        master: Side = cfg.master
        slave: Side = "right" if master == "left" else "left"
        oVw = {side: object_twist_transform(self.wMh[side], self.hMo[side]) for side in SIDES}
        wJw = {side: model.frame_jacobian(data, WRIST_FRAME[side], ARM[side], pin.LOCAL) for side in SIDES}
        q_arm = {side: q[self._arm_idx[side]] for side in SIDES}
        if cfg.scheme == "master_slave":
            cmd = master_slave_velocities(
                odMo.homogeneous, oVw[master], wJw[master], oVw[slave], wJw[slave], cfg.arm_gain,
                q_master=q_arm[master], limits_master=self._limits[master],
                q_slave=q_arm[slave], limits_slave=self._limits[slave],
                continuity=self.continuity[master], t=t, check=False,
            )
            q_dot = {master: cmd.q_dot_master, slave: cmd.q_dot_slave}
            e, v_o = cmd.e, cmd.v_o
        else:
            # The comparison: the master servoes the object (eq. 14) alone; the slave servoes its
            # own hand, eq. (9), to where the object's desired pose wants it, tMh* = tMo*·hMo⁻¹,
            # its current pose from its believed kinematics tMw(q)·wMh — no coupling of eq. (16).
            e, L = pose_error(odMo.homogeneous, check=False)
            J = L @ (oVw[master] @ wJw[master])
            q_dot = {master: task_velocity(Task(e, J), cfg.arm_gain, q=q_arm[master], limits=self._limits[master],
                                           continuity=self.continuity[master], t=t).q_dot}
            tMh = model.tMf(data, WRIST_FRAME[slave]) * self.wMh[slave]
            hdMh = (tMod * self.hMo[slave].inverse()).inverse() * tMh
            task = pbvs_task(hdMh.homogeneous, self.wMh[slave].inverse().action, wJw[slave], check=False)
            q_dot[slave] = task_velocity(task, cfg.arm_gain, q=q_arm[slave], limits=self._limits[slave],
                                         continuity=self.continuity[slave], t=t).q_dot
            v_o = oVw[master] @ wJw[master] @ q_dot[master]
        return np.concatenate([q_dot["left"], q_dot["right"]]), e, v_o

    def _gaze(self, q: np.ndarray, point_c: np.ndarray, V_c: np.ndarray | None) -> np.ndarray:
        """q̇_gaze (6,) bringing the 3-D point point_c (in c) to the image centre, eq. (17)-(18)."""
        X, Y, Z = (float(a) for a in point_c)
        if not Z > 0.05:
            return np.zeros(len(GAZE))
        cJc = self.model.frame_jacobian(self.data, CAMERA_FRAME["left"], GAZE, pin.LOCAL)
        cmd = gaze_velocity(X / Z, Y / Z, Z, 0.0, 0.0, np.eye(6), cJc, self.config.gaze_gain,
                            v_target_c=V_c, q=q[self._gaze_idx], limits=self._gaze_limits, check=False)
        return cmd.q_dot

    @staticmethod
    def _gaze_error(point_c: np.ndarray) -> float:
        return float(np.hypot(point_c[0] / point_c[2], point_c[1] / point_c[2])) if point_c[2] > 0 else np.inf

    def _predicted_tray_c(self, tMc: pin.SE3) -> np.ndarray:
        """Where the believed kinematics put the tray: midway between the wrists, in c."""
        mid_t = 0.5 * (self.model.tMf(self.data, WRIST_FRAME["left"]).translation
                       + self.model.tMf(self.data, WRIST_FRAME["right"]).translation)
        return tMc.inverse().act(mid_t)

    def _scale_each(self, q_dot: np.ndarray) -> np.ndarray:
        """Independent arms: each arm (and the gaze) saturates on its own."""
        out = q_dot.copy()
        for sl in (slice(0, 7), slice(7, 14), slice(14, None)):
            out[sl] = scale_into_limits(q_dot[sl], self.v_max[sl])
        return out
