"""`langrrt.plan`: run the language RRT (C++, `cpp/planner.cpp`) on an episode.

Planners: ``rrt`` (plain RRT: no guide), ``oracle`` (RRT+Oracle: the oracle's verdict as stop
probability), or any :class:`langrrt.Guide` passed as ``guide`` (a Python object whose batch
``evaluate`` steers the C++ planner). Success is the oracle's verdict on the returned path
replayed from the start.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from . import _core

PLANNERS = ("rrt", "oracle")
#: Defaults of the planner's tunables (declared as OMPL parameters on LangRRT).
DEFAULTS = _core.planner_defaults()


@dataclass
class PlanResult:
    success: bool | None  #: the oracle's verdict on the path replayed (None without a command)
    nodes: int  #: tree nodes built
    iterations: int  #: extensions attempted (valid or not)
    seconds: float  #: planning time
    stop_prob: float  #: stop probability of the returned node
    path: list  #: robot configurations (x, y, theta, opening) from the start
    moves: list  #: the moves along the path (forward, lateral, turn, gripper)
    states: list = field(repr=False)  #: world states along the path
    tree: list = field(repr=False)  #: edges (x0, y0, x1, y1) of the search tree, for drawing
    reason: str = ""  #: why the oracle is not satisfied, if it is not

    @property
    def final_state(self):
        return self.states[-1]

    def to_json(self, world: _core.World) -> dict:
        return {"success": self.success, "nodes": self.nodes, "iterations": self.iterations,
                "seconds": round(self.seconds, 4), "stop_prob": self.stop_prob,
                "path": [list(p) for p in self.path], "moves": [list(m) for m in self.moves],
                "final_state": world.state_to_json(self.final_state), "reason": self.reason}


def plan(episode: dict, planner: str = "oracle", nodes: int = 500, seed: int = 0, guide: _core.Guide | None = None,
         world: _core.World | None = None, time_limit: float = 0.0, **params) -> PlanResult:
    """Plans for `episode` (a dict with "map" and "tree"). `params` set the planner's tunables
    (step_size, voronoi_samples, gripper_toggle_probability, stop_threshold, tempering, stop_early)."""
    world = world or _core.World(episode["map"])
    tree = episode.get("tree") or ""
    if guide is not None:
        how = guide
    elif planner in PLANNERS:
        how = planner
    else:
        raise _core.InputError(f"planner: unknown planner {planner!r} (expected {', '.join(PLANNERS)}, or a guide)")
    if planner == "oracle" and not tree and guide is None:
        raise _core.InputError("planner: the oracle planner needs an episode with a command (tree)")
    r = _core.plan(world, tree, how, int(nodes), int(seed), float(time_limit),
                   {k: (str(v).lower() if isinstance(v, bool) else v) for k, v in params.items()})
    return PlanResult(success=r["success"], nodes=r["nodes"], iterations=r["iterations"], seconds=r["seconds"],
                      stop_prob=r["stop_prob"], path=r["path"], moves=r["moves"], states=r["states"],
                      tree=r["tree"], reason=r["reason"] if r["success"] is not None else "")
