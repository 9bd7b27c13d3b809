"""`make demo`: the bundled episode planned by RRT+Oracle and, when the default model is there,
by the compositional network (ours), with renders of their searches.

The picture (`figure`) draws each plan as `langrrt explain` draws its map panel
(render.draw_plan). The episode is the first test-2 episode of seed 0 that moves something (push, carry, grab, open)
and that RRT+Oracle carries out within 500 nodes (a deterministic choice: the same episode, trees
and paths on every machine). Then, so that the demo shows the network both succeeding and failing,
the first later episode of the same kind on which Ours's verdict is the other one (which episode
that is depends on the CPU: a learned tree depends on the arithmetic's last bits), drawn beside
(`OUT-other.png`), or a line saying none was found among the next `CONTRAST_TRIES`.
"""

from __future__ import annotations

from pathlib import Path

import textwrap

from .. import _core
from ..episodes.scenario import generate_episode
from ..planning.plan import default_model, plan

MOVING = ("push", "carry", "grab", "open")  #: the verbs whose episodes the demo plans (they move something)
CONTRAST_TRIES = 12  #: later episodes searched for Ours's other verdict


def _verdict(r) -> str:
    return "satisfied" if r.success else f"not satisfied ({r.reason})" if r.reason else "not satisfied"


def figure(world: _core.World, episode: dict, plans: list, path: str | Path):
    """The demo's picture: the command above, one panel a plan in `plans` ((name, PlanResult)),
    each titled with the planner and its verdict, the tree and the returned path over the map at
    the start, the robot and the objects at the path's end drawn faint, the start and the end
    marked, the objects the command refers to outlined, a legend. Writes it; returns the figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..render import draw_plan, save_figure

    xmin, ymin, xmax, ymax = world.bounds
    aspect = (ymax - ymin) / (xmax - xmin)
    width = 5.5 * len(plans)
    fig, axes = plt.subplots(1, len(plans), figsize=(width, 5.5 * aspect + 1.4), squeeze=False)
    for ax, (name, r) in zip(axes[0], plans):
        title = "\n".join(textwrap.wrap(f"{name}: {_verdict(r)}", 50) +
                          [f"{r.nodes} nodes, a path of {len(r.moves)} moves"])
        draw_plan(ax, world, r, title, px_per_m=100.0)
    fig.suptitle(f"\u201c{episode['command']}\u201d   {episode['tree']}", fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    save_figure(fig, path, dpi=90)
    return fig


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
    from ..models.export import fresh_export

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
    # Its result line: what it prints after the command and the tree it planned.
    line = [t for t in (r.stdout or r.stderr).strip().splitlines() if not t.startswith("command:")]
    print(f"langrrt-plan (C++ and libtorch, no Python): {line[0] if line else 'exit ' + str(r.returncode)}")


def _moves_something(ep: dict) -> bool:
    """Whether the episode's (first) verb is one of MOVING."""
    return ep["tree"].split()[0].strip("(") in MOVING


def _contrast(seed: int, after: int, nodes: int, model: str, succeeded: bool, out: Path) -> None:
    """The first episode after `after` (of the demo's kind) where Ours's verdict is not
    `succeeded`, planned and drawn into OUT-other.png, and said; or a line saying none was found."""
    want = "fails" if succeeded else "succeeds"
    for index in range(after + 1, after + 1 + CONTRAST_TRIES):
        ep = generate_episode("test-2", seed, index)
        if not _moves_something(ep):
            continue
        world = _core.World(ep["map"])
        r = plan(ep, "ours", nodes=nodes, seed=0, world=world, model=model)
        if r.success != succeeded:
            other = out.with_name(out.stem + "-other" + out.suffix)
            figure(world, ep, [(f"Ours ({r.guide} guide)", r)], other)
            print(f"where ours {want}: index {index}, {ep['command']} \u2192 {ep['tree']}: {_verdict(r)}; wrote {other}")
            return
    print(f"where ours {want}: none among the next {CONTRAST_TRIES} episodes")


def run_demo(out: str | Path = "out/demo.png", seed: int = 0, nodes: int = 500, made: str | None = None) -> int:
    """Plans and draws the demo's episode into `out`; `made`: the folder made for it (said)."""
    for index in range(200):
        ep = generate_episode("test-2", seed, index)
        if not _moves_something(ep):
            continue
        world = _core.World(ep["map"])
        oracle = plan(ep, "oracle", nodes=nodes, seed=0, world=world)
        if not oracle.success:
            continue
        print(f"episode: test-2, seed {seed}, index {index}: {len(ep['map']['objects'])} objects")
        print(f"command: {ep['command']} \u2192 {ep['tree']}")  # (as langrrt plan prints it)
        print(_summary("RRT+Oracle", oracle))
        plans = [("RRT+Oracle", oracle)]
        try:
            model = default_model("ours")
        except _core.InputError:
            model = None
            print("ours: no default model under export/default (train one: see docs/models.md)")
        if model:
            ours = plan(ep, "ours", nodes=nodes, seed=0, world=world, model=model)
            print(_summary(f"ours (the compositional network as guide, {ours.guide} guide)", ours))
            plans.append((f"Ours ({ours.guide} guide)", ours))
            _standalone(ep, model, nodes, Path(out))
            _contrast(seed, index, nodes, model, bool(ours.success), Path(out))
        figure(world, ep, plans, out)
        drawn = ", then ".join(name for name, _ in plans)
        print(f"wrote {out}" + (f" ({made} made for it)" if made else "") + f": {len(plans)} panel{'s' if len(plans) > 1 else ''}, {drawn}: each its search tree and "
              "returned path, the robot's start and end, what the command refers to outlined" +
              ("; langrrt-plan's plan (the same network in C++) is printed, not drawn" if model else ""))
        return 0
    print(f"error: no test-2 episode of seed {seed} was solved in {nodes} nodes")
    return 1
