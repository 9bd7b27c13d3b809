"""langrrt maps: generate episodes, one JSON file each."""

from __future__ import annotations

from .common import generation_flags, seed_number


def add_parser(sub) -> None:
    from ..episodes.scenario import EPISODE_SPLITS
    from ..episodes.verify import VERIFY_NODES

    m = sub.add_parser("maps", help="generate episodes, one JSON file each")
    m.add_argument("--split", required=True, choices=list(EPISODE_SPLITS),
                   help="which distribution of maps and commands: train, the test splits (test-2, test-56: "
                        "2 or 5-6 concepts), obstacles, cuplid, door, seq-1..3 (1-3 sentences)")
    generation_flags(m)
    m.add_argument("--verify-nodes", type=seed_number, default=VERIFY_NODES,
                   help=f"keep only episodes the expert carries out in this many moves (default {VERIFY_NODES}; 0: no check)")
    m.set_defaults(func=run)


def run(args) -> int:
    from ..episodes.files import write_maps

    written, kept = write_maps(args.split, args.count, args.seed, args.out, progress=not args.quiet,
                               workers=args.workers, verify_nodes=args.verify_nodes, backend=args.backend,
                               ray_address=args.ray_address)
    check = f"verified by the expert within {args.verify_nodes} moves" if args.verify_nodes else "not verified"
    print(f"{args.split}: wrote {written} episode(s) ({check}), kept {kept} existing, in {args.out}")
    return 0
