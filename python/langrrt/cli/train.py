"""langrrt train: a network from demonstrations; its defaults are SceneTrainConfig's."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from .common import episode_files, model_folder, positive, seed_number, UsageError


def add_parser(sub) -> None:
    from ..models.cnn import CNNS, FEATURE_NORMS
    from ..models.frames import CNN_PRECISIONS
    from ..models.head import HEADS, STOPS
    from ..models.network import ARCHITECTURES, WORD_SCENE
    from ..models.word import RELATIONS
    from ..models.train import SceneTrainConfig

    cfg = SceneTrainConfig()  # the defaults: the Python API's and the command's are one
    t = sub.add_parser("train", help="train a network from demonstrations (two phases)")
    t.add_argument("--data", required=True, help="a folder written by langrrt demos")
    t.add_argument("--arch", choices=list(ARCHITECTURES), default=cfg.arch,
                   help="compositional: the word networks linked like the command's tree (Ours); bow: one "
                        "independent network per word, a product of experts (the BoW baseline)")
    t.add_argument("--out", required=True, metavar="DIR", help="the model folder to write (model.pt, training.json, "
                                                               "checkpoints; made if missing)")
    t.add_argument("--epochs2", type=seed_number, default=cfg.epochs_stop, help="phase 2 epochs (stop probability; 0: none)")
    t.add_argument("--batch", type=positive, default=cfg.batch, help="demonstrations per batch")
    t.add_argument("--lr", type=float, default=cfg.lr, help="phase 1's learning rate")
    t.add_argument("--seed", type=seed_number, default=cfg.seed, help="the seed of the initial weights and the batches")
    t.add_argument("--limit", type=positive, help="use only the first N demonstrations")
    t.add_argument("--threads", type=positive, default=cfg.threads,
                   help="torch threads (training is bound by many small operations: 1 thread does nearly as well)")
    t.add_argument("--epochs-frames", type=seed_number, default=cfg.epochs_frames, help="phase 1 epochs on frames, hidden states zero")
    t.add_argument("--epochs-recurrent", type=seed_number, default=cfg.epochs_recurrent, help="phase 1 epochs with the recurrence")
    t.add_argument("--aux-weight", type=float, default=cfg.aux_weight,
                   help="weight of the auxiliary loss (root map on where the clause ends; 0: off)")
    t.add_argument("--grip-weight", type=float, default=cfg.grip_weight,
                   help="weight of the gripper term where the demonstration opens or closes (1: the plain likelihood)")
    t.add_argument("--cnn-precision", choices=list(CNN_PRECISIONS), default=cfg.cnn_precision,
                   help="the CNN's precision in training (auto: bfloat16 where the CPU runs it natively; "
                        "inference is always float32)")
    t.add_argument("--cnn", choices=list(CNNS), default=cfg.cnn,
                   help="the scene CNN: patch (4x4 patches, the default), overlap (8x8 windows of stride 4 and a "
                        "max per cell), strided or dense (3x3 detectors from full resolution; slow), sparse (dense "
                        "computed on the view's distinct 14x14 windows only: the same features, a few times "
                        "the patch CNN's cost; the shipped models'), colours (a hand-set colour detector, nothing "
                        "learned: a diagnostic of the colour words)")
    t.add_argument("--word-scene", choices=list(WORD_SCENE), default=cfg.word_scene,
                   help="which words read the scene features themselves: all (default), or leaves (the paper's: a word "
                        "with children sees the scene only through its children's maps)")
    t.add_argument("--fovea", action="store_true",
                   help="give the proposal heads a fovea: the egocentric view 1.6 m across at 40 px/m around the "
                        "fingers, through a small CNN of its own (what a grasp needs; the map's cells are 0.4 m)")
    t.add_argument("--head", choices=list(HEADS), default=cfg.readout,
                   help="what the proposal head reads of the root's map: centroid (its mean place; the default), "
                        "or peak (also its soft-argmax at a learned temperature, driven at directly; the shipped "
                        "models')")
    t.add_argument("--stop", choices=list(STOPS), default=cfg.stop,
                   help="how the proposal head reads the stop: linear (the default: one read-out shared by every "
                        "verb), or gated (also a read-out whose weights the root word's hidden state gates, so that "
                        "leave can learn 'far' where approach learns 'near')")
    t.add_argument("--stop-trees", type=int, default=cfg.stop_trees, metavar="N",
                   help="after the stages, grow N trees with the model on train-split maps, label their nodes with "
                        "the oracle and fit the head's stop on them (the states the planner asks it about; default: "
                        "0, the demonstrations' frames alone)")
    t.add_argument("--relation", choices=list(RELATIONS), default=cfg.relation,
                   help="what a word with children reads of where they attend: none (the default: a 1x1 attention "
                        "over the features and the children's maps), centroid or peak (at each cell, its offset from "
                        "each child map's centroid, or soft peak, and its length), centroid-near (the centroid's, and "
                        "each child's map blurred at 0.6 and 1.2 m over its maximum: near any of its peaks)")
    t.add_argument("--feature-norm", choices=list(FEATURE_NORMS), default=cfg.feature_norm,
                   help="how the scene features are normalised where the CNN hands them to the words: none (the "
                        "default), or layer (each cell's channels to mean 0 and variance 1, no learned scale: the "
                        "words then learn on features of any scale, a pretrained backbone's included)")
    t.add_argument("--backbone", metavar="FILE", default=cfg.backbone,
                   help="start the scene CNN from a pretrained backbone (benchmarks/feature_probe.py --save-cnn, or "
                        "another run's OUT/backbone.pt)")
    t.add_argument("--pretrain-minutes", type=float, default=cfg.pretrain_minutes,
                   help="first pretrain the scene CNN this long on the train split's maps, labelled with each object's "
                        "shape, colour and size at its cell (the words never see these labels; OUT/backbone.pt)")
    t.add_argument("--backbone-lr-scale", type=float, default=cfg.backbone_lr_scale,
                   help="the scene CNN's learning rate in phase 1 relative to --lr (0: frozen)")
    t.add_argument("--ceiling", action="store_true",
                   help="a diagnostic model, never shipped: every word's map is the exact referent mask of its phrase "
                        "(from the oracle), so its figures say how far the head and stop go with perfect maps")
    t.add_argument("--features-ceiling", action="store_true",
                   help="a diagnostic model, never shipped: the scene features are each cell's exact attributes "
                        "(occupied, shape, colour, size, from the world) instead of the CNN's, so its figures say how "
                        "far the words, head and stop go with features that hold the answer")
    t.add_argument("--feature-scale", type=float, default=cfg.feature_scale,
                   help="with --features-ceiling: multiply the exact features by this (1: unit scale; a diagnostic "
                        "of how the words learn on large features)")
    t.add_argument("--init", "--from", dest="init", metavar="MODEL", default=cfg.init_model,
                   help="start from this model folder's weights (the same architecture, CNN and fovea)")
    t.add_argument("--new-word", metavar="WORD", default=cfg.new_word,
                   help="few-shot: train only WORD's modules of --from MODEL (its architecture, CNN, fovea and head "
                        "are the model's), on the demonstrations of --data whose command uses WORD (--limit: the "
                        "first N of them); everything else stays as it is, the stop stage is skipped")
    t.add_argument("--exclude-word", metavar="WORDS", default="",
                   help="leave out every demonstration whose command uses one of these words (separated by commas): "
                        "a lexicon that has not seen them, for --new-word")
    t.add_argument("--rounds", type=seed_number, default=0,
                   help="then this many rounds of demonstrations from the current model's states (langrrt demos "
                        "--from-model), each trained on from the current weights with a budget scaled to its data "
                        "(OUT/rounds/R; resumable)")
    t.add_argument("--round-episodes", type=positive, default=600, help="train-split episodes per round")
    t.add_argument("--workers", type=positive, default=1, help="processes writing a round's demonstrations")
    t.add_argument("--extra-data", help="more demonstrations, trained on with --data's (e.g. langrrt demos --from-model)")
    t.add_argument("--val-episodes", help="held-out episodes (langrrt maps): object accuracy at their starts and "
                                         "closed-loop reach after every epoch")
    t.add_argument("--val-episode-limit", type=positive, default=70, help="only the first N of --val-episodes")
    t.add_argument("--val-data", help="held-out demonstrations: diagnostics after every epoch, and curves.png")
    t.add_argument("--minutes", type=float, default=cfg.minutes, help="time budget of the whole run (0: none)")
    t.add_argument("--resume", action="store_true", help="continue from OUT/checkpoint.pt")
    t.add_argument("--quiet", action="store_true", help="no progress bar and no epoch lines: only where the model went")
    t.set_defaults(func=run)


def _command_line() -> str:
    """This run's command, as recorded in training.json."""
    import shlex

    return "langrrt " + " ".join(shlex.quote(a) for a in sys.argv[1:])


def run(args) -> int:
    from ..models.distributed import from_environment
    from ..models.train import SceneTrainConfig, train_scene

    if not Path(args.data).is_dir():
        raise UsageError(f"--data: {args.data} is not a folder of demonstrations")
    if args.val_data and not Path(args.val_data).is_dir():
        raise UsageError(f"--val-data: {args.val_data} is not a folder of demonstrations")
    if args.extra_data and not Path(args.extra_data).is_dir():
        raise UsageError(f"--extra-data: {args.extra_data} is not a folder of demonstrations")
    if args.rounds and args.resume:
        raise UsageError("--rounds resumes by itself (OUT/rounds/R): drop --resume")
    if args.backbone and args.pretrain_minutes:
        raise UsageError("--backbone and --pretrain-minutes: give one (a backbone file, or pretrain one here)")
    if args.backbone:
        from ..models.pretrain import load_backbone

        if not Path(args.backbone).is_file():
            raise UsageError(f"--backbone: {args.backbone} is not a file")
        try:
            load_backbone(args.backbone, args.cnn)
        except ValueError as e:
            raise UsageError(str(e)) from None
    from ..models.cnn import CNNS

    base = getattr(CNNS[args.cnn], "BACKBONE", None)
    if base and not args.backbone and not args.init:
        raise UsageError(f"--cnn {args.cnn} reads a pretrained label head: give --backbone FILE (a --cnn {base} "
                         "--pretrain-minutes run's OUT/backbone.pt)")
    if args.ceiling and args.features_ceiling:
        raise UsageError("--ceiling and --features-ceiling: give one (the maps, or the features, from the world)")
    if args.feature_scale <= 0 or args.feature_scale != args.feature_scale:
        raise UsageError(f"--feature-scale: {args.feature_scale} is not a positive number")
    if args.feature_scale != 1.0 and not args.features_ceiling:
        raise UsageError("--feature-scale scales the exact features: give it with --features-ceiling")
    if args.pretrain_minutes < 0 or args.backbone_lr_scale < 0:
        raise UsageError("--pretrain-minutes and --backbone-lr-scale must not be negative")
    from ..models.basics import WORD_ARITIES

    lexicon = sorted({w for w, _ in WORD_ARITIES})
    excluded = tuple(w for w in args.exclude_word.split(",") if w)
    for w in excluded + ((args.new_word,) if args.new_word else ()):
        if w not in lexicon:
            flag = "--new-word" if w == args.new_word else "--exclude-word"
            raise UsageError(f"{flag}: {w!r} is not a word of the lexicon ({', '.join(lexicon)})")
    if args.new_word:
        if not args.init:
            raise UsageError("--new-word: give the model whose lexicon the word joins (--from MODEL)")
        if args.rounds:
            raise UsageError("--new-word trains one word's modules: drop --rounds")
        if args.new_word in excluded:
            raise UsageError(f"--new-word {args.new_word} and --exclude-word {args.new_word}: no demonstration is left")
        from ..models.loading import load_model

        model_folder(args.init, "--from")
        base = load_model(args.init)  # the architecture, CNN, fovea and head are the model's
        args.arch, args.word_scene, args.cnn, args.fovea, args.head, args.feature_norm, args.relation, args.stop = (
            base.arch, base.word_scene, base.cnn_name, base.uses_fovea, base.readout, base.feature_norm, base.relation,
            base.stop)
    val_episodes = episode_files(args.val_episodes, "--val-episodes", args.val_episode_limit) if args.val_episodes else None
    cfg = SceneTrainConfig(arch=args.arch, epochs_frames=args.epochs_frames, epochs_recurrent=args.epochs_recurrent,
                           epochs_stop=args.epochs2, batch=args.batch, lr=args.lr, aux_weight=args.aux_weight,
                           grip_weight=args.grip_weight, cnn_precision=args.cnn_precision, word_scene=args.word_scene,
                           cnn=args.cnn, fovea=args.fovea, backbone=args.backbone,
                           pretrain_minutes=args.pretrain_minutes, backbone_lr_scale=args.backbone_lr_scale,
                           init_model=args.init, ceiling=args.ceiling, readout=args.head, feature_norm=args.feature_norm,
                           relation=args.relation, stop=args.stop, stop_trees=args.stop_trees,
                           features_ceiling=args.features_ceiling, feature_scale=args.feature_scale,
                           new_word=args.new_word, exclude_words=excluded,
                           seed=args.seed, limit=args.limit, threads=args.threads, minutes=args.minutes)
    if model_folder(args.init or None, "--init"):
        from ..models.loading import load_model
        from ..models.train import init_mismatch

        why = init_mismatch(load_model(args.init), cfg)
        if why:
            raise UsageError(f"--init: {args.init}: {why}")
    command = _command_line()
    ranks = from_environment()  # one, or torchrun's
    try:
        if args.rounds:
            from ..models.rounds import train_rounds

            record = train_rounds(args.data, args.out, cfg, args.rounds, args.round_episodes, workers=args.workers,
                                  progress=not args.quiet, command=command, val_data=args.val_data,
                                  val_episodes=val_episodes, extra_data=args.extra_data, ranks=ranks)
        else:
            record = train_scene(args.data, args.out, cfg, val_data=args.val_data, resume=args.resume,
                                 progress=not args.quiet, command=command, val_episodes=val_episodes,
                                 extra_data=args.extra_data, ranks=ranks)
    except FileNotFoundError as e:
        raise UsageError(str(e)) from None
    finally:
        ranks.close()
    if not ranks.main:
        return 0  # rank 0 reports (and wrote everything)
    for epoch in [] if args.quiet else record["epochs"]:  # (training.json holds them all)
        d = epoch.get("diagnostics", {})
        extra = ""
        if "direction_agreement" in d:
            extra += (f", agreement {d['direction_agreement']} (constant ahead {d['direction_agreement_baseline']}),"
                      f" patient phrase on its object {d['object_accuracy'].get('patient_phrase')}"
                      f" (chance {d['object_chance'].get('patient_phrase')})")
        if "start" in d:
            st = d["start"]
            extra += (f"; at episode starts: patient phrase {st['object_accuracy'].get('patient_phrase')},"
                      f" closed-loop reach {st['closed_loop_reach']['all']}")
        print(f"{epoch['stage']} epoch {epoch['epoch']}: loss {epoch['loss']}, {epoch['steps_per_s']} steps/s{extra}")
    curves = args.val_data or args.val_episodes
    print(f"wrote {args.out}/model.pt and {args.out}/training.json" + (f" and {args.out}/curves.png" if curves else ""))
    return 0
