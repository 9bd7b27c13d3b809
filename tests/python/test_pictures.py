"""Pictures that explain themselves: every render (langrrt render, plan --render, explain, the
demo) outlines the objects the command refers to, marks the robot's start and end, and has a
title with the command and its verdict and a legend of what is drawn."""

import json

import numpy as np
from conftest import obj, room
from matplotlib.patches import Circle
from PIL import Image

import langrrt
from langrrt.cli import main
from langrrt.render import map_figure, referents, verdict_text

#: push the red block towards the blue ball: the block is the patient, the ball a landmark, the
#: yellow ball neither.
MAP = room(obj(0, "block", 2.0, 1.2, size="big", color="red"), obj(1, "ball", 3.2, 3.0, color="blue"),
           obj(2, "ball", 1.2, 3.2, color="yellow"))
TREE = "(push (red block) (towards (blue ball)))"


def legend(ax) -> list[str]:
    return [t.get_text() for t in ax.get_legend().get_texts()]


def rings(ax) -> dict:
    """The referent outlines drawn: (x, y) -> line style, of the coloured rings."""
    return {tuple(np.round(p.center, 2)): p.get_linestyle() for p in ax.patches
            if isinstance(p, Circle) and (p.get_label() or "").startswith("referent:")}


def test_the_referents_are_the_patient_and_the_landmarks_the_oracle_resolves():
    world = langrrt.World(MAP)
    assert referents(world, TREE) == [(0, "patient"), (1, "landmark")]
    assert referents(world, "(grab (above (yellow ball) (red block)))") == [(0, "landmark"), (2, "patient")]
    assert referents(world, "(seq (approach (blue ball)) (leave block))") == [(0, "patient"), (1, "patient")]
    assert referents(world, "") == []


def test_a_map_figure_has_the_command_the_verdict_a_legend_the_referents_and_start_and_end():
    world = langrrt.World(MAP)
    r = langrrt.plan({"command": "push the red block towards the blue ball", "tree": TREE, "map": MAP}, "oracle",
                     nodes=200, seed=0)
    fig = map_figure(world, r.states[0], r.states[-1], r.path, r.tree, r.command, r.command_tree,
                     f"RRT+Oracle: {verdict_text(r.success, r.reason)}")
    title = " ".join(fig._suptitle.get_text().split())
    assert "\u201cpush the red block towards the blue ball\u201d" in title and TREE in title
    assert f"RRT+Oracle: {verdict_text(r.success, r.reason)}" in title
    (ax,) = fig.axes
    assert legend(ax) == ["search tree", "returned path", "robot at the start", "robot at the end (drawn faint)",
                          "what the command acts on", "a landmark it names"]
    assert rings(ax) == {(2.0, 1.2): "-", (3.2, 3.0): "--"}  # the block solid, the blue ball dashed; not the yellow
    marks = {(line.get_marker(), tuple(np.round(line.get_xydata()[0], 3))) for line in ax.lines}
    assert ("o", tuple(np.round(r.states[0].robot_pose[:2], 3))) in marks
    assert ("s", tuple(np.round(r.states[-1].robot_pose[:2], 3))) in marks
    # Without a command: no rings, and the title says so.
    bare = map_figure(world)
    assert bare._suptitle.get_text() == "no command" and rings(bare.axes[0]) == {}
    assert legend(bare.axes[0]) == ["robot at the start"]


def test_render_and_plan_render_draw_that_figure_and_say_the_png(tmp_path, capsys):
    ep = tmp_path / "ep.json"
    ep.write_text(json.dumps({"version": 1, "command": "push the red block towards the blue ball", "tree": TREE,
                              "map": MAP}))
    png, result = tmp_path / "plan.png", tmp_path / "r.json"
    assert main(["plan", "--episode", str(ep), "--nodes", "200", "--render", str(png), "--out", str(result)]) == 0
    printed = capsys.readouterr().out.splitlines()
    with Image.open(png) as im:
        assert printed[-1] == f"wrote {png} ({im.size[0]}x{im.size[1]})" and im.size[1] > 300
    assert json.loads(result.read_text())["render"] == str(png)
    out = tmp_path / "render.png"
    assert main(["render", "--episode", str(ep), "--state", str(result), "--path", str(result), "--out", str(out)]) == 0
    with Image.open(out) as im:
        assert capsys.readouterr().out == f"wrote {out} ({im.size[0]}x{im.size[1]})\n"
        figure = np.asarray(im.convert("RGB"))
    magenta = (np.abs(figure.astype(int) - (255, 0, 255)).max(axis=2) < 40).sum()
    assert magenta > 100  # the referents' rings are drawn
    plain = tmp_path / "plain.png"
    assert main(["render", "--episode", str(ep), "--out", str(plain), "--plain", "--px-per-m", "50"]) == 0
    with Image.open(plain) as im:
        assert im.size == (200, 200)  # the bare map, as the world's renderer draws it


def test_the_demo_figure_titles_each_panel_with_its_verdict_under_the_command():
    from langrrt.evaluation.demo import figure

    world = langrrt.World(MAP)
    ep = {"command": "push the red block towards the blue ball", "tree": TREE, "map": MAP}
    plans = [("RRT+Oracle", langrrt.plan(ep, "oracle", nodes=100)), ("RRT", langrrt.plan(ep, "rrt", nodes=100))]
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        fig = figure(world, ep, plans, f"{folder}/demo.png")
    assert TREE in fig._suptitle.get_text() and "push the red block" in fig._suptitle.get_text()
    assert len(fig.axes) == len(plans)  # one panel a plan drawn
    for ax, (name, r) in zip(fig.axes, plans):
        assert ax.get_title().startswith(f"{name}: {'satisfied' if r.success else 'not satisfied'}")
        assert "robot at the start" in legend(ax) and "what the command acts on" in legend(ax)
        assert (2.0, 1.2) in rings(ax)


def test_the_explain_figure_explains_its_labels_and_outlines_the_referents():
    import torch

    from langrrt.evaluation.explain import along_path, draw_figure
    from langrrt.models.network import SceneNet

    world = langrrt.World(MAP)
    ep = {"command": "push the red block towards the blue ball", "tree": TREE, "map": MAP}
    r = langrrt.plan(ep, "oracle", nodes=60)
    torch.manual_seed(0)
    snaps = along_path(SceneNet(), ep, world, r.states, 0.5)
    fig, panels = draw_figure(world, r, snaps, "the title")
    texts = " ".join(t.get_text() for t in fig.texts)
    assert "peak N\u00d7 uniform" in texts and "1/1024" in texts and "stop probability" in texts
    words = len(snaps[0].words)
    assert panels == 3 + 2 * words == len(fig.axes)
    titles = [ax.get_title() for ax in fig.axes]
    assert titles[1].startswith("at the start\nstop probability ")
    assert sum("\u00d7 uniform" in t for t in titles) == 2 * words
    assert rings(fig.axes[0]) == {(2.0, 1.2): "-", (3.2, 3.0): "--"}
    assert "what the command acts on" in legend(fig.axes[0])
