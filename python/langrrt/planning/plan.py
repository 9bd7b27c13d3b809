"""`langrrt.plan`: run the language RRT (C++, `cpp/planner/planner.cpp`) on an episode.

Planners: ``rrt`` (plain RRT: no guide), ``oracle`` (RRT+Oracle: the oracle's verdict as stop
probability), ``ours`` (the compositional network as guide), ``bow`` (the BoW baseline as guide),
``rnn`` (RNN-Only: the compositional network driving greedily, no planner), or any
:class:`langrrt.Guide` passed as ``guide`` (a Python object whose batch ``evaluate`` steers the
C++ planner). ``model`` is a folder written by ``langrrt train`` (default: the shipped model). Success is the oracle's verdict on the returned path
replayed from the start.

What is planned is the episode's command (``command``, parsed here, to plan a sentence of one's own on
the episode's map; else the episode's own): see :func:`resolve_command`. An episode whose command
and tree disagree is refused, never planned by its stale tree.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

from .. import _core
from .defaults import DEFAULT_NODES, DEFAULTS, GUIDE_PATHS, LEARNED, PLANNERS, default_model  # noqa: F401 (re-exported)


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
    #: what ended the search: "nodes" (the budget), "seconds" (the time budget ran out first), "solved"
    #: (stop_early), "iterations" (the cap: most moves invalid); RNN-Only: "solved", "seconds", "steps"
    #: (its step limit) or "blocked" (a move the world refused)
    stopped_by: str = "nodes"
    first_success_nodes: int | None = None  #: nodes built when the tree first held a node completing the command (None: never, or no command)
    success_at: list = field(default_factory=list)  #: per budget asked for: would the path returned from the first b nodes have succeeded
    guide: str = ""  #: how the network guided: "torchscript" or "python" ("" without a network)
    node_stops: list = field(default_factory=list, repr=False)  #: with record_nodes: every node's stop probability, in the order built
    node_completes: list = field(default_factory=list, repr=False)  #: with record_nodes: whether the oracle says each node completes the command
    command: str | None = None  #: the command planned, in words (None: a tree alone, or no command)
    command_tree: str = ""  #: the tree planned (an s-expression; "" without a command)
    substitutions: list = field(default_factory=list)  #: the parse's substitutions (langrrt.language.Substitution)
    parsed: bool = False  #: whether the tree was parsed from the command here (command=, or an episode with no tree)

    @property
    def path_length(self) -> float:
        """The robot's distance travelled along the path, in m."""
        return path_length(self.path)

    @property
    def final_state(self):
        return self.states[-1]

    def to_json(self, world: _core.World) -> dict:
        return {"success": self.success, "nodes": self.nodes, "iterations": self.iterations,
                "seconds": round(self.seconds, 4), "stopped_by": self.stopped_by, "stop_prob": self.stop_prob,
                "path": [list(p) for p in self.path], "moves": [list(m) for m in self.moves],
                "final_state": world.state_to_json(self.final_state), "reason": self.reason,
                "first_success_nodes": self.first_success_nodes, "guide": self.guide or None,
                "command": self.command, "tree": self.command_tree or None} | (
                    # How the words were read, where they were read here (langrrt-plan reads none).
                    {"substitutions": [s.to_json() for s in self.substitutions]} if self.parsed else {})


@dataclass(frozen=True)
class Command:
    """What a plan carries out: the command in words (None: a tree alone, or none), the tree
    planned ("" for none), the parse's substitutions, and whether the tree was parsed from the
    words here (a command given, or an episode with a command and no tree) or read from the episode."""

    text: str | None
    tree: str
    substitutions: tuple = ()
    parsed: bool = False


@functools.lru_cache(maxsize=4096)
def _parse(text: str):
    """The parse of a command (cached: eval plans each episode's command once per planner)."""
    from ..language.parser import parse

    return parse(text)


def _canonical_tree(tree: str) -> str:
    """A tree as the parser writes it, so that spacing alone is no disagreement."""
    from ..language.tree import parse_sexpr

    try:
        return str(parse_sexpr(tree))
    except ValueError:
        return " ".join(tree.split())  # (a malformed tree: the oracle names what is wrong with it)


def resolve_command(episode: dict, command: str | None = None) -> Command:
    """The command to plan on `episode`'s map. `command` (words): parsed, and the episode's own
    command and tree set aside. Else the episode's: its command parsed and its tree checked
    against the parse (a file whose command was edited and whose tree was not is refused, naming
    both: planning the old tree would report a wrong answer as right); a command with no tree is
    parsed; a tree with no command is planned as it is. InputError naming what is wrong."""
    from ..language.parser import ParseError

    if command is not None:
        if not isinstance(command, str):
            raise _core.InputError(f"command: expected text, got {type(command).__name__}")
        try:
            p = _parse(command)
        except ParseError as e:
            raise _core.InputError(f"command: {str(e).removeprefix('command: ')}") from None
        return Command(command, str(p.tree), tuple(p.substitutions), parsed=True)
    text, tree = episode.get("command"), episode.get("tree") or ""
    if not isinstance(tree, str):
        raise _core.InputError(f"tree: expected an s-expression, got {type(tree).__name__}")
    if text is None or text == "":
        return Command(None, tree)
    if not isinstance(text, str):
        raise _core.InputError(f"command: expected text, got {type(text).__name__}")
    try:
        p = _parse(text)
    except ParseError as e:
        why = str(e).removeprefix("command: ")
        raise _core.InputError(f"command: {text!r} does not parse ({why}), so its tree cannot be checked against it: "
                               "correct the command, or plan another command") from None
    parsed = str(p.tree)
    if not tree:
        return Command(text, parsed, tuple(p.substitutions), parsed=True)
    if _canonical_tree(tree) != parsed:
        raise _core.InputError(f"command and tree disagree: {text!r} parses to {parsed}, the tree is {tree} "
                               "(correct one of them, drop the tree to plan the command, or plan another command)")
    return Command(text, parsed, tuple(p.substitutions))


def path_length(path) -> float:
    """The distance travelled along a path of (x, y, ...) configurations, in m."""
    return sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(path, path[1:]))


def load_cached(folder: str):
    """A trained network, loaded once per process (models.loading.load_cached)."""
    from ..models.loading import load_cached as load

    return load(folder)


def plan(episode: dict, planner: str = "oracle", nodes: int = DEFAULT_NODES, seed: int = 0, guide: _core.Guide | None = None,
         world: _core.World | None = None, seconds: float | None = None, model: str | None = None,
         budgets: tuple = (), guide_path: str = "auto", record_nodes: bool = False, command: str | None = None,
         **params) -> PlanResult:
    """Plans for `episode` (a dict with "map" and a "command", a "tree" or both; see
    resolve_command), or for `command` (words, parsed) on its map, until `nodes` nodes or `seconds`
    seconds of planning (None: no time budget), whichever comes first: `stopped_by` says which, and
    where the nodes bind the tree is the one grown without a time budget. `params` set the planner's tunables
    (step_size, voronoi_samples, gripper_toggle_probability, stop_threshold, tempering, stop_early;
    the budget is `nodes`, and `max_nodes` among them is refused).
    `budgets` (node counts): `success_at` says for each whether the path the planner would have
    returned from its first that many nodes completes the command (the tree grows the same way).
    `guide_path` (ours, bow): see GUIDE_PATHS. `record_nodes`: fill `node_stops` and
    `node_completes` (evaluation: how the stop probability ranks the tree's nodes)."""
    if not isinstance(episode, dict) or "map" not in episode:
        raise _core.InputError("episode: expected an object with a map")
    world = world or _core.World(episode["map"])
    cmd = resolve_command(episode, command)
    if cmd.tree != (episode.get("tree") or ""):  # what the learned planners read: the tree planned
        episode = dict(episode, command=cmd.text, tree=cmd.tree)
    r = _plan(episode, cmd.tree, planner, nodes, seed, guide, world, seconds, model, budgets, guide_path,
              record_nodes, params)
    r.command, r.command_tree, r.substitutions, r.parsed = cmd.text, cmd.tree, list(cmd.substitutions), cmd.parsed
    return r


def _plan(episode, tree, planner, nodes, seed, guide, world, seconds, model, budgets, guide_path, record_nodes,
          params) -> PlanResult:
    if guide is None and planner not in PLANNERS:
        raise _core.InputError(f"planner: unknown planner {planner!r} (expected {', '.join(PLANNERS)}, or a guide)")
    if guide is None and planner != "rrt" and not tree:
        raise _core.InputError(f"planner: the {planner} planner needs an episode with a command, or command=TEXT")
    if guide_path not in GUIDE_PATHS:
        raise _core.InputError(f"guide: unknown path {guide_path!r} (expected {', '.join(GUIDE_PATHS)})")
    if guide is None and planner in LEARNED:
        import torch

        # Batch-1 inference gains nothing from more threads and loses much on a loaded machine.
        threads = torch.get_num_threads()
        torch.set_num_threads(1)
        try:
            folder = model or default_model(planner)
            if planner != "rnn":
                fast = _torch_guide(folder, episode["tree"], world, guide_path)
                if fast is not None:
                    r = _run(world, episode["tree"], fast, nodes, seed, seconds, params, budgets, record_nodes)
                    r.guide = "torchscript"
                    return r
            return _plan_with_model(episode, planner, nodes, seed, world, seconds, load_cached(folder), params,
                                    budgets, record_nodes)
        finally:
            torch.set_num_threads(threads)
    how = guide if guide is not None else planner
    return _run(world, tree, how, nodes, seed, seconds, params, budgets, record_nodes)


_LEXICONS: dict = {}


def torch_available() -> bool:
    """Whether the C++ TorchScript guide (langrrt._torch) was built."""
    try:
        from .. import _torch  # noqa: F401
    except ImportError:
        return False
    return True


def _torch_guide(folder: str, tree: str, world, guide_path: str):
    """The C++ TorchScript guide for `folder`'s export, or None where the Python guide is to run."""
    if guide_path == "python":
        return None
    from ..models.export import export_dir, fresh_export

    export = fresh_export(folder)
    if export is None or not torch_available():
        if guide_path == "torchscript":
            why = "langrrt._torch was not built" if not torch_available() else (
                f"no export of these weights in this format at {export_dir(folder)} "
                f"(run: langrrt export --model {folder})")
            raise _core.InputError(f"guide: torchscript: {why}")
        return None
    from .. import _torch

    key = str(export)
    if key not in _LEXICONS:
        _LEXICONS[key] = _torch.Lexicon(key)
    return _torch.TorchGuide(_LEXICONS[key], world, tree)


def _plan_with_model(episode, planner, nodes, seed, world, seconds, net, params, budgets=(),
                     record_nodes=False) -> PlanResult:
    if planner == "rnn":
        from ..models.rollout import greedy_rollout

        # No tree: the node budget changes nothing, the time budget ends the drive (checked as the planner checks it).
        r = greedy_rollout(net, episode, world, seconds=None if seconds is None else _core.check_seconds(seconds))
        path = [s.robot_pose + (s.opening,) for s in r["states"]]
        return PlanResult(success=r["success"], nodes=len(r["states"]), iterations=len(r["moves"]),
                          seconds=r["seconds"], stopped_by=r["stopped_by"], stop_prob=r["stop_prob"], path=path,
                          moves=r["moves"],
                          states=r["states"], tree=[], reason=r["reason"],
                          success_at=[r["success"]] * len(budgets))  # no tree: the budget changes nothing
    from ..models.guide import SceneModelGuide

    guide = SceneModelGuide(net, episode["tree"], world)
    r = _run(world, episode["tree"], guide, nodes, seed, seconds, params, budgets, record_nodes)
    r.guide = "python"
    return r


def _run(world, tree, how, nodes, seed, seconds, params, budgets=(), record_nodes=False) -> PlanResult:
    r = _core.plan(world, tree, how, int(nodes), int(seed), seconds,  # (checked there: one rule for every caller)
                   {k: (str(v).lower() if isinstance(v, bool) else v) for k, v in params.items()},
                   budgets=[int(b) for b in budgets], record_nodes=record_nodes)
    recs = r.get("node_outputs", [])
    return PlanResult(success=r["success"], nodes=r["nodes"], iterations=r["iterations"], seconds=r["seconds"],
                      stopped_by=r["stopped_by"], stop_prob=r["stop_prob"], path=r["path"], moves=r["moves"],
                      states=r["states"],
                      tree=r["tree"], reason=r["reason"] if r["success"] is not None else "",
                      first_success_nodes=r["first_success_nodes"], success_at=list(r["success_at"]),
                      node_stops=[n[1] for n in recs], node_completes=[n[8] for n in recs])
