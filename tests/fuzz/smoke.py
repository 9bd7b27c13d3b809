"""The Python smoke run of `make sanitize`: the ASan/UBSan build of langrrt._core driven from
Python — plan (plain RRT, RRT+Oracle, a guide written in Python), judge, observe, render, bad
input — with no sanitizer report."""

import sys

# The editable install's import hook maps langrrt to the installed build: set it aside, so that
# PYTHONPATH's staged package (the instrumented _core) is the one imported.
sys.meta_path[:] = [f for f in sys.meta_path if "ScikitBuild" not in type(f).__name__]

import langrrt  # noqa: E402
from langrrt import _core  # noqa: E402
from langrrt.episodes.scenario import generate_episode  # noqa: E402

assert "sanitize" in _core.__file__, _core.__file__  # the instrumented build, not the installed one


class Eastward(langrrt.Guide):
    def evaluate(self, queries):
        return [(None, 0.1, 1.0, 0.5, ((0.1, 0.0, 0.0), (0.05, 0.05, 0.1), (0.8, 0.1, 0.1))) for _ in queries]


for split in ("test", "cuplid", "door", "seq-2"):
    ep = generate_episode(split, 3, 0)
    world = langrrt.World(ep["map"])
    for planner in ("rrt", "oracle"):
        r = langrrt.plan(ep, planner, nodes=300, seed=1, world=world)
        assert r.nodes == 300
    r = langrrt.plan(ep, guide=Eastward(), nodes=200, seed=1, world=world)
    _core.Oracle(world, ep["tree"]).judge(r.states)
    s = r.states[-1]
    world.observe(s), world.observe_scene(s), world.render_map(s, 40.0)
    world.state_from_json(world.state_to_json(s))
for bad in ({"bounds": [0, 0, 1]}, "{not json", {"objects": [{"shape": "dragon"}]}):
    try:
        langrrt.World(bad)
    except langrrt.InputError:
        pass
print("sanitize smoke: clean")
