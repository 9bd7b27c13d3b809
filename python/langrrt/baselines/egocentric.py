"""The retired egocentric network, kept as `langrrt bench`'s baseline only (training throughput
and cost per tree node beside the scene network's): the first design, a 64 x 64 egocentric view
4 m across (`World.observe`), a shared CNN to a 16 x 16 grid, word modules with grayscale maps,
and a proposal head on the root's map. Nothing ships it and nothing trains it any more; git
history keeps its trainer and its diagnostics.

- `SharedCNN`: observation (B, 64, 64, 3) uint8 + proprioception (B, 2) -> F (B, C, 16, 16);
- `WordModule`: a word's attention over F weighted by its children's maps and its hidden state;
- `ProposalHead`: root map and hidden state -> move distribution, gripper logits, stop logit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import List, Tuple

import numpy as np
import torch
from torch import Tensor, nn

from .. import _core
from ..language.tree import parse_sexpr
from ..models.basics import (
    GRIPPER,
    MOVE_SCALE,
    WORD_ARITIES,
    Plan,
    confidence_from_spread,
    module_key,
    move_log_likelihood,
)
from ..models.guide import node_answer
from ..models.network import Output
from ..models.view import proprio_of

C_LEARNED = 32  #: learned channels of F
C_FEATURES = C_LEARNED + 2  #: channels of F: the learned ones and the two coordinate channels
GRID = 16  #: F is GRID x GRID
HIDDEN = 64  #: a word's hidden state
ATTENTION = 16  #: width of the attention network
LOGIT_GAIN = 5.0  #: attention logits' gain: maps with contrast from the start, learning at a useful pace
CENTROID_GAIN = 2.0  #: initial move mean per unit of the attention centroid (half a view away: a full step)


def _coordinates(grid: int) -> Tensor:
    """(2, grid, grid): x (across, robot's right positive) and y (up the image, ahead) in [-1, 1]."""
    r = torch.linspace(-1.0, 1.0, grid)
    return torch.stack([r[None, :].expand(grid, grid), -r[:, None].expand(grid, grid)])


class SharedCNN(nn.Module):
    def __init__(self, channels: int = C_LEARNED, grid: int = GRID):
        super().__init__()
        self.b1 = nn.Conv2d(5, 16, 1)
        self.b5 = nn.Conv2d(5, 16, 5, padding=2)
        self.b7 = nn.Conv2d(5, 16, 7, padding=3)
        self.down = nn.Conv2d(48, channels, 3, stride=2, padding=1)
        self.register_buffer("coords", _coordinates(grid), persistent=False)

    def forward(self, image: Tensor, proprio: Tensor) -> Tensor:
        x = (image.permute(0, 3, 1, 2).float() - 128.0) / 64.0  # (B, 3, 64, 64), centred: the contrast is the signal
        x = nn.functional.avg_pool2d(x, 2)  # (B, 3, 32, 32)
        p = proprio.float()[:, :, None, None].expand(-1, -1, x.shape[2], x.shape[3])
        x = torch.cat([x, p], 1)
        x = torch.relu(torch.cat([self.b1(x), self.b5(x), self.b7(x)], 1))
        f = torch.relu(self.down(x))
        return torch.cat([f, self.coords[None].expand(f.shape[0], -1, -1, -1)], 1)  # (B, C, 16, 16)


class WordModule(nn.Module):
    def __init__(self, arity: int, channels: int = C_FEATURES, hidden: int = HIDDEN, width: int = ATTENTION):
        super().__init__()
        self.arity = arity
        self.logit_gain = LOGIT_GAIN
        self.own = nn.Conv2d(channels, width, 1)  # F itself (every word sees the scene)
        self.children_in = nn.ModuleList([nn.Conv2d(channels, width, 1) for _ in range(arity)])
        self.from_hidden = nn.Linear(hidden, width)
        self.out = nn.Conv2d(width, 1, 1)
        self.cell = nn.GRUCell(channels, hidden)
        for name, p in self.cell.named_parameters():  # orthogonal recurrent weights (DeRRT)
            if "weight_hh" in name:
                for k in range(3):
                    nn.init.orthogonal_(p.data[k * hidden:(k + 1) * hidden])

    def forward(self, features: Tensor, child_maps: List[Tensor], h: Tensor) -> Tuple[Tensor, Tensor]:
        """features (B, C, G, G), child maps [(B, G*G)] x arity, hidden (B, H) ->
        (this word's attention map (B, G*G), values in (0, 1); new hidden (B, H))."""
        b, c, g, _ = features.shape
        z = self.own(features) + self.from_hidden(h)[:, :, None, None]
        for i, conv in enumerate(self.children_in):
            z = z + conv(features * child_maps[i].view(b, 1, g, g))
        logits = self.logit_gain * self.out(torch.relu(z)).view(b, g * g)
        if self.arity > 0:
            # The first child is what this word is about (the noun a modifier narrows, the object a
            # relation locates or a verb acts on): its map passes through, in logits, and the word
            # learns what to add. Composition then works from the start, and the demonstrated
            # moves reach the leaves' maps directly.
            first = child_maps[0].clamp(1e-4, 1.0 - 1e-4)
            logits = logits + torch.log(first) - torch.log1p(-first)
        attention = torch.sigmoid(logits)
        pooled = torch.bmm(features.view(b, c, g * g), attention[:, :, None]).squeeze(2) / float(g * g)  # (B, C)
        return attention, self.cell(pooled, h)


class ProposalHead(nn.Module):
    def __init__(self, hidden: int = HIDDEN, grid: int = GRID):
        super().__init__()
        self.cells = grid * grid
        self.linear = nn.Linear(hidden + self.cells, 10)
        # The mean move starts as the attended point (the normalised map's centroid): ahead in the
        # image is forward, left is the robot's left. Only a starting point, learnt away as needed.
        with torch.no_grad():
            x, y = _coordinates(grid).view(2, self.cells)
            self.linear.weight[0, hidden:] = CENTROID_GAIN * y / self.cells
            self.linear.weight[1, hidden:] = -CENTROID_GAIN * x / self.cells

    def forward(self, h: Tensor, attention: Tensor) -> Tuple[Tensor, Tensor, Tensor, Tensor]:
        """hidden (B, H), attention map (B, G*G) -> (mean (B, 3), log std (B, 3), gripper logits (B, 3),
        stop logit (B,))."""
        where = attention * (float(self.cells) / (attention.sum(1, keepdim=True) + 1e-6))  # mean 1 over the grid
        y = self.linear(torch.cat([h, where], 1))
        return y[:, 0:3], y[:, 3:6].clamp(-5.0, 2.0), y[:, 6:9], y[:, 9]


class CompositionalNet(nn.Module):
    arch = "compositional"

    def __init__(self):
        super().__init__()
        self.cnn = SharedCNN()
        self.words = nn.ModuleDict({module_key(w, a).replace("/", "_"): WordModule(a) for w, a in WORD_ARITIES})
        self.head = ProposalHead()

    def initial_hidden(self, plan: Plan, batch: int) -> Tensor:
        return torch.zeros(plan.words, batch, HIDDEN)

    def step(self, plan: Plan, image: Tensor, proprio: Tensor, hidden: Tensor) -> Output:
        return self.words_step(plan, self.cnn(image, proprio), hidden)

    def words_step(self, plan: Plan, features: Tensor, hidden: Tensor) -> Output:
        """The word modules on feature maps already computed (shared by every tree in a batch)."""
        maps: List[Tensor] = []
        new_h = []
        for i, key in enumerate(plan.keys):
            module = self.words[key.replace("/", "_")]
            a, h = module(features, [maps[j] for j in plan.children[i]], hidden[i])
            maps.append(a)
            new_h.append(h)
        h = torch.stack(new_h)
        mean, log_std, grip, stop = self.head(h[-1], maps[-1])  # the root is last in post-order
        return Output(mean, log_std, grip, stop, h, maps)


@dataclass
class Demo:
    tree: str
    plans: tuple  #: Plan per clause
    images: torch.Tensor  #: (T+1, 64, 64, 3) uint8
    proprio: torch.Tensor  #: (T+1, 2)
    moves: torch.Tensor  #: (T, 3) normalised to [-1, 1]
    grips: torch.Tensor  #: (T,) 0 keep, 1 open, 2 close
    clause: torch.Tensor  #: (T+1,) the clause each state works on
    stop: torch.Tensor  #: (T+1,) 1 where the state completes its clause
    # For the diagnostics only (evaluation reads them; training never does):
    verbs: tuple = ()  #: each clause's verb
    robot: torch.Tensor | None = None  #: (T+1, 3) the robot's pose at each state
    patient: torch.Tensor | None = None  #: (T+1, 3) x, y and radius of the patient of the clause each state works on

    @property
    def steps(self) -> int:
        return int(self.moves.shape[0])


def load_demos(folder, limit: int | None = None) -> list:
    """The demonstrations of `folder` with their egocentric observations rendered."""
    from pathlib import Path

    from ..models.data import clause_progress, read_demo

    out = []
    for f in sorted(Path(folder).glob("*.json"))[:limit]:
        d, ep, world, states = read_demo(f)
        clause, stop = clause_progress(world, ep["tree"], states)
        tree = parse_sexpr(ep["tree"])
        moves = np.array([m[:3] for m in d["moves"]], dtype=np.float64).reshape(-1, 3) / MOVE_SCALE
        out.append(Demo(
            tree=ep["tree"], plans=tuple(Plan.of(c) for c in tree.clauses),
            images=torch.from_numpy(world.observe_batch(states)),
            proprio=torch.from_numpy(np.stack([world.proprio(s) for s in states])),
            moves=torch.from_numpy(moves.astype(np.float32)),
            grips=torch.tensor([GRIPPER[m[3]] for m in d["moves"]], dtype=torch.long),
            clause=torch.tensor(clause, dtype=torch.long), stop=torch.tensor(stop, dtype=torch.float32)))
    return out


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


class ModelGuide(_core.Guide):
    def __init__(self, net: torch.nn.Module, tree: str):
        super().__init__()
        self.net = net.eval()
        self.plans = [Plan.of(c) for c in parse_sexpr(tree).clauses]
        self.needs_observation = True

    @torch.no_grad()
    def outputs(self, queries):
        """The network's raw outputs for a batch of queries, grouped by clause: a list of
        (clause, indices, Output) — what `evaluate` turns into answers."""
        groups: dict[int, list[int]] = {}
        for i, (parent, obs, move, clause, state) in enumerate(queries):
            groups.setdefault(min(clause, len(self.plans) - 1), []).append(i)
        result = []
        for clause, idx in groups.items():
            plan = self.plans[clause]
            hidden = []
            for i in idx:
                parent = queries[i][0]
                if parent is not None and parent[0] == clause:
                    hidden.append(parent[1])
                else:
                    hidden.append(torch.zeros(plan.words, 64))
            image = torch.from_numpy(np.stack([queries[i][1] for i in idx]))
            proprio = torch.from_numpy(np.array([proprio_of(queries[i][4]) for i in idx], dtype=np.float32))
            out = self.net.step(plan, image, proprio, torch.stack(hidden, 1))
            result.append((clause, idx, out))
        return result

    def evaluate(self, queries):
        answers = [None] * len(queries)
        for clause, idx, out in self.outputs(queries):
            stop = torch.sigmoid(out.stop_logit).tolist()
            conf = confidence_from_spread(out.log_std).tolist()
            mean, log_std = out.mean.tolist(), out.log_std.tolist()
            log_grip = torch.log_softmax(out.grip_logits, 1).tolist()
            std = out.log_std.exp().tolist()
            grip = torch.softmax(out.grip_logits, 1).tolist()
            for k, i in enumerate(idx):
                parent, _, move, _, _ = queries[i]
                answers[i] = node_answer(parent, move, clause, out.hidden[:, k].clone(), mean[k], log_std[k], std[k], log_grip[k],
                                     grip[k], stop[k], conf[k])
        return answers


__all__ = ["CompositionalNet", "Demo", "ModelGuide", "ProposalHead", "SharedCNN", "WordModule", "batch_loss", "load_demos"]
