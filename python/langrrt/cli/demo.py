"""langrrt demo: the main job on bundled defaults."""

from __future__ import annotations

from .common import seed_number


def add_parser(sub) -> None:
    d = sub.add_parser("demo", help="the main job on bundled defaults: one episode planned by RRT+Oracle, the shipped "
                                     "network and langrrt-plan, and a picture of the plans")
    d.add_argument("--out", default="out/demo.png", metavar="PNG",
                   help="the picture to write; a missing folder under the working directory is made (and said), "
                        "elsewhere it is an error")
    d.add_argument("--seed", type=seed_number, default=0, help="the episode seed the demo's episode is drawn from")
    d.set_defaults(func=run)


def run(args) -> int:
    from pathlib import Path

    from ..evaluation.demo import run_demo
    from .common import output_file

    folder = Path(args.out).parent
    made = None
    if not folder.exists() and folder.resolve().is_relative_to(Path.cwd().resolve()):
        folder.mkdir(parents=True)  # (make demo on a fresh clone: out/ is made here, not at a mistyped root)
        made = f"{folder}/"
    output_file(args.out, "--out")
    return run_demo(args.out, seed=args.seed, made=made)
