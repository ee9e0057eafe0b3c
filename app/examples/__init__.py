"""Runnable examples, numbered by topic; each has `main()` and runs headless in seconds.

    python -m app.examples.ex00_pbvs_free_camera
    python -m app.examples.ex01_gaze_ibvs
    python -m app.examples.ex02_maze_headless
"""
