"""langrrt judge: the oracle's verdict on a state sequence."""

from __future__ import annotations

import json

from .. import _core
from .common import UsageError


def add_parser(sub) -> None:
    j = sub.add_parser("judge", help="the oracle's verdict on a state sequence")
    j.add_argument("--episode", required=True)
    j.add_argument("--states", required=True, help="a JSON list of states (or {\"states\": [...]})")
    j.add_argument("--json", action="store_true")
    j.set_defaults(func=run)


def run(args) -> int:
    from ..io import load_world, read_json

    ep, world = load_world(args.episode)
    if not ep.get("tree"):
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
        oracle = _core.Oracle(world, ep["tree"])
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
