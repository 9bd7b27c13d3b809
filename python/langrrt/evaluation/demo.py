"""`make demo`: the bundled episode planned by RRT+Oracle and, when the default model is there,
by the compositional network (ours), with renders of their searches.

The episode is the first test-2 episode of seed 0 that moves something (push, carry, grab, open)
and that RRT+Oracle carries out within 500 nodes (a deterministic choice: the same episode, trees
and paths on every machine).
"""

from __future__ import annotations

from pathlib import Path

from .. import _core
from ..episodes.scenario import generate_episode
from ..planning.plan import default_model, plan
from ..render import render_state, save_png, side_by_side


def _summary(name: str, r) -> str:
    verdict = "satisfied" if r.success else f"not satisfied ({r.reason})"
    return f"{name}: {verdict}; {r.nodes} nodes in {r.seconds * 1000:.0f} ms; the path has {len(r.moves)} moves"


def _standalone(ep: dict, model: str, nodes: int, out: Path) -> None:
    """The same plan through `langrrt-plan`, the C++ planner with no Python at run time."""
    import json
    import shutil
    import subprocess
    import sys

    from ..io import write_atomic
    from ..planning.export import fresh_export

    exe = Path(sys.executable).with_name("langrrt-plan")
    exe = str(exe) if exe.exists() else shutil.which("langrrt-plan")
    export = fresh_export(model)
    if exe is None or export is None:
        print("langrrt-plan: not built, or no export of the default model (make setup builds both)")
        return
    episode = out.with_name(out.stem + "-episode.json")
    write_atomic(episode, (json.dumps(ep) + "\n").encode())
    r = subprocess.run([exe, "--episode", str(episode), "--model", str(export), "--nodes", str(nodes), "--seed", "0"],
                       capture_output=True, text=True)
    line = (r.stdout or r.stderr).strip().splitlines()
    print(f"langrrt-plan (C++ and libtorch, no Python): {line[0] if line else 'exit ' + str(r.returncode)}")


def run_demo(out: str | Path = "out/demo.png", seed: int = 0, nodes: int = 500) -> int:
    for index in range(200):
        ep = generate_episode("test-2", seed, index)
        if ep["tree"].split()[0].strip("(") not in ("push", "carry", "grab", "open"):
            continue
        world = _core.World(ep["map"])
        oracle = plan(ep, "oracle", nodes=nodes, seed=0, world=world)
        if not oracle.success:
            continue
        print(f"episode: test-2, seed {seed}, index {index}: {len(ep['map']['objects'])} objects")
        print(f"command: {ep['command']}")
        print(f"tree:    {ep['tree']}")
        print(_summary("RRT+Oracle", oracle))
        panels = [render_state(world, tree=oracle.tree, paths=[oracle.path])]
        try:
            model = default_model("ours")
        except _core.InputError:
            model = None
            print("ours: no default model under export/default (train one: see the README)")
        if model:
            ours = plan(ep, "ours", nodes=nodes, seed=0, world=world, model=model)
            print(_summary(f"ours (the compositional network as guide, {ours.guide} guide)", ours))
            panels.append(render_state(world, tree=ours.tree, paths=[ours.path]))
            _standalone(ep, model, nodes, Path(out))
        save_png(out, side_by_side(panels))
        print(f"wrote {out} (the search trees and chosen paths: RRT+Oracle" + (", then ours)" if model else ")"))
        return 0
    print(f"error: no test-2 episode of seed {seed} was solved in {nodes} nodes")
    return 1
