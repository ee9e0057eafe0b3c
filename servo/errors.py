"""Exceptions of the visual-servoing library.

`ServoError` is a `ValueError`: bad shapes, non-finite values, a matrix that is not a rigid
transform. `TargetLost` is raised (or returned as a status) by vision when a tracker has lost
its target.
"""


class ServoError(ValueError):
    """Bad input to a servoing or vision function; the message names the value and what is accepted."""


class TargetLost(RuntimeError):
    """A tracker lost its target (its quality measure fell below its threshold)."""
