"""langrrt plan: one episode planned with the language RRT."""

from __future__ import annotations

import json

from .. import _core
from .common import (VERDICTS, command_lines, model_folder, output_file, positive, seconds_budget, seed_number,
                     UsageError)

#: What the result line adds where the node budget did not end the search (langrrt-plan: stopNote, the same words).
STOP_NOTES = {"seconds": " (the time budget ran out first)",
              "iterations": " (the iteration cap ended it: most moves were invalid)",
              "solved": " (stopped early: the command completed)"}


def add_parser(sub) -> None:
    from ..planning.defaults import DEFAULT_NODES, GUIDE_PATHS, NAMES, PLANNERS

    pl = sub.add_parser("plan", help="plan an episode's command, or a sentence of your own on its map")
    pl.add_argument("--episode", required=True, help="an episode file (langrrt maps writes them): its map, and the "
                                                     "command planned unless --command gives another")
    pl.add_argument("--command", metavar="TEXT",
                    help="plan this sentence on the episode's map instead of the episode's own command: parsed as "
                         "langrrt parse does (the tree and any substitution are printed)")
    pl.add_argument("--planner", choices=list(PLANNERS), default="oracle",
                    help="; ".join(f"{p}: {NAMES[p]}" for p in PLANNERS) +
                         " (RRT+Oracle: plain RRT with the oracle's verdict as its stop; Ours, BoW: a trained "
                         "network as guide; RNN-Only: the network driving alone)")
    pl.add_argument("--model", help="ours, bow, rnn: a folder written by langrrt train (default: the shipped model, "
                                    "export/default or export/default-bow)")
    pl.add_argument("--nodes", type=positive, default=DEFAULT_NODES, help="search tree nodes to build")
    pl.add_argument("--seconds", type=seconds_budget, metavar="S",
                    help="also stop the search after S seconds of planning: whichever of --nodes and --seconds comes "
                         "first ends it, and the result's stopped_by says which (where the nodes bind, the tree is the "
                         "one grown without --seconds; default: no time budget)")
    pl.add_argument("--seed", type=seed_number, default=0, help="the planner's seed: the same seed, the same tree")
    pl.add_argument("--guide", choices=list(GUIDE_PATHS), default="auto",
                    help="ours, bow: the C++ TorchScript guide (needs an export: langrrt export --model M), the Python "
                         "guide, or auto (torchscript when the model has a fresh export, the default)")
    pl.add_argument("--json", action="store_true", help="print the result as one JSON line (what --out writes)")
    pl.add_argument("--out", metavar="R.json", help="write the result JSON here (the path and the world state at each "
                                                    "step: langrrt judge and render read it); its folder must exist")
    pl.add_argument("--render", metavar="PNG", help="draw the plan: the map, the search tree, the path, the robot's "
                                                    "start and end, the objects the command refers to, a title and a "
                                                    "legend; its folder must exist")
    pl.set_defaults(func=run)


def run(args) -> int:
    from ..io import load_world, write_atomic
    from ..planning.defaults import NAMES
    from ..planning.plan import plan, resolve_command

    model_folder(args.model)
    output_file(args.out, "--out")
    output_file(args.render, "--render")
    ep, world = load_world(args.episode)
    try:
        cmd = resolve_command(ep, args.command)
    except _core.InputError as e:
        raise UsageError(f"--command: {str(e).removeprefix('command: ')}" if args.command is not None
                         else f"{args.episode}: {e}") from None
    if args.planner != "rrt" and not cmd.tree:
        raise UsageError(f"{args.episode}: tree: the {args.planner} planner needs an episode with a command, "
                         "or --command TEXT")
    try:
        result = plan(ep, args.planner, nodes=args.nodes, seed=args.seed, seconds=args.seconds, world=world,
                      model=args.model,
                      guide_path=args.guide, command=args.command)
    except _core.InputError as e:
        raise UsageError(f"{args.episode}: {e}") from None
    out = result.to_json(world)
    out.update({"episode": str(args.episode), "planner": args.planner, "seed": args.seed})
    out["states"] = [world.state_to_json(s) for s in result.states]  # the path's states: langrrt judge reads them
    if args.render:
        from ..render import FIGURE_DPI, map_figure, save_figure, verdict_text

        fig = map_figure(world, result.states[0], result.states[-1], result.path, result.tree, result.command,
                         result.command_tree, f"{NAMES[args.planner]}: {verdict_text(result.success, result.reason)}")
        width, height = (fig.get_size_inches() * FIGURE_DPI).round().astype(int)
        save_figure(fig, args.render, FIGURE_DPI)
        out["render"] = args.render
    if args.out:
        write_atomic(args.out, (json.dumps(out, indent=1) + "\n").encode())
    if args.json:
        print(json.dumps(out))
        return 0
    print("\n".join(command_lines(result.command, result.command_tree, result.substitutions) +
                    [format_plan(args.planner, result)]))
    if args.render:
        print(f"wrote {args.render} ({width}x{height})")
    return 0


def moves(n: int) -> str:
    return f"{n} move" + ("" if n == 1 else "s")


def format_plan(planner: str, result) -> str:
    """A plan's outcome as plan prints it (langrrt-plan prints the same line). Plain RRT has no
    stop probability: it returns the path to the first node it built, and says so."""
    head = (f"{planner}: {VERDICTS[result.success]}; {result.nodes} nodes in {result.seconds:.3f} s"
            f"{STOP_NOTES.get(result.stopped_by, '')}; ")
    if planner == "rrt" and not result.guide:
        line = head + f"plain RRT has no stop, so the path to its first node: {moves(len(result.moves))}"
    else:
        line = head + f"path of {moves(len(result.moves))}; stop probability {result.stop_prob:.2f}"
    return line + (f"\nwhy: {result.reason}" if result.reason else "")
