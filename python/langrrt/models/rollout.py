"""The RNN-Only baseline: the compositional network driving the robot greedily from the start,
no planner — the mean of its move proposal and its likeliest gripper command at every step,
until its stop probability passes the threshold on the last clause, a move is invalid, or the
step limit."""

from __future__ import annotations

import time

import numpy as np
import torch

from .. import _core
from ..language.tree import parse_sexpr
from .basics import MOVE_SCALE, Plan
from .cache import SceneCache

MAX_STEPS = 100  #: step limit of a greedy rollout
GUARD_HALVINGS = 5  #: a guarded move that the world rejects is retried this many times, halved each time
_GRIPPER = ("keep", "open", "close")


@torch.no_grad()
def greedy_rollout(net, episode: dict, world: _core.World, max_steps: int = MAX_STEPS, threshold: float = 0.5,
                   oracle_stop: bool = False, cache: SceneCache | None = None, guarded: bool = False,
                   seconds: float | None = None):
    """Drive greedily from the episode's start. With `oracle_stop` (the diagnostics'
    closed-loop reach) the oracle, not the network, decides when a clause is done, and the result
    also holds `reached` (the command completed within the steps) and `stop_at_reach` (the
    network's stop probability at each state that completed a clause). `cache`: the map's scene
    features if the caller has them already. `guarded`: a move the world rejects is retried at half
    its length (up to GUARD_HALVINGS times) before the rollout ends, as a robot's guarded move stops
    at contact; the diagnostics' reach uses it so that a fixed-length step into a fixed object
    1 cm short of it does not count as not driving there. RNN-Only is unguarded: the network's own
    move, as in the paper. `seconds`: a time budget (checked by the caller), asked before each move;
    the result's `stopped_by` says what ended the rollout: "solved" (the stop, or with
    `oracle_stop` the oracle), "seconds", "steps" (the step limit) or "blocked" (a move refused)."""
    plans = [Plan.of(c) for c in parse_sexpr(episode["tree"]).clauses]
    state = world.initial_state()
    states, moves = [state], []
    clause, hidden = 0, net.initial_hidden(plans[0], 1)
    stop_prob = 0.0
    t0 = time.perf_counter()
    deadline = None if seconds is None else t0 + seconds
    stopped_by = "steps"  # what ends the loop unless something else does first
    c = _core.constants()
    cache = cache if cache is not None else SceneCache(net, world)
    oracle = _core.Oracle(world, episode["tree"]) if oracle_stop else None
    progress = oracle.start(state) if oracle is not None else None
    reached, stops = False, []
    # With the oracle as stop the state after the last move is judged too (one evaluation more).
    for _ in range(max_steps + 1 if oracle is not None else max_steps):
        out = cache.step([plans[clause]], [state], [hidden[:, 0]])[0]
        hidden = out.hidden
        stop_prob = float(torch.sigmoid(out.stop_logit)[0])
        if oracle is not None:
            if len(states) > 1:
                before = progress.clause
                progress = oracle.advance(progress, state)
                if progress.clause > before:
                    stops.append(stop_prob)
            elif progress.clause > 0:  # done at the start already
                stops.append(stop_prob)
            if progress.satisfied:
                reached, stopped_by = True, "solved"
                break
            if progress.clause > clause:  # the oracle moved on: the next clause, fresh hidden states
                clause = min(progress.clause, len(plans) - 1)
                hidden = net.initial_hidden(plans[clause], 1)
                out = cache.step([plans[clause]], [state], [hidden[:, 0]])[0]
                hidden = out.hidden
        elif stop_prob >= threshold:
            if clause == len(plans) - 1:
                stopped_by = "solved"
                break
            clause += 1
            hidden = net.initial_hidden(plans[clause], 1)
            continue
        if len(moves) == max_steps:
            break
        if deadline is not None and time.perf_counter() >= deadline:
            stopped_by = "seconds"
            break
        move = _greedy_move(out, c)
        nxt = world.extend(state, move)
        for _ in range(GUARD_HALVINGS if guarded else 0):
            if nxt is not None:
                break
            move = (move[0] / 2, move[1] / 2, move[2] / 2, move[3])
            nxt = world.extend(state, move)
        if nxt is None:  # greedy: no other way round
            stopped_by = "blocked"
            break
        state = nxt
        states.append(state)
        moves.append(move)
    verdict = _core.Oracle(world, episode["tree"]).judge(states)
    r = {"success": verdict["satisfied"], "states": states, "moves": moves, "stop_prob": stop_prob,
         "seconds": time.perf_counter() - t0, "reason": verdict["reason"], "stopped_by": stopped_by}
    if oracle is not None:
        r.update(reached=reached, stop_at_reach=stops)
    return r


def _greedy_move(out, c: dict) -> tuple:
    """The proposal's mean move, within the step bounds, and its likeliest gripper command."""
    m = out.mean[0].numpy() * MOVE_SCALE
    norm = float(np.hypot(m[0], m[1]))
    if norm > c["max_step"]:
        m[:2] *= c["max_step"] / norm
    m[2] = float(np.clip(m[2], -c["max_turn"], c["max_turn"]))
    return (float(m[0]), float(m[1]), float(m[2]), _GRIPPER[int(out.grip_logits[0].argmax())])
