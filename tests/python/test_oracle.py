"""The oracle on hand-built scenes: every verb, relation (and synonym), preposition, colour and
size filtering, distractors, and seq in and out of order, each with a true and a false case."""

import copy
import json
import subprocess
import sys

import pytest
from conftest import obj, room

import langrrt
from langrrt import _core

# A ball W, E, N, S of a cup at (2, 2), 0.8 m away; a ball diagonal and near it; a red and a blue
# ball, a big and a small block, a lidded cup, a cart and a house further out.
SCENE = room(
    obj(0, "cup", 2.0, 2.0, size="small", color="green"),
    obj(1, "ball", 1.2, 2.0, color="pink"),     # west of the cup
    obj(2, "ball", 2.8, 2.0, color="pink"),     # east
    obj(3, "ball", 2.0, 2.8, color="pink"),     # north
    obj(4, "ball", 2.0, 1.2, color="pink"),     # south
    obj(5, "ball", 2.3, 2.3, color="pink"),     # diagonal, near
    obj(6, "ball", 3.3, 3.3, color="red"),
    obj(7, "ball", 3.3, 0.7, color="blue"),
    obj(8, "block", 0.7, 3.3, size="big", color="yellow"),
    obj(9, "block", 0.7, 0.7, size="small", color="yellow"),
    obj(10, "cup", 3.4, 2.0, size="big", color="black", lid="on"),
    obj(11, "triangle", 3.4, 2.0, inside=10, color="orange"),
)
SCENE["robot"]["pose"] = [1.0, 1.0, 0.0]


@pytest.fixture(scope="module")
def world():
    return langrrt.World(SCENE)


def state(world, robot=None, opening=None, holding=None, objects=None, lids=None):
    """A state built by hand: the initial one with the given changes."""
    j = world.state_to_json(world.initial_state())
    if robot is not None:
        j["robot"]["pose"] = list(robot)
    if opening is not None:
        j["robot"]["opening"] = opening
    if holding is not None:
        j["robot"]["holding"], j["robot"]["holding_lid"] = holding if isinstance(holding, tuple) else (holding, False)
    for o in j["objects"]:
        if objects and o["id"] in objects:
            o["pose"] = list(objects[o["id"]])
        if lids and o["id"] in lids:
            o["lid"], o["lid_pose"] = "off", list(lids[o["id"]])
    return world.state_from_json(j)


def facing(x, y, gap):
    """Robot pose facing +x with its fingertips `gap` short of x (the fingers reach 0.22 ahead)."""
    return (x - 0.22 - gap, y, 0.0)


def verdict(world, tree, *states):
    return _core.Oracle(world, tree).judge([world.initial_state(), *states])


# --- reference resolution ---------------------------------------------------------------------

@pytest.mark.parametrize("relation, synonym, expected", [
    ("left_of", "on_the_left_of", 1), ("right_of", "on_the_right_of", 2),
    ("above", "top_of", 3), ("below", "bottom_of", 4),
])
def test_directional_relations_and_their_synonyms(world, relation, synonym, expected):
    o = _core.Oracle(world, "(approach ball)")
    for rel in (relation, synonym):
        assert o.resolve(f"({rel} (pink ball) (green cup))") == [expected]
    # True case: approaching it satisfies; false case: approaching the opposite ball does not.
    x, y = SCENE["objects"][expected]["pose"][:2]
    assert verdict(world, f"(approach ({relation} (pink ball) (green cup)))", state(world, robot=facing(x - 0.09, y, 0.1)))["satisfied"]
    opposite = {1: 2, 2: 1, 3: 4, 4: 3}[expected]
    x, y = SCENE["objects"][opposite]["pose"][:2]
    assert not verdict(world, f"(approach ({synonym} (pink ball) (green cup)))", state(world, robot=facing(x - 0.09, y, 0.1)))["satisfied"]


def test_near_is_a_distance_bound(world):
    o = _core.Oracle(world, "(approach ball)")
    assert o.resolve("(near (pink ball) (green cup))") == [5]  # the diagonal one, 0.3 m away
    assert o.resolve("(near (red ball) (green cup))") == []


def test_colour_and_size_filter(world):
    o = _core.Oracle(world, "(approach ball)")
    assert o.resolve("(red ball)") == [6] and o.resolve("(blue ball)") == [7]
    assert o.resolve("(big block)") == [8] and o.resolve("(small (yellow block))") == [9]
    assert o.resolve("(big ball)") == [] and len(o.resolve("ball")) == 7


def test_a_distractor_does_not_count(world):
    near_blue = state(world, robot=facing(3.3 - 0.09, 0.7, 0.05))
    assert not verdict(world, "(approach (red ball))", near_blue)["satisfied"]
    assert verdict(world, "(approach (blue ball))", near_blue)["satisfied"]


# --- verbs --------------------------------------------------------------------------------------

def test_approach(world):
    assert verdict(world, "(approach (red ball))", state(world, robot=facing(3.3 - 0.09, 3.3, 0.2)))["satisfied"]
    v = verdict(world, "(approach (red ball))", state(world, robot=facing(3.3 - 0.09, 3.3, 0.5)))
    assert not v["satisfied"] and "needs at most 0.30 m" in v["reason"] and "the red ball" in v["reason"]


def test_touch(world):
    assert verdict(world, "(touch (red ball))", state(world, robot=(3.3 - 0.09 - 0.005, 3.3, 0.0)))["satisfied"]
    v = verdict(world, "(touch (red ball))", state(world, robot=facing(3.3 - 0.09, 3.3, 0.05)))
    assert not v["satisfied"] and "needs contact" in v["reason"]


def test_grab(world):
    r = (3.3 - 0.11, 3.3, 0.0)
    assert verdict(world, "(grab (red ball))", state(world, robot=r, opening=0.188, holding=6))["satisfied"]
    v = verdict(world, "(grab (red ball))", state(world, robot=r))
    assert not v["satisfied"] and v["reason"] == "the red ball is not held at the end"
    # Holding a cup's lid is not holding the cup.
    lid = state(world, robot=(3.0, 2.0, 0.0), holding=(10, True), lids={10: (3.4, 2.0, 0.0)})
    assert not verdict(world, "(grab (black cup))", lid)["satisfied"]


def test_open(world):
    assert verdict(world, "(open (black cup))", state(world, lids={10: (3.4, 3.0, 0.0)}))["satisfied"]
    v = verdict(world, "(open (black cup))", state(world, robot=(1.5, 1.0, 0.0)))
    assert not v["satisfied"] and "lid is still on" in v["reason"]


def test_leave(world):
    start = state(world, robot=facing(2.0 - 0.09, 2.8, 0.2))  # near the north ball
    far = state(world, robot=(1.0, 1.0, 0.0))
    o = _core.Oracle(world, "(leave (red ball))")
    assert o.judge([state(world, robot=(2.8, 3.0, 0.0)), far])["satisfied"]
    v = o.judge([state(world, robot=(2.8, 3.0, 0.0)), state(world, robot=(2.6, 2.9, 0.0))])
    assert not v["satisfied"] and "needs at least 1.00 m" in v["reason"]
    # Far at the end but no farther than at the start: not leaving.
    v = o.judge([state(world, robot=(0.6, 0.6, 0.0)), far])
    assert not v["satisfied"] and "no farther" in v["reason"]
    del start


def test_push(world):
    o = _core.Oracle(world, "(push (red ball))")
    s0 = world.initial_state()
    moved = state(world, objects={6: (3.3, 2.9, 0.0)})
    assert o.judge([s0, moved])["satisfied"]
    v = o.judge([s0, state(world, objects={6: (3.3, 3.2, 0.0)})])
    assert not v["satisfied"] and "moved 0.10 m, needs 0.30 m" in v["reason"]
    held = state(world, robot=(3.3 - 0.11, 3.1, 0.0), holding=6, opening=0.2, objects={6: (3.3, 3.1, 0.0)})
    v = o.judge([s0, held, moved])
    assert not v["satisfied"] and "was held" in v["reason"]


def test_push_towards_and_away_from(world):
    s0 = world.initial_state()
    # The red ball (3.3, 3.3) towards the big block (0.7, 3.3): moving west closes the distance.
    west = state(world, objects={6: (2.9, 3.3, 0.0)})
    south = state(world, objects={6: (3.3, 2.9, 0.0)})
    assert _core.Oracle(world, "(push (red ball) (towards (big block)))").judge([s0, west])["satisfied"]
    v = _core.Oracle(world, "(push (red ball) (towards (big block)))").judge([s0, south])
    assert not v["satisfied"] and "needs to fall by 0.30 m" in v["reason"]
    assert not _core.Oracle(world, "(push (red ball) (away_from (big block)))").judge([s0, west])["satisfied"]
    east = state(world, objects={6: (3.3, 3.3, 0.0)})
    s_start = state(world, objects={6: (2.9, 3.3, 0.0)})
    assert _core.Oracle(world, "(push (red ball) (away_from (big block)))").judge([s_start, east])["satisfied"]


def test_carry(world):
    s0 = world.initial_state()
    carried = state(world, robot=(2.9 - 0.11, 3.3, 0.0), opening=0.2, holding=6, objects={6: (2.9, 3.3, 0.0)})
    dropped = state(world, robot=(2.9 - 0.11, 3.3, 0.0), objects={6: (2.9, 3.3, 0.0)})
    assert _core.Oracle(world, "(carry (red ball))").judge([s0, carried])["satisfied"]
    assert _core.Oracle(world, "(carry (red ball) (towards (big block)))").judge([s0, carried])["satisfied"]
    assert not _core.Oracle(world, "(carry (red ball) (away_from (big block)))").judge([s0, carried])["satisfied"]
    v = _core.Oracle(world, "(carry (red ball))").judge([s0, dropped])
    assert not v["satisfied"] and "not held at the end" in v["reason"]


# --- seq -----------------------------------------------------------------------------------------

def test_seq_in_order_and_out_of_order(world):
    near_red = state(world, robot=facing(3.3 - 0.09, 3.3, 0.1))
    near_blue = state(world, robot=facing(3.3 - 0.09, 0.7, 0.1))
    o = _core.Oracle(world, "(seq (approach (red ball)) (approach (blue ball)))")
    s0 = world.initial_state()
    assert o.judge([s0, near_red, near_blue])["satisfied"]
    v = o.judge([s0, near_blue, near_red])
    assert not v["satisfied"] and v["clause"] == 1 and v["clauses"] == 2
    assert v["reason"].startswith("clause 2 (approach the blue ball)")


def test_incremental_progress_matches_the_whole_sequence(world):
    near_red = state(world, robot=facing(3.3 - 0.09, 3.3, 0.1))
    near_blue = state(world, robot=facing(3.3 - 0.09, 0.7, 0.1))
    o = _core.Oracle(world, "(seq (approach (red ball)) (approach (blue ball)))")
    p = o.start(world.initial_state())
    assert (p.clause, p.satisfied) == (0, False)
    p = o.advance(p, near_red)
    assert (p.clause, p.satisfied) == (1, False)
    branch = o.advance(p, near_red)  # a sibling branch keeps its own progress
    assert (branch.clause, branch.satisfied) == (1, False)
    p = o.advance(p, near_blue)
    assert p.satisfied and o.advance(p, near_red).satisfied


def test_bad_trees_are_input_errors(world):
    for tree, message in [("(approach dog)", "unknown word 'dog'"), ("(push)", "takes 1 or 2 argument"),
                          ("(approach (towards ball))", "must be a noun phrase"), ("(red ball)", "must be a sentence"),
                          ("(approach ball", "missing ')'")]:
        with pytest.raises(langrrt.InputError) as err:
            _core.Oracle(world, tree)
        assert message in str(err.value)


# --- the command line ---------------------------------------------------------------------------

def test_cli_judge_explains(world, tmp_path):
    ep = tmp_path / "ep.json"
    ep.write_text(json.dumps({"version": 1, "command": "push the red ball", "tree": "(push (red ball))", "map": SCENE}))
    states = tmp_path / "states.json"
    s0 = world.state_to_json(world.initial_state())
    s1 = copy.deepcopy(s0)
    s1["objects"][6]["pose"] = [3.3, 3.18, 0.0]
    states.write_text(json.dumps([s0, s1]))
    r = subprocess.run([sys.executable, "-m", "langrrt", "judge", "--episode", str(ep), "--states", str(states)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "not satisfied" in r.stdout and "the red ball moved 0.12 m, needs 0.30 m" in r.stdout
    s1["objects"][6]["pose"] = [3.3, 2.9, 0.0]
    states.write_text(json.dumps({"states": [s0, s1]}))
    r = subprocess.run([sys.executable, "-m", "langrrt", "judge", "--episode", str(ep), "--states", str(states), "--json"],
                       capture_output=True, text=True)
    assert json.loads(r.stdout) == {"satisfied": True, "clause": 1, "clauses": 1, "reason": ""}
    states.write_text(json.dumps([{"robot": {}}]))
    r = subprocess.run([sys.executable, "-m", "langrrt", "judge", "--episode", str(ep), "--states", str(states)],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "states[0]" in r.stderr and "robot.pose: missing field" in r.stderr
