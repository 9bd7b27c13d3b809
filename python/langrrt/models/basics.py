"""What every part of the models shares and no network owns: a clause compiled to its words
(`Plan`), module keys and the arities a tree can give a word, the move scale and gripper classes,
and the proposal's likelihood and confidence."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor

from .. import _core
from ..language.lexicon import CLASSES
from ..language.tree import Node

#: Every (word, arity) a well-formed tree can contain: nouns 0, colours / sizes / prepositions 1,
#: relations 2, verbs 1 (and push / carry also 2).
WORD_ARITIES = ([(w, 0) for w in CLASSES["noun"]] + [(w, 1) for w in CLASSES["color"] + CLASSES["size"]]
                + [(w, 1) for w in CLASSES["preposition"]] + [(w, 2) for w in CLASSES["relation"]]
                + [(w, 1) for w in CLASSES["verb"]] + [("push", 2), ("carry", 2)])

_C = _core.constants()
#: A move's (forward, lateral, turn) over these is the network's normalised move, in [-1, 1].
MOVE_SCALE = np.array([_C["max_step"], _C["max_step"], _C["max_turn"]])
#: The gripper commands as the proposal's classes.
GRIPPER = {"keep": 0, "open": 1, "close": 2}


def post_order(clause: Node) -> list[Node]:
    """The clause's nodes children first: the order a Plan compiles them in."""
    out: list[Node] = []

    def visit(n: Node) -> None:
        for c in n.children:
            visit(c)
        out.append(n)

    visit(clause)
    return out


def module_key(word: str, arity: int) -> str:
    return f"{word}/{arity}"


@dataclass(frozen=True)
class Plan:
    """A clause compiled to a post-order list: (module key, child positions) per word."""

    keys: tuple
    children: tuple

    @staticmethod
    def of(clause: Node) -> "Plan":
        nodes = post_order(clause)
        at = {id(n): k for k, n in enumerate(nodes)}
        return Plan(tuple(module_key(n.word, len(n.children)) for n in nodes),
                    tuple(tuple(at[id(c)] for c in n.children) for n in nodes))

    @property
    def words(self) -> int:
        return len(self.keys)


def move_log_likelihood(mean: Tensor, log_std: Tensor, grip_logits: Tensor, move: Tensor, grip: Tensor) -> Tensor:
    """Log-likelihood of normalised moves (B, 3) and gripper classes (B,) under a proposal."""
    z = (move - mean) / log_std.exp()
    gauss = -0.5 * (z * z).sum(1) - log_std.sum(1) - 1.5 * 1.8378770664093453  # log(2 pi)
    return gauss + torch.log_softmax(grip_logits, 1).gather(1, grip[:, None]).squeeze(1)


def confidence_from_spread(log_std: Tensor) -> Tensor:
    """Confidence in [0, 1]: 1 for a sharp proposal, about 0.37 at the prior spread (std 1)."""
    return torch.exp(-log_std.exp().mean(1))


def confidence_of(std: list) -> float:
    """confidence_from_spread for one proposal's standard deviations, in plain floats."""
    return math.exp(-sum(std) / len(std))


__all__ = ["GRIPPER", "MOVE_SCALE", "Plan", "WORD_ARITIES", "confidence_from_spread", "confidence_of", "module_key",
           "move_log_likelihood", "post_order"]
