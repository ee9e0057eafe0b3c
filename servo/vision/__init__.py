"""servo.vision — what the eye camera sees: hand targets, the tray picture, box, can, colour, faces.

Every detector/tracker follows one protocol (`Tracker`): `update(image, intrinsics, stamp) ->
Detection` and `reset()`. It detects from scratch when it has no track, tracks frame to frame
otherwise, and says `found=False, status="lost"` on the very frame its quality measure drops; a
failed detection is `status="not_found"`, never a guessed pose. `Detection.cMo` is the target's
pose in the camera's optical frame c (pinocchio SE3). Images are BGR (H, W, 3) or gray (H, W)
uint8 of the intrinsics' size; anything else raises `ServoError`.

    from servo.vision import PlanarTracker, FourBlobTracker
    tray = PlanarTracker(cv2.imread(str(ASSETS_DIR / "textures" / "tray_picture.png")))
    for stamp, image in frames:
        det = tray.update(image, intrinsics, stamp)
        if det.found:
            cMo = det.cMo                      # o: the picture's centre, z into the tray
        elif det.lost:
            ...                                # re-detected automatically on the next frames

Modules: `targets` (geometry and textures), `textures` (the shipped PNGs), `detection`
(Detection, Tracker, image checks), `pose` (PnP + LM), `edges` (sub-pixel quad corners),
`refine` (ECC alignment of a plate), `blobs` (4-blob target), `fiducial` (ArUco), `planar` (tray
picture), `table` (the table mat), `model_based` (box, can), `template` (the tracking step they
share), `colour`, `face`, `render` (synthetic views with truth).

References
----------
[Claudio16] G. Claudio, F. Spindler, F. Chaumette, "Vision-based manipulation with the humanoid
    robot Romeo", Humanoids 2016 (§ III: the targets and trackers this reproduces).
[Collins14] T. Collins, A. Bartoli, "Infinitesimal plane-based pose estimation", IJCV 2014 (IPPE).
[Evangelidis08] G. Evangelidis, E. Psarakis, "Parametric image alignment using enhanced
    correlation coefficient maximization", PAMI 2008 (ECC).
[Morel09] J.-M. Morel, G. Yu, "ASIFT: a new framework for fully affine invariant image
    comparison", SIAM J. Imaging Sciences 2009 (simulated tilts of the references).
"""

from servo.vision.blobs import FourBlobTracker as FourBlobTracker
from servo.vision.colour import ColourBlobDetector as ColourBlobDetector
from servo.vision.detection import Detection as Detection
from servo.vision.detection import Tracker as Tracker
from servo.vision.detection import check_image as check_image
from servo.vision.face import FaceDetector as FaceDetector
from servo.vision.fiducial import ArucoTracker as ArucoTracker
from servo.vision.model_based import ModelTracker as ModelTracker
from servo.vision.model_based import axis_c as axis_c
from servo.vision.planar import PlanarTracker as PlanarTracker
from servo.vision.pose import pose_error as pose_error
from servo.vision.pose import solve_pnp as solve_pnp
from servo.vision.targets import ArucoTarget as ArucoTarget
from servo.vision.targets import BoxModel as BoxModel
from servo.vision.targets import CanModel as CanModel
from servo.vision.targets import FourBlobTarget as FourBlobTarget
from servo.vision.targets import PlanarPicture as PlanarPicture
from servo.vision.targets import hand_target as hand_target
