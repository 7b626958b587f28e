"""Import highway-env without letting it change the caller's process environment.

``highway_env/__init__.py`` sets ``os.environ["PYGAME_HIDE_SUPPORT_PROMPT"] = "1"`` before it
imports pygame, to hide pygame's banner. A library must leave its caller's environment as it found
it (``tests/town_gym/test_import_environ.py``), so this module imports highway-env (and with it
pygame, banner hidden) and then puts the variable back as it was. Every town_gym module that
imports highway-env imports this module first: the packages ``road``, ``vehicle``,
``road_users`` and ``towns.layouts`` in their ``__init__``, and the ``towns.opendrive`` modules
(whose package is imported by ``import town_gym`` and must stay light) on their own first line.
"""

import os

_KEY = "PYGAME_HIDE_SUPPORT_PROMPT"
_before = os.environ.get(_KEY)
import highway_env  # noqa: E402, F401  (its __init__ sets the key and imports pygame)

if _before is None:
    os.environ.pop(_KEY, None)
else:
    os.environ[_KEY] = _before
