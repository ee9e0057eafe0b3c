"""Visual features: each a pure function returning `Feature(e, L)`.

- `pose_error(cdMc)`: PBVS, e = (t, θu) of cdMc, eq. (7)-(8) of [Claudio16].
- `cylinder_error(cdMc)`: 5-DOF, e = (t, z × z_d), eq. (11)-(12).
- `point_interaction(x, y, Z)`, `point_error(x, y, x_d, y_d, Z)`: image point, eq. (19).

L maps the twist (v, ω) of the controlled frame, expressed in that frame, to ė.
"""

from servo.features.cylinder import cylinder_error as cylinder_error
from servo.features.feature import Feature as Feature
from servo.features.pbvs import pose_error as pose_error
from servo.features.pbvs import thetau_interaction as thetau_interaction
from servo.features.point import point_error as point_error
from servo.features.point import point_interaction as point_interaction
