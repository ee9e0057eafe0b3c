"""What the two hand-target trackers share: the plate template, thresholds, track and prior."""

from __future__ import annotations

import pinocchio as pin

from servo.vision.detection import Detection
from servo.vision.refine import PlateTemplate


class PlateTracker:
    """Base of `FourBlobTracker` and `ArucoTracker`: a small square plate of known texture.

    target: the plate's geometry (with `texture(size_px)` and `plate_size`, metres);
    max_rms_px: reprojection RMS (pixels) above which a pose is refused;
    min_quality: quality below which the track is lost, in [0, 1];
    dense: refine the pose by aligning the whole plate's texture (ECC, `servo.vision.refine`).
    """

    def __init__(self, target, *, max_rms_px: float, min_quality: float, dense: bool) -> None:
        self.target = target
        self.dense = dense
        self._template = PlateTemplate(target.texture(400), target.plate_size, target.plate_size)
        self.max_rms_px = max_rms_px
        self.min_quality = min_quality
        self._last: Detection | None = None
        self._prior: pin.SE3 | None = None

    def reset(self) -> None:
        """Forget the track."""
        self._last = None

    def set_prior(self, cMh: pin.SE3 | None) -> None:
        """A predicted cMh (e.g. from the arm's kinematics) for detections from scratch.

        A small planar target seen at 320×240 has two nearly equally good poses (IPPE's two
        solutions, mirror images about the line of sight); without a track the lower reprojection
        error picks one, which is wrong on a few percent of views. With a prior, the solution
        nearest to it is kept. The prior stays until replaced (None removes it).
        """
        self._prior = cMh
