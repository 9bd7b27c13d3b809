"""`langrrt train`: two-phase training from demonstrations (command, path) alone.

Phase 1: CNN, lexicon and proposal trained to maximise the likelihood of the demonstrated moves
and gripper commands (Adam, lr 1e-3). Phase 2: all of that frozen, the proposal layer fine-tuned
for the stop probability only (binary cross-entropy: the state completing a clause positive,
every other state negative; Adam, lr 1e-3). Demonstrations with the same tree are batched
together and run step by step along their paths, each word's hidden state carried forward.

Checkpoints (`checkpoint.pt`) are written atomically after every epoch with the optimiser and
random state; `--resume` redoes the interrupted epoch from the last checkpoint in the same order
(epoch orders are drawn from the seed and the epoch), so a killed run continues exactly. Files are
read back with `torch.load(weights_only=True)`.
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
from .data import Demo, load_demos
from .modules import move_log_likelihood
from .networks import build


@dataclass
class TrainConfig:
    arch: str = "compositional"
    epochs_phase1: int = 4  #: passes over the demonstrations, phase 1
    epochs_phase2: int = 1  #: passes, phase 2
    batch: int = 8  #: demonstrations per batch (any trees, similar lengths)
    lr: float = 1e-3  #: Adam, both phases
    seed: int = 0  #: initialisation and batch order
    limit: int | None = None  #: use only the first N demonstrations
    val_episodes: int = 20  #: held-out train-distribution episodes planned at the end of each phase
    val_seed: int = 99  #: their seed (the demonstrations use other seeds)
    val_nodes: int = 500  #: planner budget for validation
    threads: int = 2  #: torch threads
    halt_after: int | None = None  #: stop after this many epochs in all, as a killed run would (tests)


def batches(demos: list[Demo], size: int, seed: int, epoch: int) -> list[list[int]]:
    """Batches of demonstrations of similar length (any trees: the CNN, the costly part, runs on
    every image of a step at once, the word modules per tree), in an order drawn from (seed, epoch)."""
    rng = np.random.default_rng([seed, epoch])
    idx = np.arange(len(demos))
    rng.shuffle(idx)
    idx = sorted(idx.tolist(), key=lambda i: demos[i].steps)  # stable: shuffled within a length
    out = [idx[k:k + size] for k in range(0, len(idx), size)]
    order = rng.permutation(len(out))
    return [out[k] for k in order]


def batch_loss(net: nn.Module, demos: list[Demo], phase: int) -> tuple[torch.Tensor, int]:
    """Summed loss over every step of a batch of demonstrations, and the number of terms."""
    # Hidden states per (demonstration, clause), created when first needed.
    hidden: dict[tuple[int, int], torch.Tensor] = {}
    total = torch.zeros(())
    count = 0
    horizon = max(d.steps for d in demos)
    for t in range(horizon + 1):
        alive = [b for b, d in enumerate(demos) if t <= d.steps]
        features = net.cnn(torch.stack([demos[b].images[t] for b in alive]),
                           torch.stack([demos[b].proprio[t] for b in alive]))
        groups: dict[tuple[str, int], list[int]] = {}
        for k, b in enumerate(alive):
            groups.setdefault((demos[b].tree, int(demos[b].clause[t])), []).append(k)
        for (_, c), ks in groups.items():
            bs = [alive[k] for k in ks]
            plan = demos[bs[0]].plans[c]
            h = torch.stack([hidden.get((b, c), torch.zeros(plan.words, 64)) for b in bs], 1)
            out = net.words_step(plan, features[torch.tensor(ks)], h)
            for j, b in enumerate(bs):
                hidden[(b, c)] = out.hidden[:, j]
            if phase == 1:
                moving = [j for j, b in enumerate(bs) if t < demos[b].steps]
                if moving:
                    mk = torch.tensor(moving)
                    move = torch.stack([demos[bs[j]].moves[t] for j in moving])
                    grip = torch.stack([demos[bs[j]].grips[t] for j in moving])
                    ll = move_log_likelihood(out.mean[mk], out.log_std[mk], out.grip_logits[mk], move, grip)
                    total = total - ll.sum()
                    count += len(moving)
            else:
                target = torch.stack([demos[b].stop[t] for b in bs])
                total = total + nn.functional.binary_cross_entropy_with_logits(out.stop_logit, target, reduction="sum")
                count += len(bs)
    return total, count


def _save(path: Path, obj) -> None:
    buf = io.BytesIO()
    torch.save(obj, buf)
    write_atomic(path, buf.getvalue())


def load_checkpoint(path: str | Path) -> dict:
    return torch.load(path, map_location="cpu", weights_only=True)


def _optimiser(net: nn.Module, phase: int, lr: float) -> torch.optim.Optimizer:
    if phase == 1:
        for p in net.parameters():
            p.requires_grad_(True)
        return torch.optim.Adam(net.parameters(), lr=lr)
    for p in net.parameters():
        p.requires_grad_(False)
    heads = [m for name, m in net.named_modules() if name.endswith("head") and hasattr(m, "linear")]
    params = []
    for h in heads:
        for p in h.parameters():
            p.requires_grad_(True)
            params.append(p)
    return torch.optim.Adam(params, lr=lr)


def validate(net: nn.Module, cfg: TrainConfig) -> dict:
    """Success of the network as planner guide on held-out train-distribution episodes."""
    from ..planning import plan
    from ..scenario import generate_episode
    from .guide import ModelGuide

    if cfg.val_episodes <= 0:
        return {"episodes": 0}
    wins = 0
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # batch-1 inference, as langrrt.plan does with a model
    try:
        for i in range(cfg.val_episodes):
            ep = generate_episode("train", cfg.val_seed, i)
            wins += bool(plan(ep, guide=ModelGuide(net, ep["tree"]), nodes=cfg.val_nodes, seed=0).success)
    finally:
        torch.set_num_threads(threads)
    net.train()
    return {"episodes": cfg.val_episodes, "seed": cfg.val_seed, "nodes": cfg.val_nodes,
            "success_rate": round(wins / cfg.val_episodes, 3)}


def train(data: str | Path, out: str | Path, cfg: TrainConfig, resume: bool = False, progress: bool = True,
          demos: list[Demo] | None = None, command: str = "") -> dict:
    torch.set_num_threads(cfg.threads)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ckpt_path = out / "checkpoint.pt"
    demos = demos if demos is not None else load_demos(data, cfg.limit, progress)
    torch.manual_seed(cfg.seed)
    random.seed(cfg.seed)
    net = build(cfg.arch)
    record = {"command": command, "data": str(data), "demonstrations": len(demos), "config": asdict(cfg),
              "phases": {"1": [], "2": []}, "validation": {}}
    phase, epoch = 1, 0
    opt = _optimiser(net, 1, cfg.lr)
    if resume and ckpt_path.exists():
        ck = load_checkpoint(ckpt_path)
        net.load_state_dict(ck["model"])
        phase, epoch = ck["phase"], ck["epoch"]
        opt = _optimiser(net, phase, cfg.lr)
        opt.load_state_dict(ck["optim"])
        torch.set_rng_state(ck["torch_rng"])
        record = json.loads(ck["record"])
    plan_epochs = {1: cfg.epochs_phase1, 2: cfg.epochs_phase2}
    done_epochs = 0
    while phase <= 2:
        while epoch < plan_epochs[phase]:
            net.train()
            order = batches(demos, cfg.batch, cfg.seed, 1000 * phase + epoch)
            t0, steps, running = time.perf_counter(), 0, 0.0
            bar = tqdm(order, desc=f"phase {phase} epoch {epoch + 1}/{plan_epochs[phase]}", disable=not progress,
                       leave=False)
            for k, b in enumerate(bar):
                loss, n = batch_loss(net, [demos[i] for i in b], phase)
                opt.zero_grad()
                (loss / max(n, 1)).backward()
                nn.utils.clip_grad_norm_([p for p in net.parameters() if p.requires_grad], 5.0)
                opt.step()
                steps += n
                value = loss.item() / max(n, 1)
                running = 0.98 * running + 0.02 * value if k else value
                bar.set_postfix(loss=f"{running:.3f}")
            seconds = time.perf_counter() - t0
            epoch += 1
            record["phases"][str(phase)].append({"epoch": epoch, "loss": round(running, 4),
                                                 "steps_per_s": round(steps / max(seconds, 1e-9), 1)})
            _save(ckpt_path, {"model": net.state_dict(), "optim": opt.state_dict(), "phase": phase, "epoch": epoch,
                              "torch_rng": torch.get_rng_state(), "record": json.dumps(record)})
            done_epochs += 1
            if cfg.halt_after is not None and done_epochs >= cfg.halt_after:
                return record
        record["validation"][str(phase)] = validate(net, cfg)
        phase, epoch = phase + 1, 0
        if phase <= 2:
            opt = _optimiser(net, phase, cfg.lr)
            _save(ckpt_path, {"model": net.state_dict(), "optim": opt.state_dict(), "phase": phase, "epoch": 0,
                              "torch_rng": torch.get_rng_state(), "record": json.dumps(record)})
    _save(out / "model.pt", {"arch": cfg.arch, "model": net.state_dict()})
    write_atomic(out / "training.json", (json.dumps(record, indent=1) + "\n").encode())
    return record


def load_model(folder: str | Path) -> nn.Module:
    """The network saved by `train` in `folder` (model.pt), read with weights_only=True."""
    path = Path(folder) / "model.pt"
    if not path.exists():
        raise FileNotFoundError(f"{folder}: no model.pt")
    ck = torch.load(path, map_location="cpu", weights_only=True)
    if ck.get("view") == "scene":
        from .scene_train import load_scene_model

        return load_scene_model(ck)
    net = build(ck["arch"])
    net.load_state_dict(ck["model"])
    return net.eval()


def steps_per_second(arch: str = "compositional", demos: int = 16, steps: int = 12, seconds: float = 2.0) -> float:
    """Phase-1 training throughput (demonstration steps per second) on synthetic demonstrations
    of six-word trees: what `langrrt bench` reports."""
    from ..language import parse
    from .data import Demo
    from .networks import Plan

    torch.manual_seed(0)
    torch.set_num_threads(2)
    tree = parse("grab the orange ball below the black triangle").tree
    rng = np.random.default_rng(0)
    batch = [Demo(str(tree), (Plan.of(tree),), torch.from_numpy(rng.integers(0, 255, (steps + 1, 64, 64, 3), dtype=np.uint8)),
                  torch.rand(steps + 1, 2), torch.rand(steps, 3) * 2 - 1, torch.randint(0, 3, (steps,)),
                  torch.zeros(steps + 1, dtype=torch.long), torch.zeros(steps + 1)) for _ in range(demos)]
    net = build(arch)
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    done, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds or done == 0:
        loss, n = batch_loss(net, batch, 1)
        opt.zero_grad()
        (loss / n).backward()
        opt.step()
        done += n
    return done / (time.perf_counter() - t0)


__all__ = ["TrainConfig", "batch_loss", "batches", "load_checkpoint", "load_model", "steps_per_second", "train",
           "validate"]
