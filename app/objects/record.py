"""An object as data: the frozen record (`ObjectSpec`) read from one file under assets/objects/.

What differs between the objects Romeo grasps is a record, not a branch on a name: its shape and
size, mass and friction, the colour it is found by, its textures, the model its tracker fits, the
hand's task that grasps it (`pose`: the 6-DOF PBVS of eq. 5-10; `cylinder`: the 5-DOF task of
eq. 11-12, free about its axis), the task's tolerances, its learned grasps per hand
(`app.objects.learned`), and the places it stands at. The simulation builds, renders and judges
any object from it (`app.robot.sim`), the grasp sequences perceive and servo it
(`app.control.grasp`). The file, TOML (every length in m, angle in rad unless the key says)::

    title = "the box"
    demo = "hand_over"                 # what `romeo-maze grasp box` does with it (a demo of the registry)
    shape = "box"                      # "box": size = extents (x, y, z); "cylinder": radius, height
    size = [0.06, 0.06, 0.12]
    mass = 0.12                        # kg
    [colour]                           # found by colour: OpenCV hue range, least saturation
    hue = [100, 135]
    saturation_min = 110
    [texture]                          # files under assets/textures: a box's six faces, a cylinder's label
    front = "box_front.png"  # …
    [grasp]
    feature = "pose"                   # the hand's task: "pose" or "cylinder"
    tolerance_mm = 3.0                 # converged when ‖t‖ < tolerance_mm and θ < tolerance_deg
    tolerance_deg = 3.0
    turn_tolerance_deg = 10.0          # a box held turned this far about z_o from a learned grasp still holds
    [[grasp.learned]]                  # one per hand and grasp; `file` under assets/grasps, or an inline [oMh]
    hand = "left"
    name = "top"
    file = "box.toml"
    finger_yaw = -1.0                  # the teacher's grip: the fingers' heading about z_t (rad)
    place = { xy = [0.33, 0.10], yaw = 0.5708 }   # where it is taught (default: its rest place)
    [place]
    rest = { xy = [0.33, 0.10], yaw = 0.5708 }    # where its demo stands it (torso frame t)
    parked = [0.72, -0.36]                        # out of the way in the grasp scene (rest's yaw)
    stowed = { xy = [0.78, -0.40], yaw = 0.0 }    # where it waits in the maze scene

>>> from app.objects import object_spec
>>> box, can = object_spec("box"), object_spec("can")
>>> box.shape, box.height, can.shape, can.radius, can.feature
('box', 0.12, 'cylinder', 0.033, 'cylinder')
>>> round(can.tolerance_m, 3), box.rest.xy
(0.007, (0.33, 0.1))
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from app.errors import UsageError
from app.objects.learned import GraspRef, parse_se3, read_toml
from app.robot.romeo import SIDES
from assets import ASSETS_DIR
from servo.vision.targets import BOX_FACES

Shape = Literal["box", "cylinder"]
Feature = Literal["pose", "cylinder"]
SHAPES: tuple[Shape, ...] = ("box", "cylinder")
FEATURES: tuple[Feature, ...] = ("pose", "cylinder")
TEXTURES_DIR = ASSETS_DIR / "textures"
DEFAULT_TOLERANCE_MM = 3.0
"""The grasp PBVS's translation tolerance of an object file that names none (mm): the paper's box's."""
DEFAULT_TOLERANCE_DEG = 3.0
"""… and its rotation tolerance (deg): the paper's, for the box and the can."""


@dataclass(frozen=True, slots=True)
class Place:
    """Where an object stands upright on the table: (x, y) of its centre in t (m), its turn about z (rad)."""

    xy: tuple[float, float]
    yaw: float = 0.0


@dataclass(frozen=True, slots=True)
class Placement:
    """An object of a scene and where it stands: its record's name, (x, y) of its centre on the
    table in t (m), its turn about z (rad)."""

    name: str
    xy: tuple[float, float]
    yaw: float = 0.0


@dataclass(frozen=True, slots=True, kw_only=True)
class ObjectSpec:
    """One graspable object (module docstring); build it with `parse_object` / `load_object`."""

    name: str
    """Its name: the file's stem, what sequences, scenes and the CLI call it."""
    title: str
    """How people read it ("the box")."""
    demo: str | None = None
    """The demo its own task runs (`romeo-maze grasp NAME`, the browser's picker, `sweep --task NAME`):
    a demo of the registry (`app.control.sequences.DEMOS`: "hand_over", "put_back"), any of which runs
    any object (`--demo`); None: no task of its own (a plug-in registers its sequence)."""
    shape: Shape
    """"box" (a cuboid, frame o at its centre, z up) or "cylinder" (z along the axis)."""
    size: tuple[float, float, float]
    """Extents along x, y, z of o (m); a cylinder's are (2r, 2r, h)."""
    mass: float
    """kg."""
    friction: float = 0.8
    """PyBullet's lateral friction coefficient."""
    hue: tuple[int, int]
    """The OpenCV hue range (0-179) it is found by (a range through 0 wraps, e.g. (172, 5))."""
    saturation_min: int
    """Least saturation (0-255) of its colour."""
    textures: Mapping[str, Path]
    """Its pictures: a box's six faces (`BOX_FACES`), a cylinder's unwrapped "label"."""
    lid_rgba: tuple[float, float, float, float] = (0.75, 0.75, 0.78, 1.0)
    """A cylinder's lids' colour (RGBA, 0-1)."""
    tracker_size: tuple[float, float, float] | None = None
    """The extents the model tracker believes (m), when not the true ones (None: `size`)."""
    feature: Feature
    """The hand's task: "pose" (eq. 5-10) or "cylinder" (eq. 11-12, free about the axis)."""
    tolerance_m: float
    """The grasp PBVS converges when ‖t‖ is below this (m) …"""
    tolerance_deg: float = DEFAULT_TOLERANCE_DEG
    """… and θ below this (deg)."""
    turn_tolerance_deg: float = 0.0
    """How far a box's hand may be turned about z_o from a learned grasp (or a symmetry of it) and
    still close on two faces (deg; below 45): the reach tries the turns within it
    (`app.control.reach.grasp_turns`); 0: the symmetries only. A cylinder's grasp takes any turn."""
    grasps: tuple[GraspRef, ...] = ()
    """Its learned grasps, per hand and name (`app.objects.learned`)."""
    rest: Place
    """Where its demo stands it (the grasp spot)."""
    parked: Place | None = None
    """Where it waits out of the way in the grasp scene (None: not in that scene unless asked)."""
    stowed: Place | None = None
    """Where it waits in the maze scene (None: not in that scene)."""
    source: Path | None = field(default=None, compare=False)
    """The file it was read from."""

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise UsageError(f"object {self.name!r}: shape must be one of {', '.join(SHAPES)}, got {self.shape!r}")
        if self.feature not in FEATURES:
            raise UsageError(f"object {self.name!r}: grasp feature must be one of {', '.join(FEATURES)}, got {self.feature!r}")
        if len(self.size) != 3 or not all(math.isfinite(s) and s > 0 for s in self.size):
            raise UsageError(f"object {self.name!r}: size must be three lengths > 0 (m), got {self.size!r}")
        for what, v in (("mass", self.mass), ("tolerance_m", self.tolerance_m), ("tolerance_deg", self.tolerance_deg)):
            if not (math.isfinite(v) and v > 0):
                raise UsageError(f"object {self.name!r}: {what} must be a finite number > 0, got {v!r}")
        if not (math.isfinite(self.turn_tolerance_deg) and 0.0 <= self.turn_tolerance_deg < 45.0):
            raise UsageError(f"object {self.name!r}: turn_tolerance_deg must be in [0, 45), got {self.turn_tolerance_deg!r}")
        needed = BOX_FACES if self.shape == "box" else ("label",)
        missing = [k for k in needed if k not in self.textures]
        if missing:
            raise UsageError(f"object {self.name!r}: textures missing for {', '.join(missing)}")

    # --- geometry -----------------------------------------------------------------------------
    @property
    def height(self) -> float:
        """Its height along z_o (m)."""
        return self.size[2]

    @property
    def radius(self) -> float:
        """A cylinder's radius (m); a box's half width along x."""
        return self.size[0] / 2

    @property
    def footprint_radius(self) -> float:
        """Radius of the circle covering its upright footprint on the table (m)."""
        return self.radius if self.shape == "cylinder" else float(np.hypot(self.size[0], self.size[1]) / 2)

    @property
    def bound_radius(self) -> float:
        """Radius of a sphere about o holding all of it (m)."""
        return float(np.hypot(self.footprint_radius, self.height / 2))

    def vision_model(self, *, believed: bool = True):
        """Its shape as `servo.vision.targets` models it (a `BoxModel` or a `CanModel`): the one its
        tracker fits (`tracker_size`, `believed`), or the true one (the simulation draws)."""
        from servo.vision.targets import BoxModel, CanModel

        size = (self.tracker_size or self.size) if believed else self.size
        return BoxModel(size=tuple(size)) if self.shape == "box" else CanModel(radius=size[0] / 2, height=size[2])

    def edges_o(self) -> list[np.ndarray]:
        """Polylines (N, 3) in o drawing its model: a box's 12 edges, a cylinder's rims and four sides."""
        a, b, c = (s / 2 for s in (self.tracker_size or self.size))
        if self.shape == "box":
            P = np.array([[x, y, z] for x in (-a, a) for y in (-b, b) for z in (-c, c)])
            pairs = [(0, 1), (2, 3), (4, 5), (6, 7), (0, 2), (1, 3), (4, 6), (5, 7), (0, 4), (1, 5), (2, 6), (3, 7)]
            return [P[[i, j]] for i, j in pairs]
        t = np.linspace(0, 2 * np.pi, 33)
        rims = [np.stack([a * np.cos(t), a * np.sin(t), np.full_like(t, z)], axis=1) for z in (-c, c)]
        sides = [np.array([[a * np.cos(q), a * np.sin(q), -c], [a * np.cos(q), a * np.sin(q), c]])
                 for q in (0, np.pi / 2, np.pi, 1.5 * np.pi)]
        return rims + sides


def _pair(value: Any, what: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in value)
    except (TypeError, ValueError):
        raise UsageError(f"{what} must be two numbers, got {value!r}") from None
    return x, y


def _place(value: Any, what: str, yaw: float = 0.0) -> Place:
    if isinstance(value, Mapping):
        return Place(_pair(value.get("xy"), f"{what}.xy"), float(value.get("yaw", yaw)))
    return Place(_pair(value, what), yaw)


def parse_object(data: Mapping[str, Any], name: str, *, source: Path | None = None) -> ObjectSpec:
    """The record of object `name` from its file's TOML table `data` (module docstring); UsageError
    naming the file and the bad key."""
    where = str(source) if source is not None else f"object {name!r}"
    try:
        shape = data["shape"]
        if shape == "cylinder":
            r, h = float(data["radius"]), float(data["height"])
            size = (2 * r, 2 * r, h)
        else:
            size = tuple(float(v) for v in data["size"])
        colour, grasp, place = data["colour"], data.get("grasp", {}), data["place"]
        textures = {k: TEXTURES_DIR / v for k, v in data["texture"].items() if isinstance(v, str)}
        refs = []
        for g in grasp.get("learned", ()):
            if g.get("hand", "left") not in SIDES:
                raise UsageError(f"{where}: a learned grasp's hand must be one of {', '.join(SIDES)}, got {g['hand']!r}")
            refs.append(GraspRef(hand=g.get("hand", "left"), name=str(g.get("name", "top")), file=g.get("file"),
                                 oMh=parse_se3(g["oMh"], f"{where} grasp.learned.oMh") if "oMh" in g else None,
                                 finger_yaw=float(g.get("finger_yaw", 0.0)),
                                 place=_place(g["place"], f"{where} grasp.learned.place") if "place" in g else None))
        rest = _place(place["rest"], f"{where} place.rest")
        tracker = data.get("tracker", {})
        tracker_size = None
        if "size" in tracker:
            tracker_size = tuple(float(v) for v in tracker["size"])
        elif "radius" in tracker:
            tracker_size = (2 * float(tracker["radius"]), 2 * float(tracker["radius"]), float(tracker["height"]))
        return ObjectSpec(
            name=name, title=str(data.get("title", f"the {name}")),
            demo=None if data.get("demo") is None else str(data["demo"]), shape=shape, size=size,
            mass=float(data["mass"]), friction=float(data.get("friction", 0.8)),
            hue=tuple(int(v) for v in colour["hue"]), saturation_min=int(colour["saturation_min"]),
            textures=textures, lid_rgba=tuple(float(v) for v in data["texture"].get("lid_rgba", (0.75, 0.75, 0.78, 1.0))),
            tracker_size=tracker_size, feature=grasp.get("feature", "pose"),
            tolerance_m=float(grasp.get("tolerance_mm", DEFAULT_TOLERANCE_MM)) / 1000.0,
            tolerance_deg=float(grasp.get("tolerance_deg", DEFAULT_TOLERANCE_DEG)),
            turn_tolerance_deg=float(grasp.get("turn_tolerance_deg", 0.0)),
            grasps=tuple(refs), rest=rest,
            parked=None if "parked" not in place else _place(place["parked"], f"{where} place.parked", rest.yaw),
            stowed=None if "stowed" not in place else _place(place["stowed"], f"{where} place.stowed"),
            source=source)
    except KeyError as exc:
        raise UsageError(f"{where}: missing key {exc}") from None
    except (TypeError, ValueError) as exc:
        raise UsageError(f"{where}: {exc}") from None


def load_object(path: Path | str) -> ObjectSpec:
    """The record of the object file `path` (its name: the file's stem)."""
    path = Path(path)
    return parse_object(read_toml(path, "an object file", f"no object file {path}"), path.stem, source=path)
