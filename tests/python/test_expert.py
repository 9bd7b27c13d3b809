"""The expert on hand-built scenes (every verb, a seq of two, walls in the way, a lidded cup, a
walled-in referent), its navigation, verification by it, and the verb balance of the splits."""

import collections

import pytest
from conftest import obj, replay, room

import langrrt
from langrrt import _core
from langrrt.episodes import verify
from langrrt.episodes.expert import solve
from langrrt.episodes.scenario import clause_verbs, generate_episode

# A ball, a big block (fits the fingers only nearly face-on), a big triangle, a lidded cup, a cart
# and a house in the 4 x 4 m room; the robot at (1, 2) facing +x.
OBJECTS = [
    obj(0, "ball", 2.6, 2.0, color="red"),
    obj(1, "block", 2.0, 3.2, size="big", color="blue", theta=0.5),
    obj(2, "triangle", 3.0, 0.9, size="big", color="green", theta=1.0),
    obj(3, "cup", 1.0, 0.8, color="pink", lid="on"),
    obj(4, "cart", 3.1, 3.1, color="black", theta=0.3),
    obj(5, "house", 0.8, 3.2, color="yellow"),
]


def episode(tree, *clauses, objects=OBJECTS, **fields):
    return {"tree": tree, "map": room(*objects, **fields),
            "referents": {"clauses": [{"verb": v, "patient": p, "destination": d} for v, p, d in clauses]}}


def carried_out(ep):
    """The expert's path, replayed move by move through the physics, satisfies the oracle."""
    world = langrrt.World(ep["map"])
    r = solve(ep, world)
    assert r.success, r.reason
    states = replay(world, r.moves)
    assert states == r.states
    assert _core.Oracle(world, ep["tree"]).judge(states)["satisfied"]
    return world, r


@pytest.mark.parametrize("tree, clauses", [
    ("(approach (red ball))", [("approach", 0, None)]),
    ("(touch (big block))", [("touch", 1, None)]),
    ("(touch house)", [("touch", 5, None)]),
    ("(leave (red ball))", [("leave", 0, None)]),
    ("(grab (big block))", [("grab", 1, None)]),
    ("(grab (big triangle))", [("grab", 2, None)]),
    ("(grab (pink cup))", [("grab", 3, None)]),
    ("(open cup)", [("open", 3, None)]),
    ("(push (red ball))", [("push", 0, None)]),
    ("(push (red ball) (towards house))", [("push", 0, 5)]),
    ("(push cart (away_from (red ball)))", [("push", 4, 0)]),
    ("(carry (big triangle) (towards (red ball)))", [("carry", 2, 0)]),
    ("(carry (red ball) (away_from house))", [("carry", 0, 5)]),
    ("(seq (grab (red ball)) (approach cart))", [("grab", 0, None), ("approach", 4, None)]),
    ("(seq (open cup) (push (red ball)))", [("open", 3, None), ("push", 0, None)]),
])
def test_the_expert_carries_out_every_verb(tree, clauses):
    world, r = carried_out(episode(tree, *clauses))
    if clauses[-1][0] in ("grab", "carry"):
        assert r.states[-1].holding_index == world.index_of(clauses[-1][1]) and not r.states[-1].holding_lid


def test_grabbing_a_lidded_cup_puts_its_lid_aside_first():
    world, r = carried_out(episode("(grab (pink cup))", ("grab", 3, None)))
    assert r.states[-1].lid(3) == "off"
    assert sum(m[3] == "close" for m in r.moves) >= 2  # the lid, then the cup


def test_an_object_inside_a_lidded_cup_is_taken_out():
    objects = OBJECTS[:3] + [obj(3, "cup", 1.0, 0.8, size="big", color="pink", lid="on"),
                             obj(6, "ball", 1.0, 0.8, color="orange", inside=3)]
    world, r = carried_out(episode("(grab (orange ball))", ("grab", 6, None), objects=objects))
    assert r.states[-1].holding_index == world.index_of(6)


def test_the_expert_goes_round_a_wall():
    # A wall across the room between the robot and the ball, open at the top.
    wall = {"a": [1.8, 0.05], "b": [1.8, 3.0], "thickness": 0.1}
    ep = episode("(touch (red ball))", ("touch", 0, None), objects=OBJECTS[:1])
    ep["map"]["walls"].append(wall)
    world, r = carried_out(ep)
    assert max(s.robot_pose[1] for s in r.states) > 3.0  # it went over the top of the wall


def test_a_walled_in_referent_fails_and_is_redrawn(monkeypatch):
    box = [{"a": [2.2, 1.6], "b": [3.0, 1.6], "thickness": 0.1}, {"a": [3.0, 1.6], "b": [3.0, 2.4], "thickness": 0.1},
           {"a": [3.0, 2.4], "b": [2.2, 2.4], "thickness": 0.1}, {"a": [2.2, 2.4], "b": [2.2, 1.6], "thickness": 0.1}]
    walled = episode("(grab (red ball))", ("grab", 0, None), objects=OBJECTS[:1])
    walled["map"]["walls"] += box
    r = solve(walled)
    assert not r.success and r.reason
    # verified_episode never keeps it: the next attempt of the same index is drawn.
    real = verify.generate_episode
    monkeypatch.setattr(verify, "generate_episode",
                        lambda split, seed, index, attempt=0: dict(walled) if attempt == 0 else real(split, seed, index, attempt))
    ep, result = verify.verified_episode("test-2", 5, 0)
    assert ep["verified"]["attempt"] == 1 and ep["verified"]["planner"] == "expert" and result.success


def test_navigation_is_deterministic_and_collision_free():
    world = langrrt.World(room(*OBJECTS, walls=room()["walls"] + [{"a": [1.8, 0.05], "b": [1.8, 3.0], "thickness": 0.1}]))
    s = world.initial_state()
    goal = [(3.3, 2.0, 0.0)]
    a = world.navigate(s, goal, [], 0.03, 4000, 7)
    assert a and a == world.navigate(s, goal, [], 0.03, 4000, 7)
    assert a[0] == s.robot_pose and a[-1] == goal[0]
    for p, q in zip(a, a[1:]):
        assert world.navigation_segment_valid(s, p, q, [], 0.03)
    assert not world.navigation_valid(s, (2.6, 2.0, 0.0))  # on the ball
    assert world.navigation_valid(s, (2.6, 2.0, 0.0), [0])  # unless the ball may be touched
    assert world.navigate(s, [(1.8, 1.0, 0.0)]) == []  # inside the wall: no path
    with pytest.raises(langrrt.InputError, match="pose"):
        world.navigate(s, [(float("nan"), 1.0, 0.0)])


def test_splits_hold_the_verbs_in_equal_shares():
    # By design each block of seven clauses holds each verb once, on every attempt.
    for split in ("train", "test-56", "seq-2"):
        verbs = [v for i in range(14) for v in clause_verbs(split, 3, i)]
        for k in range(0, len(verbs) // 7 * 7, 7):
            assert sorted(verbs[k:k + 7]) == sorted(langrrt.language.lexicon.VERBS)
    for i in range(7):
        assert [c["verb"] for c in generate_episode("test-2", 3, i, attempt=2)["referents"]["clauses"]] == \
            list(clause_verbs("test-2", 3, i))
    # Verified episodes: within a factor 1.5 of 1/7 each (a verb the expert failed would fall short).
    counts = collections.Counter(c["verb"] for i in range(28)
                                 for c in verify.verified_episode("cuplid", 8, i)[0]["referents"]["clauses"])
    assert set(counts) == set(langrrt.language.lexicon.VERBS)
    assert all(28 / 7 / 1.5 <= n <= 28 / 7 * 1.5 for n in counts.values()), counts
