"""Tasks: features stacked into (e, J), closed by the law with secondary tasks.

- `pbvs_task(hdMh, hVw, wJw)`, `arm_velocity(...)`: one arm's PBVS, eq. (9) of [Claudio16].
- `cylinder_task(...)`, `cylinder_velocity(...)`: 5-DOF, eq. (11)-(12).
- `master_slave_velocities(...)`: two arms holding one object, eq. (13)-(16).
- `gaze_task(...)`, `gaze_velocity(...)`: head IBVS with feed-forward, eq. (17)-(18).
- `task_velocity(task, gain, ...)`: the shared solver (law + LPO + joint-limit avoidance).
"""

from servo.tasks.cylinder import cylinder_task as cylinder_task
from servo.tasks.cylinder import cylinder_velocity as cylinder_velocity
from servo.tasks.dual_arm import DualArmCommand as DualArmCommand
from servo.tasks.dual_arm import master_slave_velocities as master_slave_velocities
from servo.tasks.dual_arm import object_twist_transform as object_twist_transform
from servo.tasks.gaze import gaze_task as gaze_task
from servo.tasks.gaze import gaze_velocity as gaze_velocity
from servo.tasks.gaze import target_twist_in_camera as target_twist_in_camera
from servo.tasks.pbvs import arm_velocity as arm_velocity
from servo.tasks.pbvs import pbvs_task as pbvs_task
from servo.tasks.task import Command as Command
from servo.tasks.task import Task as Task
from servo.tasks.task import task_velocity as task_velocity
