"""langrrt bench: the core's speed against its Python baselines."""

from __future__ import annotations

import json


def add_parser(sub) -> None:
    b = sub.add_parser("bench", help="speed of the core against its Python baselines")
    b.add_argument("--json", action="store_true", help="print every figure as JSON")
    b.add_argument("--seconds", type=float, default=1.0, help="time per measurement")
    b.add_argument("--quick", action="store_true", help="short measurements (for smoke tests)")
    b.set_defaults(func=run)


def run(args) -> int:
    from ..evaluation.bench import run_bench

    results = run_bench(seconds=args.seconds, quick=args.quick)
    if args.json:
        print(json.dumps(results, indent=1))
    else:
        from ..evaluation.bench import format_bench

        print(format_bench(results))
    return 0
