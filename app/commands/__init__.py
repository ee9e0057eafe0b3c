"""One module per CLI subcommand; each has `add_parser(subparsers)` and `run(args) -> int`.

The helpers the commands share: `seed`, the argument type of every seed flag, and `naming_flags`,
which turns the user errors of the configs built from the flags into errors that name the flags.
"""

from __future__ import annotations

import argparse
import re
from collections.abc import Iterator, Mapping
from contextlib import contextmanager

from app.errors import UsageError
from game.errors import GameError

#: Seeds are 31-bit: NumPy's generators take non-negative integers, PyBullet and the UI take int32.
SEED_LIMIT = 2**31


def seed(text: str) -> int:
    """The argparse type of a seed flag: an integer in [0, 2^31) (refused in one line before any run)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer in [0, 2^31), got {text!r}") from None
    if not 0 <= value < SEED_LIMIT:
        raise argparse.ArgumentTypeError(f"must be in [0, 2^31), got {value}")
    return value


@contextmanager
def naming_flags(flags: Mapping[str, str]) -> Iterator[None]:
    """Re-raise the user errors of the configs built in the block as UsageErrors naming the flags.

    flags: a config field (or function parameter) → the flag that sets it (`{"lag": "--lag"}`);
    each field named in the message as a whole word becomes its flag, so `scene_rate_hz must be in
    [0.5, 30] Hz` reads `--scene-hz must be in [0.5, 30] Hz`. The configs keep their own messages
    (they are used without the command line too); this is the one place that maps them to flags.
    """
    try:
        yield
    except (UsageError, GameError) as exc:
        text = str(exc)
        for field, flag in flags.items():
            text = re.sub(rf"(?<![\w-]){re.escape(field)}(?![\w-])", flag, text)
        raise UsageError(text) from None
