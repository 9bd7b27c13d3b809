"""Verified episodes and shortened demonstrations (issue: expert).

An episode is kept only if the expert (`expert.py`: a goal-directed solver that knows the
episode's referents) carries its command out within a move budget; the path is replayed through
the physics and judged by the oracle, and the check is recorded in the episode. Otherwise the
next attempt of the same index is drawn. RRT+Oracle is not the filter: it almost never grasps,
and would shape the splits to what it can do.

A demonstration is the expert's path, shortened by shortcutting — replace a stretch of moves by
straight steps to its end configuration, or drop a move — keeping every move valid, and
re-verified by the oracle after every change.
"""

from __future__ import annotations

import math

import numpy as np

from .. import _core
from .expert import MAX_MOVES, solve
from .scenario import generate_episode

VERIFY_NODES = MAX_MOVES  #: move budget of the expert's check
VERIFY_SEED = 0  #: the expert's seed (its navigation's sampler)
MAX_ATTEMPTS = 200  #: episodes drawn per index before giving up
SHORTCUT_TRIES = 40  #: shortcut attempts per demonstration

_C = _core.constants()


def verified_episode(split: str, seed: int, index: int, nodes: int = VERIFY_NODES):
    """(episode, expert result) for the first attempt of (split, seed, index) that the expert
    carries out within `nodes` moves (its path satisfies the oracle); the episode
    records the check. With nodes == 0, no check (and no result)."""
    for attempt in range(MAX_ATTEMPTS):
        ep = generate_episode(split, seed, index, attempt)
        if nodes == 0:
            return ep, None
        world = _core.World(ep["map"])
        # The expert's states are World.extend's own (a pure function) and its stop test is the
        # oracle advanced along them: its success is the replayed path's verdict already.
        result = solve(ep, world, seed=VERIFY_SEED, max_moves=nodes)
        if result.success:
            ep["verified"] = {"planner": "expert", "nodes": nodes, "seed": VERIFY_SEED, "attempt": attempt,
                              "nodes_used": len(result.moves)}
            return ep, result
    raise RuntimeError(f"no {split} episode of seed {seed}, index {index} was feasible in {MAX_ATTEMPTS} attempts")


def _replay(world, oracle, start, moves):
    """States from `start` under `moves`, cut at the first that satisfies the command; None if a
    move is invalid or the command is never satisfied."""
    states = [start]
    progress = oracle.start(start)
    if progress.satisfied:
        return states
    for m in moves:
        nxt = world.extend(states[-1], m)
        if nxt is None:
            return None
        states.append(nxt)
        progress = oracle.advance(progress, nxt)
        if progress.satisfied:
            return states
    return None


def _straight(world, state, target, gripper):
    """Moves of at most one step each from `state` towards the configuration `target`."""
    x, y, th = state.robot_pose
    moves = []
    for _ in range(60):
        c, s = math.cos(th), math.sin(th)
        dx, dy = target[0] - x, target[1] - y
        fwd, lat = c * dx + s * dy, -s * dx + c * dy
        dist = math.hypot(fwd, lat)
        turn = math.remainder(target[2] - th, 2 * math.pi)
        if dist < 1e-9 and abs(turn) < 1e-9:
            break
        k = min(1.0, _C["max_step"] / dist) if dist > 0 else 1.0
        t = max(-_C["max_turn"], min(_C["max_turn"], turn))
        moves.append((fwd * k, lat * k, t, gripper if not moves else "keep"))
        x, y, th = x + c * fwd * k - s * lat * k, y + s * fwd * k + c * lat * k, th + t
    return moves


def shortcut(world, tree: str, moves: list, rng: np.random.Generator, tries: int = SHORTCUT_TRIES):
    """A shorter sequence of moves that still satisfies the command from the world's start, and
    its states. Every candidate is replayed through the physics and judged by the oracle."""
    oracle = _core.Oracle(world, tree)
    start = world.initial_state()
    moves = [tuple(m) for m in moves]
    states = _replay(world, oracle, start, moves)
    if states is None:
        raise ValueError("the plan does not replay to a satisfied command")
    moves = moves[: len(states) - 1]
    for _ in range(tries):
        n = len(moves)
        if n < 2:
            break
        i = int(rng.integers(0, n - 1))
        j = int(rng.integers(i + 1, n + 1))
        if rng.random() < 0.3:  # drop one move
            cand = moves[:i] + moves[i + 1:]
        else:  # straight to where move j - 1 ended
            grip = next((m[3] for m in moves[i:j] if m[3] != "keep"), "keep")
            cand = moves[:i] + _straight(world, states[i], states[j].robot_pose, grip) + moves[j:]
        if len(cand) >= n:
            continue
        replayed = _replay(world, oracle, start, cand)
        if replayed is not None:
            moves, states = cand[: len(replayed) - 1], replayed
    assert oracle.judge(states)["satisfied"]
    return moves, states
