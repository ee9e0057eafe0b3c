"""naoqi-sim: the PyBullet Romeo served with NAOqi's API on a standalone `qi` session.

A simulation thread owns the `SimRobot` (the only thread that touches PyBullet). Each motion
cycle (60 Hz of simulated time) it runs NAOqi's joint interpolation (`interpolator`) on the
targets the services received, sends the motor velocities to the simulation, steps it
(4 physics steps), and publishes the sensor angles; every fourth cycle (15 frames/s) it renders
the subscribed cameras and publishes the images with their simulation-clock stamps. It paces
simulated time at `rate` × the wall clock (slower, never in catch-up bursts, if the machine cannot
keep up). The services (`services`) only read and write the
published `RobotState` under its lock; the one that changes the world (`RomeoMazeScene`: placing
the box, the can and the person, as a person would on the real robot's table) hands its change to
the simulation thread (`on_sim_thread`), which applies it between two motion cycles.

    with NaoqiSim(NaoqiSimConfig(port=0, rate=2.0)) as server:
        print(server.url)                  # tcp://127.0.0.1:PORT
        server.wait()                      # until close() or the simulation fails
"""

from __future__ import annotations

import math
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from app.errors import RobotError, UsageError
from app.robot.base import Frame
from app.robot.naoqi import names as nq
from app.robot.naoqi.interpolator import DEFAULT_MAX_ACCELERATION, JointInterpolator
from app.robot.naoqi.qi_support import first_line, import_qi, listen_problem, listen_reason, new_session
from app.robot.romeo import ACTIVE_JOINTS

MOTION_HZ = 60.0
"""naoqi-sim's motion cycle (Hz of simulated time; NAOqi's is 50 Hz, 60 divides the physics' 240)."""
CAMERA_HZ = 15.0
"""Camera frames per simulated second (Romeo's eye cameras in the paper's demo)."""
HAND_TORQUE = 0.5
"""The torque field of the hands' getLimits (N·m; informative)."""
SCENE_CHANGE_TIMEOUT_S = 1.5
"""A scene change the simulation thread has not applied within this (wall s) is refused."""


@dataclass(frozen=True, slots=True, kw_only=True)
class NaoqiSimConfig:
    """What naoqi-sim serves and how."""

    host: str = "127.0.0.1"
    """Address to listen on (loopback by default; anything else exposes the robot to the network)."""
    port: int = 9559
    """TCP port (NAOqi's 9559; 0: any free port, printed when ready)."""
    preset: Literal["maze", "grasp"] = "maze"
    """The scene: the tray held in both hands ("maze") or arms free before the table ("grasp")."""
    rate: float = 1.0
    """Simulated seconds per wall-clock second (0.1 … 50); the simulation runs slower if it cannot keep up."""
    seed: int = 0
    """Seed of the image and encoder noise."""
    image_noise_std: float = 1.0
    """Image noise (grey levels, std; 0 … 50), as `romeo-maze solve`'s simulation."""
    encoder_noise_std: float = 0.0002
    """Joint encoder noise (rad, std; 0 … 0.05), as `romeo-maze solve`'s simulation."""
    max_acceleration: float = DEFAULT_MAX_ACCELERATION
    """a_max of the joint interpolation (rad/s², > 0)."""
    one_fraction: bool = False
    """setAngles accepts only one fractionMaxSpeed float, as NAOqi documents it (no per-joint list)."""

    def __post_init__(self) -> None:
        if not (isinstance(self.port, int) and 0 <= self.port < 65536):
            raise UsageError(f"--port must be in [0, 65535], got {self.port!r}")
        if self.preset not in ("maze", "grasp"):
            raise UsageError(f"--preset must be maze or grasp, got {self.preset!r}")
        if not (math.isfinite(self.rate) and 0.1 <= self.rate <= 50.0):
            raise UsageError(f"--rate must be in [0.1, 50] (× real time), got {self.rate!r}")
        if not 0 <= self.seed < 2**31:
            raise UsageError(f"--seed must be in [0, 2^31), got {self.seed!r}")
        if not (math.isfinite(self.max_acceleration) and self.max_acceleration > 0):
            raise UsageError(f"--max-acceleration must be > 0 rad/s², got {self.max_acceleration!r}")
        if not (math.isfinite(self.image_noise_std) and 0 <= self.image_noise_std <= 50):
            raise UsageError(f"--image-noise must be in [0, 50] grey levels, got {self.image_noise_std!r}")
        if not (math.isfinite(self.encoder_noise_std) and 0 <= self.encoder_noise_std <= 0.05):
            raise UsageError(f"--encoder-noise must be in [0, 0.05] rad, got {self.encoder_noise_std!r}")


class RobotState:
    """What the services see of the robot: published angles and images, received targets (locked)."""

    def __init__(self, *, q0: dict[str, float], limits: dict[str, tuple[float, float, float]],
                 max_acceleration: float, camera_names: dict[int, str], hand0: float) -> None:
        self.lock = threading.Lock()
        self.limits = {n: (*limits[n], 0.0) for n in ACTIVE_JOINTS}  # [min, max, v_max, torque]
        for hand in nq.HAND_JOINT.values():
            self.limits[hand] = (0.0, 1.0, 1.0 / nq.HAND_FRACTION, HAND_TORQUE)
        self.camera_names = camera_names
        q = np.array([q0[n] for n in ACTIVE_JOINTS])
        self.interpolator = JointInterpolator(q, v_max=np.array([limits[n][2] for n in ACTIVE_JOINTS]),
                                              a_max=max_acceleration)
        self._index = {n: i for i, n in enumerate(ACTIVE_JOINTS)}
        self.sensor: dict[str, float] = {**q0, **{h: hand0 for h in nq.HAND_JOINT.values()}}
        self.commanded: dict[str, float] = dict(self.sensor)
        self.stiffness: dict[str, float] = dict.fromkeys(nq.ALL_NAMES, 0.0)
        self.stamp = 0.0
        self.hands_changed = False
        self.subscriptions: dict[int, int] = dict.fromkeys(camera_names, 0)
        self._images: dict[int, Frame] = {}
        self._image_ready = threading.Condition(self.lock)

    def set_angles(self, joints: tuple[str, ...], targets: np.ndarray, fractions: np.ndarray) -> None:
        with self.lock:
            arm = [(self._index[n], t, f) for n, t, f in zip(joints, targets, fractions) if n in self._index]
            for n, t in zip(joints, targets):
                if n not in self._index and self.stiffness[n] > 0:  # a hand
                    self.commanded[n] = float(np.clip(t, 0.0, 1.0))
                    self.hands_changed = True
            if arm:
                index = [i for i, _, _ in arm]
                lo = np.array([self.limits[ACTIVE_JOINTS[i]][0] for i in index])
                hi = np.array([self.limits[ACTIVE_JOINTS[i]][1] for i in index])
                self.interpolator.set_targets(index, np.clip([t for _, t, _ in arm], lo, hi), np.array([f for _, _, f in arm]))

    def set_stiffnesses(self, joints: tuple[str, ...], values: np.ndarray) -> None:
        with self.lock:
            for n, v in zip(joints, values):
                self.stiffness[n] = float(v)
                if n in self._index:
                    self.interpolator.stiffness[self._index[n]] = float(v)

    def subscribe(self, camera: int, delta: int) -> None:
        with self.lock:
            self.subscriptions[camera] = max(0, self.subscriptions[camera] + delta)

    def publish_image(self, camera: int, frame: Frame) -> None:
        with self.lock:
            self._images[camera] = frame
            self._image_ready.notify_all()

    def latest_image(self, camera: int, timeout: float = 1.0) -> Frame:
        """The camera's latest image, however old (NAOqi's getImageRemote); the cameras are rendered
        once at start, and then every frame while subscribed."""
        with self.lock:
            if camera not in self._images and not self._image_ready.wait_for(lambda: camera in self._images, timeout):
                raise ValueError(f"camera {camera} gave no image within {timeout} s")
            return self._images[camera]


class NaoqiSim:
    """The served simulation (see the module docstring); `close()` stops it, usable in `with`."""

    def __init__(self, config: NaoqiSimConfig) -> None:
        qi = import_qi()  # before pinocchio (see app/__init__.py)
        self.config = config
        self.session = new_session(qi)
        where = f"tcp://{config.host}:{config.port}"
        problem = listen_problem(config.host, config.port)  # first: refused before the simulation is built
        if problem is not None:
            raise UsageError(f"cannot listen on {where}: {problem}")
        try:
            self.session.listenStandalone(where)
        except RuntimeError as exc:
            raise UsageError(f"cannot listen on {where}: {listen_reason(exc)}") from None
        try:
            self._build()
        except BaseException:
            self.session.close()
            raise
        endpoints = [e for e in self.session.endpoints() if e.startswith("tcp://")]
        self.url = endpoints[0] if endpoints else f"tcp://{config.host}:{config.port}"
        self._thread = threading.Thread(target=self._run, name="naoqi-sim", daemon=True)
        self._thread.start()

    def _build(self) -> None:
        """The simulation, the published state and the services."""
        from app.robot.naoqi.services import SimMotion, SimScene, SimVideo
        from app.robot.sim.backend import SimConfig, SimRobot

        config = self.config
        self.sim = SimRobot(SimConfig(camera_hz=MOTION_HZ, preset=config.preset, seed=config.seed,
                                      image_noise_std=config.image_noise_std,
                                      encoder_noise_std=config.encoder_noise_std))
        cameras = {index: name for name, index in nq.DEFAULT_CAMERA_INDEX.items()}
        q0 = dict(zip(ACTIVE_JOINTS, self.sim.joint_state(ACTIVE_JOINTS).q))
        lo, hi = self.sim.position_limits(ACTIVE_JOINTS)
        v_max = self.sim.velocity_limits(ACTIVE_JOINTS)
        limits = {n: (float(lo[i]), float(hi[i]), float(v_max[i])) for i, n in enumerate(ACTIVE_JOINTS)}
        self.state = RobotState(q0=q0, limits=limits, max_acceleration=config.max_acceleration, camera_names=cameras,
                                hand0=nq.HAND_CLOSED if config.preset == "maze" else nq.HAND_OPEN)
        self._stop = threading.Event()
        self._changes: queue.SimpleQueue = queue.SimpleQueue()  # (change, outcome, done) for the sim thread
        self.error: BaseException | None = None
        for index, camera in cameras.items():  # an image from the start: getImageRemote never waits
            frame = self.sim.image(camera)
            self.state.publish_image(index, frame._replace(index=0))
        self.session.registerService("ALMotion", SimMotion(self.state, one_fraction=config.one_fraction))
        self.session.registerService("ALVideoDevice", SimVideo(self.state))
        self.session.registerService(nq.SCENE_SERVICE, SimScene(self.on_sim_thread))

    def on_sim_thread(self, change: Callable[[object], object]):
        """change(sim) run by the simulation thread between two motion cycles; its result, or its
        exception raised here (ValueError if not applied within `SCENE_CHANGE_TIMEOUT_S`)."""
        done = threading.Event()
        outcome: list = []
        self._changes.put((change, outcome, done))
        if not done.wait(SCENE_CHANGE_TIMEOUT_S):
            raise ValueError(f"the simulation did not apply the change within {SCENE_CHANGE_TIMEOUT_S} s")
        value, error = outcome[0]
        if error is not None:
            raise error
        return value

    def _apply_changes(self) -> None:
        while True:
            try:
                change, outcome, done = self._changes.get_nowait()
            except queue.Empty:
                return
            try:
                outcome.append((change(self.sim), None))
            except Exception as exc:  # a refused place: the client gets its reason, the simulation goes on
                outcome.append((None, ValueError(first_line(exc))))
            done.set()

    # ------------------------------------------------------------------ the simulation thread
    def _render_subscribed(self) -> None:
        for index, camera in self.state.camera_names.items():
            if self.state.subscriptions[index] > 0:
                frame = self.sim.image(camera)
                self.state.publish_image(index, frame._replace(index=int(round(frame.stamp * CAMERA_HZ))))

    def _run(self) -> None:
        dt = 1.0 / MOTION_HZ
        per_image = int(round(MOTION_HZ / CAMERA_HZ))
        wall0 = time.perf_counter()
        tick = 0
        try:
            while not self._stop.is_set():
                self._apply_changes()
                with self.state.lock:
                    q = np.array([self.state.sensor[n] for n in ACTIVE_JOINTS])
                    v = self.state.interpolator.tick(q, dt)
                    commanded = self.state.interpolator.command.copy()
                    hands = ({side: self.state.commanded[j] for side, j in nq.HAND_JOINT.items()}
                             if self.state.hands_changed else None)
                    self.state.hands_changed = False
                self.sim.set_joint_velocities(ACTIVE_JOINTS, v)
                if hands is not None:
                    for side, angle in hands.items():
                        self.sim.set_hand(side, angle < 0.5)
                self.sim.step_frame()
                tick += 1
                js = self.sim.joint_state(ACTIVE_JOINTS)
                with self.state.lock:
                    self.state.sensor.update(zip(ACTIVE_JOINTS, map(float, js.q)))
                    self.state.commanded.update(zip(ACTIVE_JOINTS, map(float, commanded)))
                    for hand in nq.HAND_JOINT.values():
                        self.state.sensor[hand] = self.state.commanded[hand]
                    self.state.stamp = js.stamp
                if tick % per_image == 0:
                    self._render_subscribed()
                ahead = wall0 + self.sim.time() / self.config.rate - time.perf_counter()
                if ahead > 0:
                    time.sleep(ahead)
                elif ahead < -dt:  # behind (an overloaded machine): run slower, never in bursts
                    wall0 -= ahead
        except BaseException as exc:  # reported by wait(); the robot is stopped in close()
            self.error = exc
            self._stop.set()

    # ------------------------------------------------------------------ life cycle
    def wait(self, timeout: float | None = None) -> bool:
        """Block until close() or a simulation failure (or `timeout` s); True if stopped."""
        return self._stop.wait(timeout)

    def close(self) -> None:
        """Stop the simulation thread, the session and the simulation (twice is harmless)."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5.0)
        try:
            self.session.close()
        except RuntimeError:
            pass
        self.sim.shutdown()

    def __enter__(self) -> NaoqiSim:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def check_failure(server: NaoqiSim) -> None:
    """RobotError if the simulation thread failed."""
    if server.error is not None:
        raise RobotError(f"naoqi-sim: the simulation stopped: {first_line(server.error)}")
