"""The guide adapter: a trained network steering the C++ planner (DESIGN §5, §6).

Per tree node the guide state is (clause, hidden states of that clause's words, the node's own
proposal); the child of a node whose stop probability passed the threshold starts the next clause
from fresh hidden states. q(child) is the likelihood of the move taken under the parent's
proposal, the confidence comes from the spread of the child's own proposal, and the stop
probability from the head.
"""

from __future__ import annotations

import math

import torch

from .. import _core
from ..language.tree import parse_sexpr
from .basics import GRIPPER, MOVE_SCALE, Plan, confidence_of
from .cache import SceneCache

#: q is exp(log-likelihood) clipped to this range, so no node is ever unreachable or all-dominant.
LOG_Q_RANGE = (-8.0, 4.0)


class SceneModelGuide(_core.Guide):
    """The guide for a scene-view network: it renders and caches the scene view itself (one CNN
    run per arrangement of the map), so the planner renders nothing per node."""

    def __init__(self, net: torch.nn.Module, tree: str, world: _core.World):
        super().__init__()

        self.net = net.eval()
        self.plans = [Plan.of(c) for c in parse_sexpr(tree).clauses]
        self.cache = SceneCache(self.net, world)
        self.needs_observation = False

    def evaluate(self, queries):
        plans, states, hidden, clauses, parents = [], [], [], [], []
        for parent, _, move, clause, state in queries:
            c = min(clause, len(self.plans) - 1)
            plan = self.plans[c]
            plans.append(plan)
            states.append(state)
            clauses.append(c)
            hidden.append(parent[1] if parent is not None and parent[0] == c else torch.zeros(plan.words, 64))
            parents.append(None if parent is None else parent[3])  # the parent's scene row
        outs = self.cache.step(plans, states, hidden, parents)
        # Every number the answers need in one conversion; the rest in plain floats.
        rows = torch.cat([outs.mean, outs.log_std, outs.grip_logits, outs.stop_logit[:, None]], 1).tolist()
        answers = []
        for i, ((parent, _, move, _, _), c, r) in enumerate(zip(queries, clauses, rows)):
            mean, log_std, logits = r[0:3], r[3:6], r[6:9]
            std = [math.exp(v) for v in log_std]
            top = max(logits)
            norm = top + math.log(sum(math.exp(v - top) for v in logits))
            log_grip = [v - norm for v in logits]
            stop = 1.0 / (1.0 + math.exp(-r[9])) if r[9] > -700 else 0.0
            state, stop, q, conf, proposal = node_answer(parent, move, c, outs.frame_hidden(i), mean, log_std, std, log_grip,
                                                     [math.exp(v) for v in log_grip], stop, confidence_of(std))
            answers.append((state + (outs.scene_rows[i],), stop, q, conf, proposal))
        return answers


def node_answer(parent, move, clause, hidden, mean, log_std, std, log_grip, grip, stop, conf):
    """A guide's answer for one node. q is the move's likelihood under the parent's proposal, kept
    in plain floats in the guide state, so a child's q is a few float operations."""
    q = 1.0
    if parent is not None:
        q = math.exp(min(max(_log_likelihood(parent[2], move), LOG_Q_RANGE[0]), LOG_Q_RANGE[1]))
    state = (clause, hidden, (mean, log_std, log_grip))
    proposal = ([m * b for m, b in zip(mean, MOVE_SCALE)], [v * b for v, b in zip(std, MOVE_SCALE)], grip)
    return state, stop, q, conf, proposal


def _log_likelihood(proposal, move) -> float:
    """basics.move_log_likelihood for one move, on a proposal kept as floats (mean, log std,
    log gripper probabilities)."""
    mean, log_std, log_grip = proposal
    ll = log_grip[GRIPPER[move[3]]] - 1.5 * _LOG_2PI
    for j in range(3):
        z = (move[j] / MOVE_SCALE[j] - mean[j]) / math.exp(log_std[j])
        ll -= 0.5 * z * z + log_std[j]
    return ll


_LOG_2PI = math.log(2.0 * math.pi)
