"""warp-regail: ReGAIL characters, physics kernels and learner on NVIDIA Warp."""

import os as _os

# In a source checkout (python train.py, pytest from the repo root) this directory shadows the
# installed package, and kernels/ and characters/ sit beside it rather than inside: find them there,
# as setup.py's package_dir does for an install.
_checkout = _os.path.dirname(_os.path.dirname(_os.path.abspath(__file__)))
if not _os.path.isdir(_os.path.join(__path__[0], "kernels")) and _os.path.isdir(_os.path.join(_checkout, "kernels")):
    __path__.append(_checkout)

from .assets.character import Character
from .assets.reader import load_character
from .errors import CharacterError, InputError

__all__ = ["Character", "CharacterError", "Env", "InputError", "Simulator", "load_character"]


def __getattr__(name: str):
    # The device parts load on first use: reading a character or clip needs no kernels.
    if name == "Simulator":
        from .sim.simulator import Simulator

        return Simulator
    if name == "Env":
        from .task.env import Env

        return Env
    raise AttributeError(f"module 'warp_regail' has no attribute {name!r}")
