"""The networks assembled per command: the compositional network (ours) and the BoW baseline.

Both evaluate one clause of a command at a time (`seq` commands switch clause when the planner
says so) on a batch of tree nodes sharing the clause, and keep their recurrent state as one
tensor per tree node: (words of the clause, B, H) hidden states.

- `CompositionalNet`: word modules arranged like the clause's parse, children before parents;
  each word gets its children's attention maps; the proposal head reads the root word's map and
  state.
- `BowNet`: one independent word network per word of the clause (a leaf word module of its own:
  attention over F and a GRU, and its own proposal head; no links between words); the
  predictions are combined as a product of experts (precision-weighted Gaussian means, summed
  gripper and stop logits).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import List, Tuple

import torch
from torch import Tensor, nn

from ..language.lexicon import CLASSES
from ..language.tree import Node
from .modules import C_FEATURES, GRID, HIDDEN, ProposalHead, SharedCNN, WordModule

#: Every (word, arity) a well-formed tree can contain: nouns 0, colours / sizes / prepositions 1,
#: relations 2, verbs 1 (and push / carry also 2).
WORD_ARITIES = ([(w, 0) for w in CLASSES["noun"]] + [(w, 1) for w in CLASSES["color"] + CLASSES["size"]]
                + [(w, 1) for w in CLASSES["preposition"]] + [(w, 2) for w in CLASSES["relation"]]
                + [(w, 1) for w in CLASSES["verb"]] + [("push", 2), ("carry", 2)])


def module_key(word: str, arity: int) -> str:
    return f"{word}/{arity}"


@dataclass(frozen=True)
class Plan:
    """A clause compiled to a post-order list: (module key, child positions) per word."""

    keys: tuple
    children: tuple

    @staticmethod
    def of(clause: Node) -> "Plan":
        keys, children = [], []

        def visit(n: Node) -> int:
            kids = [visit(c) for c in n.children]
            keys.append(module_key(n.word, len(n.children)))
            children.append(tuple(kids))
            return len(keys) - 1

        visit(clause)
        return Plan(tuple(keys), tuple(children))

    @property
    def words(self) -> int:
        return len(self.keys)


@dataclass
class Output:
    mean: Tensor  #: (B, 3) normalised move mean
    log_std: Tensor  #: (B, 3)
    grip_logits: Tensor  #: (B, 3)
    stop_logit: Tensor  #: (B,)
    hidden: Tensor  #: (words, B, H)
    attention: List[Tensor]  #: per word (B, G*G), in post-order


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


class BowWord(nn.Module):
    """One word of the BoW baseline: a word module that sees F alone, with its own proposal head."""

    def __init__(self, channels: int = C_FEATURES, hidden: int = HIDDEN):
        super().__init__()
        self.module = WordModule(0, channels, hidden)
        self.head = ProposalHead(hidden)

    def forward(self, features: Tensor, h: Tensor) -> Tuple[Tensor, Tensor, Tensor, Tensor, Tensor, Tensor]:
        """-> (attention (B, G*G), hidden, mean, log std, gripper logits, stop logit)"""
        attention, h = self.module(features, [], h)
        mean, log_std, grip, stop = self.head(h, attention)
        return attention, h, mean, log_std, grip, stop


class BowNet(nn.Module):
    arch = "bow"

    def __init__(self):
        super().__init__()
        self.cnn = SharedCNN()
        words = sorted({w for w, _ in WORD_ARITIES})
        self.words = nn.ModuleDict({w: BowWord() for w in words})

    def initial_hidden(self, plan: Plan, batch: int) -> Tensor:
        return torch.zeros(plan.words, batch, HIDDEN)

    def step(self, plan: Plan, image: Tensor, proprio: Tensor, hidden: Tensor) -> Output:
        return self.words_step(plan, self.cnn(image, proprio), hidden)

    def words_step(self, plan: Plan, features: Tensor, hidden: Tensor) -> Output:
        hs, maps, precision, weighted, grip, stop = [], [], 0.0, 0.0, 0.0, 0.0
        for i, key in enumerate(plan.keys):
            a, h, mean, log_std, g, s = self.words[key.split("/")[0]](features, hidden[i])
            hs.append(h)
            maps.append(a)
            p = torch.exp(-2.0 * log_std)
            precision = precision + p
            weighted = weighted + p * mean
            grip = grip + g
            stop = stop + s
        mean = weighted / precision
        log_std = -0.5 * torch.log(precision)
        return Output(mean, log_std, grip, stop, torch.stack(hs), maps)


ARCHS = {"compositional": CompositionalNet, "bow": BowNet}


def build(arch: str) -> nn.Module:
    if arch not in ARCHS:
        raise ValueError(f"arch: unknown architecture {arch!r} (expected {', '.join(ARCHS)})")
    return ARCHS[arch]()


__all__ = ["ARCHS", "BowNet", "CompositionalNet", "GRID", "Output", "Plan", "build", "module_key"]
