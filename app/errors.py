"""Exceptions of the application (robot backends, demos, UI)."""


class RobotError(Exception):
    """A robot backend refused a command (unknown joint or camera, bad array, lost connection).

    The backend has stopped the robot before raising it.
    """


class UsageError(Exception):
    """A bad command-line argument or option value; printed on one line, exit status 2."""
