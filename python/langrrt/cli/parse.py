"""langrrt parse: a command's tree, concepts and substitutions."""

from __future__ import annotations

import json

from .common import format_substitution, UsageError


def add_parser(sub) -> None:
    pa = sub.add_parser("parse", help="parse a command: tree, concepts, substitutions")
    pa.add_argument("text", help="the command, in quotes (\"grab the red ball\")")
    pa.add_argument("--json", action="store_true", help="print the parse as one JSON line")
    pa.set_defaults(func=run)


def run(args) -> int:
    from ..language import ParseError, parse

    try:
        result = parse(args.text)
    except ParseError as e:
        raise UsageError(str(e)) from None
    print(json.dumps(result.to_json(), ensure_ascii=False) if args.json else format_parse(result))
    return 0


def format_parse(result) -> str:
    """A parse as parse prints it: the tree, the concepts, each substitution and why."""
    return "\n".join([str(result.tree), f"concepts: {result.concepts}"] +
                     [format_substitution(sub) for sub in result.substitutions])
