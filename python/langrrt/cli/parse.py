"""langrrt parse: a command's tree, concepts and substitutions."""

from __future__ import annotations

import json

from .common import UsageError


def add_parser(sub) -> None:
    pa = sub.add_parser("parse", help="parse a command: tree, concepts, substitutions")
    pa.add_argument("text")
    pa.add_argument("--json", action="store_true")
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
    lines = [str(result.tree), f"concepts: {result.concepts}"]
    for sub in result.substitutions:
        lines.append(f"substitution: {sub}" + (f" (WordNet {sub.via}, {sub.score:.2f})" if sub.kind == "wordnet" else ""))
    return "\n".join(lines)
