"""langrrt: a robot planner that follows natural-language commands (Kuo, Katz, Barbu, ICRA 2020)."""

from ._version import __version__
from ._core import Gripper, InputError, Move, State, World

__all__ = ["__version__", "Gripper", "InputError", "Move", "State", "World"]
