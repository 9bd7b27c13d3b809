"""Training the scene-view networks (issue: grounding): fast, batched across trees, the recurrence kept.

Phase 1 maximises the likelihood of the demonstrated moves and gripper commands, in two stages:
1a. *frames*: every frame of a batch of demonstrations at once, each word's hidden state zero
    (many updates, decorrelated frames: this is what makes the maps learn to localise);
1b. *recurrent*: whole demonstrations step by step, each word's hidden state carried along the
    path as the planner carries it along a branch (the paper's model).
An auxiliary loss, switchable (`aux_weight`, 0 turns it off), asks the root's map to cover the
place where the clause's segment of the demonstration ends: a Gaussian of 0.3 m there, from the
path alone. Leave is the exception (data.PATIENT_TARGET_VERBS): its segment ends anywhere far
enough from what is left, so its target is the patient, the demonstration's referent.
Phase 2 freezes everything but the proposal heads and fits the stop probability, recurrently.

Each batch renders every distinct arrangement of its frames once (C++) and runs the CNN once per
arrangement; the word modules run once per (word, arity) and tree level on all their
occurrences. Checkpoints are atomic and resumable, diagnostics on held-out demonstrations are
recorded after every epoch, and `curves.png` draws them.
"""

from __future__ import annotations

import io
import json
import random
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from ..io import write_atomic
from ..language.tree import parse_sexpr
from .basics import move_log_likelihood
from .data import SceneDemo, load_scene_demos
from .distributed import Ranks, from_environment
from .frames import clause_plan, cnn_bf16, demo_features, recurrent_steps
from .basics import WORD_ARITIES, module_key
from .network import DEFAULT_CNN, SceneNet


@dataclass
class SceneTrainConfig:
    arch: str = "compositional"
    epochs_frames: int = 3  #: stage 1a epochs
    epochs_recurrent: int = 1  #: stage 1b epochs
    epochs_stop: int = 1  #: phase 2 epochs
    batch: int = 16  #: demonstrations per batch (frames)
    recurrent_batch: int = 48  #: demonstrations per batch with the recurrence (more: fewer module calls per step)
    stop_lr: float = 1e-2  #: phase 2's learning rate (only the heads' stop outputs learn)
    lr: float = 1e-3  #: phase 1's learning rate (the shipped models' recipe)
    aux_weight: float = 1.0  #: the auxiliary loss's weight (0: off)
    grip_weight: float = 1.0  #: weight of the gripper term on the steps that open or close (1: the plain likelihood)
    clip: float = 20.0  #: gradient norm clip
    seed: int = 0
    limit: int | None = None
    val_limit: int = 200  #: held-out demonstrations for the diagnostics
    threads: int = 2
    minutes: float = 0.0  #: stop the current stage's epoch after this many minutes in all (0: no limit)
    cnn_precision: str = "auto"  #: the CNN's precision in training: auto (bfloat16 where the CPU has it), bf16, fp32
    word_scene: str = "all"  #: which words read the scene features themselves: all, or leaves (the paper's)
    cnn: str = DEFAULT_CNN  #: the scene CNN (models.cnn.CNNS)
    fovea: bool = False  #: the fovea: an egocentric 1.6 m view around the fingers into the proposal heads
    backbone: str = ""  #: a pretrained scene CNN to start from (a backbone file: models.pretrain.save_backbone)
    pretrain_minutes: float = 0.0  #: first pretrain the scene CNN this long on the train split's dense labels (0: no)
    pretrain_maps: int = 3000  #: train-split maps (seed 1) for the pretraining
    backbone_lr_scale: float = 1.0  #: the scene CNN's learning rate in phase 1, relative to lr (0: frozen)
    init_model: str = ""  #: start from this model folder's weights (its architecture, CNN and fovea must be these)
    ceiling: bool = False  #: the diagnostic ceiling: every word's map the exact referent mask (models.ceiling)
    features_ceiling: bool = False  #: the features ceiling: F is each cell's exact attributes (models.features_ceiling)
    feature_scale: float = 1.0  #: the features ceiling's features multiplied by this (a diagnostic of scale)
    readout: str = "centroid"  #: what the proposal heads read of the root's map (models.head.HEADS)
    stop: str = "linear"  #: how the proposal heads read the stop (models.head.STOPS)
    stop_trees: int = 0  #: then fit the stop on the nodes of this many train-split trees (models.stop_trees; 0: no)
    feature_norm: str = "none"  #: how the scene features are normalised for the words (models.cnn.FEATURE_NORMS)
    relation: str = "none"  #: what a word with children reads of where they attend (models.word.RELATIONS)
    exclude_words: tuple = ()  #: leave out every demonstration whose command uses one of these words
    new_word: str = ""  #: few-shot: train only this word's modules from init_model, on its demonstrations


def _targets(demos: list[SceneDemo], frames: list[tuple[int, int]] | None = None):
    """What the frames' loss compares against: the positions (in `frames`) of the frames that
    move, their moves and gripper commands, every frame's auxiliary target. frames None: every
    frame of every demonstration, in order (gathered by concatenation)."""
    if frames is None:
        moving, k = [], 0
        for d in demos:
            moving.append(torch.arange(k, k + d.steps))
            k += d.steps + 1
        return (torch.cat(moving), torch.cat([d.moves for d in demos]), torch.cat([d.grips for d in demos]),
                torch.cat([d.aux for d in demos]))
    moving = [k for k, (b, t) in enumerate(frames) if t < demos[b].steps]
    return (torch.tensor(moving, dtype=torch.long),
            torch.stack([demos[frames[k][0]].moves[frames[k][1]] for k in moving]) if moving else None,
            torch.stack([demos[frames[k][0]].grips[frames[k][1]] for k in moving]) if moving else None,
            torch.stack([demos[b].aux[t] for b, t in frames]))


def _move_terms(outs, targets, aux_weight, grip_weight=1.0):
    """The negative log-likelihood of the demonstrated moves (the gripper's term weighted by
    `grip_weight` where the demonstration opens or closes: 7% of the steps, which a plain
    likelihood lets the head ignore), plus the auxiliary term; and the number of moves."""
    moving, move, grip, aux = targets
    loss = torch.zeros(())
    if len(moving):
        logits = outs.grip_logits[moving]
        loss = -move_log_likelihood(outs.mean[moving], outs.log_std[moving], logits, move, grip).sum()
        if grip_weight != 1.0:
            changes = grip != 0
            if changes.any():
                log_p = torch.log_softmax(logits[changes], 1).gather(1, grip[changes][:, None])
                loss = loss - (grip_weight - 1.0) * log_p.sum()
    if aux_weight > 0:
        loss = loss - aux_weight * (aux * outs.root_logmaps().clamp_min(-27.6)).sum()
    return loss, len(moving)


def frames_loss(net: SceneNet, demos: list[SceneDemo], aux_weight: float, grip_weight: float = 1.0,
                precision: str = "auto"):
    """Every frame of the demonstrations at once, each word's hidden state zero."""
    feats, centres, index, pose, prop, fovea = demo_features(net, demos, precision)
    plans = [clause_plan(d, t) for d in demos for t in range(d.steps + 1)]
    outs = net.forward_frames(plans, feats, centres, index, pose, prop, None, roots_only=True, fovea=fovea)
    return _move_terms(outs, _targets(demos), aux_weight, grip_weight)


def recurrent_loss(net: SceneNet, demos: list[SceneDemo], phase: int, aux_weight: float, grip_weight: float = 1.0,
                   precision: str = "auto"):
    """The loss over whole demonstrations run recurrently (phase 1: moves, phase 2: stop)."""
    total, count = torch.zeros(()), 0
    for frames, _, outs in recurrent_steps(net, demos, precision):
        t = frames[0][1]
        if phase == 1:
            loss, n = _move_terms(outs, _targets(demos, frames), aux_weight, grip_weight)
            total, count = total + loss, count + n
        else:
            logits = outs.stop_logit
            target = torch.stack([demos[b].stop[t] for b, _ in frames])
            total = total + nn.functional.binary_cross_entropy_with_logits(logits, target, reduction="sum")
            count += len(frames)
    return total, count


def _batches(n: int, size: int, seed: int, epoch: int) -> list[list[int]]:
    idx = np.random.default_rng([seed, epoch]).permutation(n).tolist()
    return [idx[k:k + size] for k in range(0, n, size)]


def _save(path: Path, obj) -> None:
    buf = io.BytesIO()
    torch.save(obj, buf)
    write_atomic(path, buf.getvalue())


def _accepts(cfg: SceneTrainConfig):
    """Which commands' demonstrations the training reads (None: all): with a new word, those that
    use it; with excluded words, those that use none of them. `limit` counts the accepted ones."""
    banned, new = set(cfg.exclude_words), cfg.new_word
    if not banned and not new:
        return None
    return lambda tree: (not new or new in tree.words) and not banned & tree.words


def _accepting(cfg: SceneTrainConfig) -> str:
    parts = [f"uses the word {cfg.new_word!r}"] if cfg.new_word else []
    parts += [f"avoids {', '.join(map(repr, cfg.exclude_words))}"] if cfg.exclude_words else []
    return " and ".join(parts)


def word_parameters(net: SceneNet, word: str) -> list[nn.Parameter]:
    """The parameters of `word`'s modules (each arity's; BoW: its one module and its own proposal
    head, BoW having one a word): all that a few-shot training of the word changes."""
    keys = sorted({module_key(w, a).replace("/", "_") if net.arch == "compositional" else w
                   for w, a in WORD_ARITIES if w == word})
    if not keys:
        raise ValueError(f"new word: {word!r} is not a word of the lexicon")
    params = [p for k in keys for p in net.words[k].parameters()]
    if net.arch == "bow":
        params += list(net.heads[word].parameters())
    return params


def _optimiser(net: SceneNet, stop_only: bool, lr: float, cnn_lr_scale: float = 1.0, new_word: str = ""):
    if new_word:  # few-shot: the word's modules learn, nothing else does (not even their stop)
        params = word_parameters(net, new_word)
        ids = {id(p) for p in params}
        for p in net.parameters():
            p.requires_grad_(id(p) in ids)
        return torch.optim.Adam(params, lr=lr)
    for p in net.parameters():
        p.requires_grad_(not stop_only)
    if not stop_only:
        cnn = list(net.cnn.parameters())
        ids = {id(p) for p in cnn}
        groups = [{"params": [p for p in net.parameters() if id(p) not in ids], "lr": lr}]
        if cnn_lr_scale > 0:
            groups.append({"params": cnn, "lr": lr * cnn_lr_scale})
        else:  # frozen: no gradient through the CNN at all
            for p in cnn:
                p.requires_grad_(False)
        return torch.optim.Adam(groups, lr=lr)
    params = [p for name, p in net.named_parameters() if name.startswith("head") or name.startswith("heads")]
    for p in params:
        p.requires_grad_(True)
    return torch.optim.Adam(params, lr=lr)


STAGES = ("frames", "recurrent", "stop")


def train_step(net: SceneNet, opt, batch: list[SceneDemo], stage: str, cfg: SceneTrainConfig,
               ranks: Ranks = Ranks()) -> tuple[float, int]:
    """One optimiser step of `stage` on `batch`, this rank taking its shard of it: the loss summed
    over the batch, divided by the batch's moves (all ranks'), its gradient all-reduced; returns
    (the summed loss, the moves), both over every rank."""
    part = ranks.shard(batch)
    loss, n = torch.zeros(()), 0
    if part and stage == "frames":
        loss, n = frames_loss(net, part, cfg.aux_weight, cfg.grip_weight, cfg.cnn_precision)
    elif part:
        loss, n = recurrent_loss(net, part, 1 if stage == "recurrent" else 2, cfg.aux_weight, cfg.grip_weight,
                                 cfg.cnn_precision)
    total = int(ranks.sum(n))
    opt.zero_grad()
    if loss.requires_grad:
        (loss / max(total, 1)).backward()
    params = [p for p in net.parameters() if p.requires_grad]
    ranks.all_reduce_gradients(params)
    nn.utils.clip_grad_norm_(params, cfg.clip)
    opt.step()
    return ranks.sum(loss.item()), total


def train_scene(data: str | Path, out: str | Path, cfg: SceneTrainConfig, val_data: str | Path | None = None,
                resume: bool = False, progress: bool = True, command: str = "", demos=None, val=None,
                val_episodes: list[dict] | None = None, extra_data: str | Path | list | None = None,
                ranks: Ranks | None = None) -> dict:
    """Trains a scene network; after every epoch the diagnostics on `val` (demonstrations) and,
    with `val_episodes`, at those episodes' start states and driving from them. Under torchrun
    (`ranks`, by default from the environment) every rank trains on its shard of each batch;
    rank 0 alone writes the checkpoints, the record and the model, and a checkpoint resumes
    with any number of ranks (the batches are the same, only their sharding differs)."""
    from .diagnostics import diagnose

    ranks = ranks or from_environment()
    progress = progress and ranks.main
    torch.set_num_threads(cfg.threads)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ckpt = out / "checkpoint.pt"
    if cfg.new_word and not cfg.init_model:
        raise ValueError("new word: give the model whose lexicon it joins (init_model)")
    accept = _accepts(cfg)
    if demos is None:
        demos = load_scene_demos(data, cfg.limit, progress, accept)
        if accept is not None and not demos:
            raise FileNotFoundError(f"{data}: no demonstration {_accepting(cfg)}")
    elif accept is not None:
        demos = [d for d in demos if accept(parse_sexpr(d.tree))][:cfg.limit]
    extras = [] if not extra_data else [extra_data] if isinstance(extra_data, (str, Path)) else list(extra_data)
    for folder in extras:  # e.g. demonstrations from the planner's states (langrrt demos --from-model)
        demos = demos + load_scene_demos(folder, None, progress, accept)
    if val is None and val_data:
        val = load_scene_demos(val_data, cfg.val_limit, progress)
    torch.manual_seed(cfg.seed)
    random.seed(cfg.seed)
    net = build_network(cfg)
    ranks.broadcast_parameters(net)
    record = {"command": command, "data": str(data), "extra_data": ",".join(map(str, extras)), "val_data": str(val_data or ""), "demonstrations": len(demos),
              "config": asdict(cfg), "epochs": [], "view": "scene", "cnn_bf16": cnn_bf16(cfg.cnn_precision),
              "world_size": ranks.world}
    stage, epoch, elapsed = 0, 0, 0.0
    resuming = resume and ckpt.exists()
    if cfg.init_model and not resuming:
        _initialise(net, cfg)
        record["init_model"] = cfg.init_model
    if not resuming and (cfg.backbone or cfg.pretrain_minutes):
        record["backbone"] = _backbone(net, cfg, out, progress, ranks)
    opt = _optimiser(net, False, cfg.lr, cfg.backbone_lr_scale, cfg.new_word)
    if resuming:
        ck = torch.load(ckpt, map_location="cpu", weights_only=True)
        net.load_state_dict(ck["model"])
        stage, epoch, elapsed = ck["stage"], ck["epoch"], ck["elapsed"]
        opt = _optimiser(net, STAGES[stage] == "stop", cfg.stop_lr if STAGES[stage] == "stop" else cfg.lr,
                         cfg.backbone_lr_scale, cfg.new_word)
        opt.load_state_dict(ck["optim"])
        torch.set_rng_state(ck["torch_rng"])
        record = json.loads(ck["record"])
        record.setdefault("resumed", []).append({"command": command, "config": asdict(cfg), "at": [STAGES[stage], epoch],
                                                 "world_size": ranks.world})
    # (a new word's modules have no stop of their own: the stop stage, which trains the heads, is skipped)
    plan_epochs = [cfg.epochs_frames, cfg.epochs_recurrent, 0 if cfg.new_word else cfg.epochs_stop]
    while stage < len(STAGES):
        name = STAGES[stage]
        while epoch < plan_epochs[stage]:
            net.train()
            order = _batches(len(demos), cfg.batch if name == "frames" else cfg.recurrent_batch, cfg.seed,
                             100 * stage + epoch)
            t0, steps, running = time.perf_counter(), 0, 0.0
            bar = tqdm(order, desc=f"{name} {epoch + 1}/{plan_epochs[stage]}", disable=not progress, leave=False)
            for k, b in enumerate(bar):
                loss, n = train_step(net, opt, [demos[i] for i in b], name, cfg, ranks)
                steps += n
                v = loss / max(n, 1)
                running = 0.95 * running + 0.05 * v if k else v
                bar.set_postfix(loss=f"{running:.3f}")
                if cfg.minutes and ranks.any(elapsed + time.perf_counter() - t0
                                             > 60 * cfg.minutes * (stage + 1) / len(STAGES)):
                    break
            seconds = time.perf_counter() - t0
            elapsed += seconds
            epoch += 1
            entry = {"stage": name, "epoch": epoch, "loss": round(running, 4), "seconds": round(seconds, 1),
                     "elapsed_minutes": round(elapsed / 60, 2), "steps_per_s": round(steps / max(seconds, 1e-9), 1)}
            if (val or val_episodes) and ranks.main:
                entry["diagnostics"] = diagnose(net, val or [], val_episodes)
            record["epochs"].append(entry)
            if cfg.minutes and ranks.any(elapsed > 60 * cfg.minutes * (stage + 1) / len(STAGES)):
                epoch = plan_epochs[stage]  # the stage's time is spent: no more (one-batch) epochs of it
            if ranks.main:
                _save(ckpt, {"model": net.state_dict(), "optim": opt.state_dict(), "stage": stage, "epoch": epoch,
                             "elapsed": elapsed, "torch_rng": torch.get_rng_state(), "record": json.dumps(record)})
            ranks.barrier()  # (the other ranks wait out rank 0's diagnostics and checkpoint)
        stage, epoch = stage + 1, 0
        if stage < len(STAGES):
            opt = _optimiser(net, STAGES[stage] == "stop", cfg.stop_lr if STAGES[stage] == "stop" else cfg.lr,
                             cfg.backbone_lr_scale, cfg.new_word)
    if ranks.main and cfg.stop_trees > 0:
        from .stop_trees import collect_trees, fit_stop

        net.eval()
        record["stop_trees"] = fit_stop(net, collect_trees(net, cfg.stop_trees, progress=progress))
        if progress:
            print(f"stop on {cfg.stop_trees} train-split trees: {json.dumps(record['stop_trees'])}")
    if ranks.main:
        _save(out / "model.pt", {"arch": cfg.arch, "view": "scene", "word_scene": cfg.word_scene, "cnn": cfg.cnn,
                                 "cnn_geometry": type(net.cnn).GEOMETRY, "fovea": cfg.fovea, "ceiling": cfg.ceiling,
                                 "features_ceiling": cfg.features_ceiling, "feature_scale": cfg.feature_scale,
                                 "readout": cfg.readout, "feature_norm": cfg.feature_norm,
                                 "relation": cfg.relation, "stop": cfg.stop, "model": net.state_dict()})
        write_atomic(out / "training.json", (json.dumps(record, indent=1) + "\n").encode())
        if val or val_episodes:
            learning_curves(record, out / "curves.png")
    ranks.barrier()
    return record


def build_network(cfg: SceneTrainConfig) -> SceneNet:
    """The untrained network `cfg` describes (a ceiling or features-ceiling model where it says so)."""
    if cfg.ceiling and cfg.features_ceiling:
        raise ValueError("ceiling and features ceiling: give one (the maps, or the features, from the world)")
    args = (cfg.arch, cfg.word_scene, cfg.cnn, cfg.fovea, cfg.readout)
    if cfg.ceiling:
        from .ceiling import CeilingNet

        return CeilingNet(*args, feature_norm=cfg.feature_norm, relation=cfg.relation, stop=cfg.stop)
    if cfg.features_ceiling:
        from .features_ceiling import FeaturesCeilingNet

        return FeaturesCeilingNet(*args, feature_norm=cfg.feature_norm, relation=cfg.relation, stop=cfg.stop,
                                  feature_scale=cfg.feature_scale)
    return SceneNet(*args, feature_norm=cfg.feature_norm, relation=cfg.relation, stop=cfg.stop)


def init_mismatch(other: SceneNet, cfg: SceneTrainConfig) -> str | None:
    """Why a model cannot start a training of `cfg` (another architecture, word module, CNN or
    fovea), or None."""
    if other.ceiling != cfg.ceiling:
        return "a ceiling model and a network that learns its maps do not share weights this way"
    if other.exact_features != cfg.features_ceiling:
        return "a features-ceiling model and a network with a scene CNN do not share weights this way"
    if other.relation != cfg.relation:
        return f"its words read --relation {other.relation}, this training's {cfg.relation}"
    if (other.arch, other.word_scene, other.cnn_name, other.uses_fovea) == (cfg.arch, cfg.word_scene, cfg.cnn, cfg.fovea):
        return None  # (another head's readout is fine: the head starts afresh, the rest from the model)
    return (f"a {other.arch} / --word-scene {other.word_scene} / --cnn {other.cnn_name} model"
            f"{' with a fovea' if other.uses_fovea else ' without a fovea'}, not this training's")


def _initialise(net: SceneNet, cfg: SceneTrainConfig) -> None:
    """net's weights from the model in `cfg.init_model`, which must be of the training's kind
    (the command line says why not before it starts: init_mismatch)."""
    from .loading import load_model

    other = load_model(cfg.init_model)
    why = init_mismatch(other, cfg)
    if why:
        raise ValueError(f"init model {cfg.init_model}: {why}")
    if (other.readout, other.stop) == (cfg.readout, cfg.stop):
        net.load_state_dict(other.state_dict())
        return
    # Another head readout or stop: everything but the heads from the model, the heads as they start.
    state = {k: v for k, v in other.state_dict().items() if not k.startswith(("head.", "heads."))}
    missing, unexpected = net.load_state_dict(state, strict=False)
    assert not unexpected and all(k.startswith(("head.", "heads.")) for k in missing), (missing, unexpected)


def _backbone(net: SceneNet, cfg: SceneTrainConfig, out: Path, progress: bool, ranks: Ranks) -> dict:
    """The scene CNN's starting weights: a backbone file (`cfg.backbone`), or pretrained here on the
    train split's dense labels (`cfg.pretrain_minutes`, written to OUT/backbone.pt, which a rerun
    reads instead of pretraining again); returns what the record says of it, with the label
    probe's localisation on held-out test-split maps (what the features hold, for the words'
    object accuracy to be read beside)."""
    from .pretrain import load_backbone, load_into, load_labelled_maps, localisation, pretrain_backbone, save_backbone

    path = Path(cfg.backbone) if cfg.backbone else out / "backbone.pt"
    if cfg.backbone or path.exists():
        data = load_backbone(str(path), cfg.cnn)
        load_into(net.cnn, data)
        info = dict(data["info"])
    else:
        if hasattr(net.cnn, "BACKBONE"):
            raise ValueError(f"--cnn {cfg.cnn} reads a pretrained label head: give --backbone FILE (a --cnn "
                             f"{type(net.cnn).BACKBONE} --pretrain-minutes run's OUT/backbone.pt)")
        if ranks.main:  # one rank pretrains; the others receive its weights
            bar = (lambda r: tqdm(r, desc="maps for pretraining", leave=False)) if progress else None
            maps = load_labelled_maps("train", 1, cfg.pretrain_maps, bar)
            head, steps = pretrain_backbone(net.cnn, maps, cfg.pretrain_minutes, seed=cfg.seed)
            held = load_labelled_maps("test", 2, 400)
            info = {"cnn": cfg.cnn, "pretrained_minutes": cfg.pretrain_minutes, "steps": steps,
                    "train_maps": cfg.pretrain_maps, "labels": "dense (shape, colour, size at each object's cell)",
                    "probe": localisation(net.cnn, head, held), "probe_maps": "test split, seed 2, 400 maps"}
            save_backbone(net.cnn, str(path), info, head)
        ranks.broadcast_parameters(net)
        info = load_backbone(str(path), cfg.cnn)["info"] if not ranks.main else info
    return {"file": str(path), "lr_scale": cfg.backbone_lr_scale, **info}


def learning_curves(record: dict, path: str | Path) -> None:
    """The diagnostics per epoch (matplotlib, PNG): the proposal beside its trivial baseline, which
    object the maps pick out beside chance, and (with validation episodes) the closed-loop reach."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    eps = [e for e in record["epochs"] if "diagnostics" in e]
    x = [e["elapsed_minutes"] for e in eps]
    get = lambda e, *keys: _dig(e["diagnostics"], keys)  # noqa: E731
    fig, ax = plt.subplots(1, 3, figsize=(13, 3.6))
    ax[0].plot(x, [get(e, "direction_agreement") for e in eps], "o-", label="direction agreement")
    ax[0].plot(x, [get(e, "direction_agreement_baseline") for e in eps], ":", label="constant full step ahead")
    ax[0].plot(x, [get(e, "stop_auc") for e in eps], "s--", label="stop AUC")
    ax[0].set_ylim(-0.2, 1.0)
    ax[0].legend(loc="lower right", fontsize=8)
    ax[0].set_title("proposal (demonstration states)")
    where = "start" if any(get(e, "start") for e in eps) else None
    for kind, style in (("patient_phrase", "o-"), ("clause_root", "s-"), ("noun", "^-"), ("colour", "v-")):
        ys = [get(e, *((where,) if where else ()), "object_accuracy", kind) for e in eps]
        ax[1].plot(x, ys, style, label=kind.replace("_", " "))
    ax[1].plot(x, [get(e, *((where,) if where else ()), "object_chance", "patient_phrase") for e in eps], ":",
               label="chance (patient)")
    ax[1].set_ylim(0, 1)
    ax[1].legend(loc="upper left", fontsize=8)
    ax[1].set_title("object accuracy (" + ("episode starts" if where else "demonstration states") + ")")
    reach = [get(e, "start", "closed_loop_reach", "all") for e in eps]
    if any(r is not None for r in reach):
        ax[2].plot(x, reach, "o-", label="closed-loop reach, all verbs")
        ax[2].set_ylim(0, 1)
    ax[2].plot(x, [get(e, "referent_attention_root") for e in eps], "s--", label="root's mass near the patient")
    ax[2].legend(loc="upper left", fontsize=8)
    ax[2].set_title("driving and attention")
    for a in ax:
        a.set_xlabel("training time (min)")
    fig.suptitle(f"{record['config']['arch']} on the scene view: {record['demonstrations']} demonstrations")
    fig.tight_layout()
    from ..render import save_figure

    save_figure(fig, path)


def _dig(d, keys):
    """d[k0][k1]... or None where a key is missing (older records lack the newer diagnostics)."""
    for k in keys:
        if not isinstance(d, dict) or k not in d or d[k] is None:
            return None
        d = d[k]
    return d


__all__ = ["SceneTrainConfig", "frames_loss", "init_mismatch", "learning_curves", "recurrent_loss", "train_scene", "train_step"]
