"""The browser UI of the maze game (viser): 3-D scene, Romeo's eye view, live plots, controls.

    session = IdealSession(level, "first_steps").start()     # or the robot session
    app = MazeApp(session, host="127.0.0.1", port=8080)       # app.url: open it in a browser
    ...
    app.stop(); session.close()

Modules: `server` (MazeApp: the viser server and its display thread), `scene` (the 3-D view),
`panels` (GUI controls, validation), `plots` (uPlot rolling plots), `controls` (the person's tilt
input: hold buttons, keys, sliders, dead-band and clamp), `best_times` (the local best-time file).
"""

from app.ui.best_times import BestTimes as BestTimes
from app.ui.controls import ControlConfig as ControlConfig
from app.ui.controls import TiltInput as TiltInput
