"""langrrt demos: demonstrations, verified and shortened expert paths (or from a model's states)."""

from __future__ import annotations

from .common import generation_flags, model_folder, positive


def add_parser(sub) -> None:
    from ..episodes.scenario import EPISODE_SPLITS
    from ..episodes.verify import VERIFY_NODES

    de = sub.add_parser("demos", help="demonstrations: verified, shortened expert paths")
    de.add_argument("--split", default="train", choices=list(EPISODE_SPLITS),
                    help="the episodes the demonstrations start from (a split of langrrt maps)")
    generation_flags(de)
    de.add_argument("--verify-nodes", type=positive, default=VERIFY_NODES,
                    help="the expert's move budget: a demonstration it cannot finish in this many moves is dropped")
    de.add_argument("--from-model", help="a model folder: the expert from states this model reaches (its greedy rollout "
                                         "and its search tree), the same commands (DAgger-style)")
    de.add_argument("--states-per-source", type=positive, default=1,
                    help="with --from-model: states drawn per episode from the rollout and from the tree, each")
    de.set_defaults(func=run)


def run(args) -> int:
    import time

    from ..episodes.files import write_demos

    t0 = time.perf_counter()
    if args.from_model:
        model_folder(args.from_model, "--from-model")
        from ..models.dagger import write_model_demos

        written, zero, failed = write_model_demos(args.from_model, args.split, args.count, args.seed, args.out,
                                                  per_source=args.states_per_source, progress=not args.quiet,
                                                  workers=args.workers, backend=args.backend,
                                                  ray_address=args.ray_address)
        print(f"{args.split}: wrote {written} demonstration(s) from {args.from_model}'s states ({zero} of zero moves; "
              f"{failed} state(s) the expert could not start from or solve) in {args.out} "
              f"({time.perf_counter() - t0:.1f} s)")
        return 0
    written, kept = write_demos(args.split, args.count, args.seed, args.out, progress=not args.quiet,
                                workers=args.workers, verify_nodes=args.verify_nodes, backend=args.backend,
                                ray_address=args.ray_address)
    print(f"{args.split}: wrote {written} demonstration(s), kept {kept} existing, in {args.out} "
          f"({time.perf_counter() - t0:.1f} s, {args.workers} worker(s))")
    return 0
