"""servo — a small, robot-agnostic visual-servoing library (a Pythonic ViSP).

References
----------
[Claudio16] G. Claudio, F. Spindler, F. Chaumette, "Vision-based manipulation with the humanoid
    robot Romeo", IEEE-RAS Humanoids 2016.
[Marey10] M. Marey, F. Chaumette, "A new large projection operator for the redundancy framework",
    ICRA 2010; and "New strategies for avoiding robot joint limits: application to visual servoing
    using a large projection operator", IROS 2010.
[Chaumette06] F. Chaumette, S. Hutchinson, "Visual servo control, Part I: basic approaches",
    IEEE RAM 2006.
"""

from servo.errors import ServoError as ServoError
from servo.errors import TargetLost as TargetLost
