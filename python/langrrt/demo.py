"""`make demo`: RRT+Oracle on a bundled episode, with the render of its search.

The episode is the first test-2 episode of seed 0 whose command the oracle planner carries out
within 500 nodes (a deterministic choice: the same episode, tree and path on every machine).
"""

from __future__ import annotations

from pathlib import Path

from . import _core
from .planning import plan
from .render import render_state, save_png, side_by_side
from .scenario import generate_episode


def run_demo(out: str | Path = "out/demo.png", seed: int = 0, nodes: int = 500) -> int:
    for index in range(200):
        ep = generate_episode("test-2", seed, index)
        world = _core.World(ep["map"])
        result = plan(ep, "oracle", nodes=nodes, seed=0, world=world)
        if not result.success:
            continue
        print(f"episode: test-2, seed {seed}, index {index}: {len(ep['map']['objects'])} objects")
        print(f"command: {ep['command']}")
        print(f"tree:    {ep['tree']}")
        print(f"RRT+Oracle: satisfied after {result.nodes} nodes in {result.seconds * 1000:.0f} ms; "
              f"the path has {len(result.moves)} moves")
        before = render_state(world, tree=result.tree, paths=[result.path])
        after = render_state(world, result.final_state, paths=[result.path])
        save_png(out, side_by_side([before, after]))
        print(f"wrote {out} (left: the search tree and the path; right: the world at the end)")
        return 0
    print(f"error: no test-2 episode of seed {seed} was solved in {nodes} nodes")
    return 1
