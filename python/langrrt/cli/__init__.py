"""The `langrrt` command line (DESIGN §8): one module per command, each with its arguments
(`add_parser`), its handler (`run`) and the text it prints. Bad input: one line on stderr, exit
status 2."""

from __future__ import annotations

import sys

from .. import _core
from .._version import __version__
from . import bench, demo, demos, diagnose, eval, explain, export, judge, maps, parse, plan, render, train
from .common import Parser, UsageError

#: The commands in the order `langrrt --help` lists them.
COMMANDS = (maps, demos, render, parse, judge, plan, train, eval, export, explain, diagnose, bench, demo)


def build_parser() -> Parser:
    p = Parser(prog="langrrt", description="A robot planner that follows natural-language commands.")
    p.add_argument("--version", action="version", version=f"langrrt {__version__}")
    sub = p.add_subparsers(dest="command", parser_class=Parser, required=True)
    for command in COMMANDS:
        command.add_parser(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        return args.func(args)
    except (UsageError, _core.InputError) as e:
        print(f"error: {e}".splitlines()[0], file=sys.stderr)
        return 2
    except OSError as e:
        print(f"error: {e}".splitlines()[0], file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
