"""langrrt judge: the oracle's verdict on a state sequence."""

from __future__ import annotations

import json

from .. import _core
from .common import UsageError


def add_parser(sub) -> None:
    j = sub.add_parser("judge", help="the oracle's verdict on a state sequence")
    j.add_argument("--episode", required=True, help="an episode file: its map and the command judged")
    j.add_argument("--states", required=True, help="a JSON list of states, {\"states\": [...]}, or a plan result "
                                                  "(langrrt plan --out, langrrt-plan --out)")
    j.add_argument("--command", metavar="TEXT", help="judge this sentence instead of the episode's command (parsed "
                                                     "as langrrt parse does; what langrrt plan --command planned)")
    j.add_argument("--json", action="store_true", help="print the verdict as one JSON line")
    j.set_defaults(func=run)


def run(args) -> int:
    from ..io import load_world, read_json

    from ..planning.plan import resolve_command

    ep, world = load_world(args.episode)
    try:
        tree = resolve_command(ep, args.command).tree  # (a stale tree is refused, never judged by)
    except _core.InputError as e:
        raise UsageError(f"--command: {str(e).removeprefix('command: ')}" if args.command is not None
                         else f"{args.episode}: {e}") from None
    if not tree:
        raise UsageError(f"{args.episode}: tree: the episode has no command to judge")
    raw = read_json(args.states, "states file")
    if isinstance(raw, dict) and "states" in raw:  # {"states": [...]}, or what langrrt plan --out writes
        raw = raw["states"]
    if not isinstance(raw, list) or not raw:
        raise UsageError(f"{args.states}: expected a non-empty list of states, {{\"states\": [...]}}, "
                         "or a plan result (langrrt plan --out)")
    states = []
    for i, st in enumerate(raw):
        try:
            states.append(world.state_from_json(st))
        except _core.InputError as e:
            raise UsageError(f"{args.states}: states[{i}]: {str(e).removeprefix('state')}".replace(": .", ".")) from None
    try:
        oracle = _core.Oracle(world, tree)
    except _core.InputError as e:
        raise UsageError(f"{args.episode}: {e}") from None
    verdict = oracle.judge(states)
    print(json.dumps(verdict) if args.json else format_verdict(verdict))
    return 0


def format_verdict(verdict: dict) -> str:
    """The oracle's verdict as judge prints it."""
    lines = ["satisfied" if verdict["satisfied"] else "not satisfied",
             f"clauses satisfied: {verdict['clause']} of {verdict['clauses']}"]
    if verdict["reason"]:
        lines.append(f"why: {verdict['reason']}")
    return "\n".join(lines)
