"""The control side of the application: the maze session (control thread + game engine)."""
