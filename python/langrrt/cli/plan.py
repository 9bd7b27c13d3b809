"""langrrt plan: one episode planned with the language RRT."""

from __future__ import annotations

import json

from .. import _core
from .common import VERDICTS, model_folder, positive, seconds_budget, seed_number, UsageError

#: What the result line adds where the node budget did not end the search (langrrt-plan: stopNote, the same words).
STOP_NOTES = {"seconds": " (the time budget ran out first)",
              "iterations": " (the iteration cap ended it: most moves were invalid)",
              "solved": " (stopped early: the command completed)"}


def add_parser(sub) -> None:
    from ..planning.defaults import DEFAULT_NODES, GUIDE_PATHS, PLANNERS

    pl = sub.add_parser("plan", help="plan an episode with the language RRT")
    pl.add_argument("--episode", required=True)
    pl.add_argument("--planner", choices=list(PLANNERS), default="oracle")
    pl.add_argument("--model", help="a folder written by langrrt train (default: the shipped model)")
    pl.add_argument("--nodes", type=positive, default=DEFAULT_NODES)
    pl.add_argument("--seconds", type=seconds_budget, metavar="S",
                    help="also stop the search after S seconds of planning: whichever of --nodes and --seconds comes "
                         "first ends it, and the result's stopped_by says which (where the nodes bind, the tree is the "
                         "one grown without --seconds; default: no time budget)")
    pl.add_argument("--seed", type=seed_number, default=0)
    pl.add_argument("--guide", choices=list(GUIDE_PATHS), default="auto",
                    help="ours, bow: the C++ TorchScript guide (needs an export: langrrt export --model M), the Python "
                         "guide, or auto (torchscript when the model has a fresh export, the default)")
    pl.add_argument("--json", action="store_true")
    pl.add_argument("--out", help="write the result JSON here")
    pl.add_argument("--render", help="write a PNG of the map, the search tree and the path")
    pl.set_defaults(func=run)


def run(args) -> int:
    from ..io import load_world, write_atomic
    from ..planning.plan import plan

    model_folder(args.model)
    ep, world = load_world(args.episode)
    if args.planner != "rrt" and not ep.get("tree"):
        raise UsageError(f"{args.episode}: tree: the {args.planner} planner needs an episode with a command")
    try:
        result = plan(ep, args.planner, nodes=args.nodes, seed=args.seed, seconds=args.seconds, world=world,
                      model=args.model,
                      guide_path=args.guide)
    except _core.InputError as e:
        raise UsageError(f"{args.episode}: {e}") from None
    out = result.to_json(world)
    out.update({"episode": str(args.episode), "planner": args.planner, "seed": args.seed, "command": ep.get("command")})
    out["states"] = [world.state_to_json(s) for s in result.states]  # the path's states: langrrt judge reads them
    if args.out:
        write_atomic(args.out, (json.dumps(out, indent=1) + "\n").encode())
    if args.render:
        from ..render import render_state, save_png

        save_png(args.render, render_state(world, tree=result.tree, paths=[result.path]))
    print(json.dumps(out) if args.json else format_plan(args.planner, result))
    return 0


def format_plan(planner: str, result) -> str:
    """A plan's outcome as plan prints it (langrrt-plan prints the same first line)."""
    line = (f"{planner}: {VERDICTS[result.success]}; {result.nodes} nodes in {result.seconds:.3f} s"
            f"{STOP_NOTES.get(result.stopped_by, '')}; "
            f"path of {len(result.moves)} moves; stop probability {result.stop_prob:.2f}")
    return line + (f"\nwhy: {result.reason}" if result.reason else "")
