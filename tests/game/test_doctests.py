import doctest
import importlib

import pytest

MODULES = ["game.level", "game.gravity", "game.physics", "game.engine", "game.autoplayer", "game.generator"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_hold(name):
    result = doctest.testmod(importlib.import_module(name))
    assert result.failed == 0 and result.attempted > 0
