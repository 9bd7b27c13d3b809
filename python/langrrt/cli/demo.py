"""langrrt demo: the main job on bundled defaults."""

from __future__ import annotations

from .common import seed_number


def add_parser(sub) -> None:
    d = sub.add_parser("demo", help="the main job on bundled defaults")
    d.add_argument("--out", default="out/demo.png")
    d.add_argument("--seed", type=seed_number, default=0)
    d.set_defaults(func=run)


def run(args) -> int:
    from ..evaluation.demo import run_demo

    return run_demo(args.out, seed=args.seed)
