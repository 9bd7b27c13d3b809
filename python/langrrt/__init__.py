"""langrrt: a robot planner that follows natural-language commands (Kuo, Katz, Barbu, ICRA 2020)."""

from ._core import Gripper, Guide, InputError, Move, Oracle, State, World
from ._version import __version__
from .planning.plan import PlanResult, plan

__all__ = ["__version__", "Gripper", "Guide", "InputError", "Move", "Oracle", "PlanResult", "State", "World", "plan"]
