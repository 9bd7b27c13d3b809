"""langrrt explain: the attention-map figure."""

from __future__ import annotations

import json
import sys

from .. import _core
from .common import VERDICTS, command_lines, model_folder, output_file, positive, seed_number, UsageError


def add_parser(sub) -> None:
    from ..planning.defaults import DEFAULT_NODES

    xp = sub.add_parser("explain", help="the attention-map figure: each word's map at the start and the returned node, "
                                         "the tree and the path")
    xp.add_argument("--episode", required=True, help="an episode file: its map, and the command explained unless "
                                                     "--command gives another")
    xp.add_argument("--command", metavar="TEXT", help="explain the plan of this sentence on the episode's map instead "
                                                      "(parsed as langrrt parse does)")
    xp.add_argument("--model", help="a scene-view model folder (default: the shipped compositional model)")
    xp.add_argument("--out", required=True, metavar="PNG", help="the PNG to write; its folder must exist")
    xp.add_argument("--nodes", type=positive, default=DEFAULT_NODES, help="search tree nodes to build")
    xp.add_argument("--seed", type=seed_number, default=1, help="the planner's seed")
    xp.add_argument("--json", action="store_true", help="print what was drawn as one JSON line")
    xp.set_defaults(func=run)


def run(args) -> int:
    from ..evaluation.explain import explain
    from ..io import load_world

    model_folder(args.model)
    output_file(args.out, "--out")
    ep, _ = load_world(args.episode)
    if args.command is not None:
        from ..planning.plan import resolve_command

        try:
            resolve_command(ep, args.command)
        except _core.InputError as e:
            raise UsageError(f"--command: {str(e).removeprefix('command: ')}") from None

    def progress(line: str) -> None:  # explain takes about 10 s: say what it is doing (stderr)
        print(f"explain: {line}", file=sys.stderr, flush=True)

    try:
        drawn = explain(ep, args.out, model=args.model, nodes=args.nodes, seed=args.seed, progress=progress,
                        command=args.command)
    except _core.InputError as e:
        raise UsageError(f"{args.episode}: {e}") from None
    cmd = drawn.pop("parse")
    print(json.dumps(drawn) if args.json else
          "\n".join(command_lines(cmd.text, cmd.tree, cmd.substitutions) + [format_explain(args.out, drawn)]))
    return 0


def format_explain(out: str, drawn: dict) -> str:
    verdict = VERDICTS[drawn["success"]]
    return (f"ours: {verdict}; {drawn['nodes']} nodes, path of {drawn['steps']} moves; wrote {out} "
            f"({drawn['width']}x{drawn['height']}, {drawn['panels']} panels)")
