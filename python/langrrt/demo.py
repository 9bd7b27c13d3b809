"""`make demo`: generate a map, drive the robot through a scripted sequence (approach an object,
grasp it, carry it, release it) with the real physics, and write the before/after render.

The scripted driver is a stand-in until the planner lands: it steers straight at a goal, turning
first, and gives up on a map where a wall or another object is in the way (the demo then takes the
next map of the seed, so the run is deterministic).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from . import _core
from .maps import generate_map
from .render import render_state, save_png, side_by_side

_C = _core.constants()
GRASP_DEPTH = 0.5 * _C["finger_length"]  # object centre this far ahead of the finger roots


class ScriptFailed(Exception):
    pass


def _to_robot(pose, p):
    c, s = math.cos(pose[2]), math.sin(pose[2])
    dx, dy = p[0] - pose[0], p[1] - pose[1]
    return c * dx + s * dy, -s * dx + c * dy


def drive_to(world, state, goal, stand_off, path, max_moves=300):
    """Moves until `goal` is `stand_off` ahead of the finger roots, dead ahead. Returns the state."""
    for _ in range(max_moves):
        x, y = _to_robot(state.robot_pose, goal)
        heading = math.atan2(y, x)
        dist = math.hypot(x, y)
        if dist - stand_off < 0.01 and abs(y) < 0.01:
            return state
        if abs(heading) > 0.04 and dist > stand_off * 0.5:
            move = (0.0, 0.0, max(-_C["max_turn"], min(_C["max_turn"], heading)))
        else:
            fwd = max(-0.05, min(0.12, x - stand_off))
            lat = max(-0.03, min(0.03, y))
            move = (fwd, lat, 0.0)
        nxt = world.extend(state, move)
        if nxt is None:
            raise ScriptFailed("blocked")
        state = nxt
        path.append(state.robot_pose)
    raise ScriptFailed("did not arrive")


def _describe(o):
    return f"{o['size']} {o['color']} {o['shape']}"


def script(world: _core.World, m: dict, log: list[str]):
    """The scripted sequence on one map; returns (final state, robot path, object index)."""
    state = world.initial_state()
    path = [state.robot_pose]
    rx, ry, _ = state.robot_pose
    candidates = [i for i, o in enumerate(m["objects"])
                  if o["shape"] in ("block", "ball", "triangle") and o["size"] == "small" and o["inside"] is None]
    if not candidates:
        raise ScriptFailed("nothing to grasp")
    target = min(candidates, key=lambda i: math.dist(m["objects"][i]["pose"][:2], (rx, ry)))
    obj = m["objects"][target]
    start_obj = tuple(state.object_poses[target][:2])
    n0 = len(path)
    state = drive_to(world, state, start_obj, GRASP_DEPTH + 0.25, path)
    state = drive_to(world, state, tuple(state.object_poses[target][:2]), GRASP_DEPTH, path)
    log.append(f"approach the {_describe(obj)} at ({start_obj[0]:.2f}, {start_obj[1]:.2f}): {len(path) - n0} moves")
    state = world.extend(state, (0, 0, 0, "close"))
    if state is None or state.holding_index != target:
        raise ScriptFailed("grasp missed")
    log.append(f"grasp: fingers closed to {state.opening:.3f} m, holding the {_describe(obj)}")
    # Carry it one metre towards the middle of the map.
    xmin, ymin, xmax, ymax = world.bounds
    centre = ((xmin + xmax) / 2, (ymin + ymax) / 2)
    here = np.array(state.object_poses[target][:2])
    d = np.array(centre) - here
    if np.linalg.norm(d) < 1e-6:
        d = np.array([1.0, 0.0])
    goal = tuple(here + d / np.linalg.norm(d) * 1.0)
    n0 = len(path)
    state = drive_to(world, state, goal, GRASP_DEPTH, path)
    moved = float(np.linalg.norm(np.array(state.object_poses[target][:2]) - np.array(start_obj)))
    log.append(f"carry: {len(path) - n0} moves, the {obj['shape']} moved {moved:.2f} m")
    state = world.extend(state, (0, 0, 0, "open"))
    if state is None or state.holding_index is not None:
        raise ScriptFailed("release failed")
    state = world.extend(state, (-0.15, 0, 0))
    if state is None:
        raise ScriptFailed("could not back off")
    path.append(state.robot_pose)
    p = state.object_poses[target]
    log.append(f"release: the {obj['shape']} rests at ({p[0]:.2f}, {p[1]:.2f}); the robot backed off")
    return state, path, target


def run_demo(out: str | Path = "out/demo.png", seed: int = 0) -> int:
    for index in range(100):
        m = generate_map("train", seed, index)
        world = _core.World(m)
        log: list[str] = []
        try:
            state, path, target = script(world, m, log)
        except ScriptFailed:
            continue
        print(f"map: train split, seed {seed}, index {index}: {len(m['objects'])} objects, "
              f"room {m['bounds'][2] - 2.4:.1f} x {m['bounds'][3] - 2.4:.1f} m")
        for line in log:
            print("  " + line)
        before = render_state(world)
        after = render_state(world, state, [path])
        save_png(out, side_by_side([before, after]))
        print(f"wrote {out} (left: before, right: after, with the robot's path)")
        return 0
    print(f"error: no train map of seed {seed} suits the scripted demo")
    return 1
