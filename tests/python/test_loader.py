"""Malformed maps and states: every kind is rejected with its field named; nothing crashes."""

import copy
import json
import math

import pytest
from conftest import obj, room
from hypothesis import HealthCheck, given, settings, strategies as st

import langrrt

GOOD = room(obj(0, "block", 2.0, 2.0), obj(1, "cup", 3.0, 1.0, size="big", color="blue", lid="on"),
            obj(2, "ball", 3.0, 1.0, inside=1))


def mutate(path, value=None, delete=False):
    m = copy.deepcopy(GOOD)
    target = m
    for key in path[:-1]:
        target = target[key]
    if delete:
        del target[path[-1]]
    else:
        target[path[-1]] = value
    return m


CASES = [
    (mutate(["objects", 0, "color"], delete=True), "map.objects[0].color: missing field"),
    (mutate(["objects", 0, "color"], 3), "map.objects[0].color: expected a string, got a number"),
    (mutate(["objects", 0, "color"], "teal"), "map.objects[0].color: unknown colour 'teal'"),
    (mutate(["objects", 0, "shape"], "sphere"), "map.objects[0].shape: unknown shape 'sphere'"),
    (mutate(["objects", 0, "size"], "huge"), "map.objects[0].size: unknown size 'huge'"),
    (mutate(["objects", 0, "pose", 1], math.nan), "map.objects[0].pose[1]: not a finite number"),
    (mutate(["objects", 0, "pose", 0], math.inf), "map.objects[0].pose[0]: not a finite number"),
    (mutate(["objects", 0, "pose"], [1, 2]), "map.objects[0].pose: expected 3 entries, got 2"),
    (mutate(["objects", 0, "id"], 1), "map.objects[1].id: duplicate id 1"),
    (mutate(["objects", 0, "id"], -3), "map.objects[0].id: expected an integer"),
    (mutate(["objects", 0, "pose", 0], 9.0), "map.objects[0]: object lies (partly) outside the map bounds"),
    (mutate(["objects", 0, "pose", 0], 3.85), "map.objects[0]: object overlaps map.walls[1]"),
    (mutate(["objects", 0, "pose"], [3.1, 1.0, 0.0]), "map.objects[1]: object overlaps map.objects[0]"),
    (mutate(["objects", 2, "inside"], 9), "map.objects[2].inside: no object with id 9"),
    (mutate(["objects", 0, "lid"], "on"), "map.objects[0].lid: only a cup has a lid"),
    (mutate(["objects", 1, "lid"], "ajar"), "map.objects[1].lid: unknown lid state 'ajar'"),
    (mutate(["walls", 1, "a"], [1, "x"]), "map.walls[1].a[1]: expected a number, got a string"),
    (mutate(["walls", 1, "thickness"], 0), "map.walls[1].thickness: expected a value in (0, 1]"),
    (mutate(["bounds"], [0, 0, -1, 4]), "map.bounds: expected [xmin, ymin, xmax, ymax]"),
    (mutate(["obstacles"], [{"polygon": [[1, 1], [2, 1]]}]), "map.obstacles[0].polygon: expected 3 to 8 entries"),
    (mutate(["obstacles"], [{"polygon": [[1, 1], [2, 1], [1.5, 1.2], [2, 2], [1, 2]]}]), "not convex"),
    (mutate(["door"], delete=True), "map.door: missing field"),
    (mutate(["door"], {"a": [1, 1], "b": [1, 1], "button": [2, 2], "open": False}), "map.door: a and b coincide"),
    (mutate(["robot", "pose"], [0.25, 2.0, math.pi / 2]), "map.robot.pose: the robot overlaps map.walls[3]"),
    (mutate(["robot", "opening"], 0.9), "map.robot.opening: opening 0.9 outside"),
    (mutate(["robot", "holding"], 42), "map.robot.holding: no object with id 42"),
    (mutate(["robot"], "here"), "map.robot: expected an object, got a string"),
    ([1, 2, 3], "map: expected an object, got a array"),
    ("{not json", "map: invalid JSON"),
]


@pytest.mark.parametrize("bad, message", CASES)
def test_malformed_maps_name_the_field(bad, message):
    with pytest.raises(langrrt.InputError) as err:
        langrrt.World(bad)
    assert message in str(err.value)


def test_input_error_is_a_value_error():
    assert issubclass(langrrt.InputError, ValueError)


def test_malformed_states_name_the_field():
    w = langrrt.World(GOOD)
    good = w.state_to_json(w.initial_state())
    assert w.state_from_json(good) == w.initial_state()
    bad = copy.deepcopy(good)
    bad["objects"][0]["id"] = 7
    with pytest.raises(langrrt.InputError, match=r"state.objects\[0\].id: no object with id 7 in the map"):
        w.state_from_json(bad)
    bad = copy.deepcopy(good)
    bad["objects"].pop()
    with pytest.raises(langrrt.InputError, match=r"state.objects: expected 3 entries, got 2"):
        w.state_from_json(bad)
    bad = copy.deepcopy(good)
    del bad["door_open"]
    with pytest.raises(langrrt.InputError, match="state.door_open: missing field"):
        w.state_from_json(bad)
    bad = copy.deepcopy(good)
    bad["robot"]["pose"] = [9, 9, 0]
    with pytest.raises(langrrt.InputError, match="state.robot.pose: the robot lies"):
        w.state_from_json(bad)


json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-10, 10) | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=5),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=6), children, max_size=4),
    max_leaves=20)


@settings(max_examples=300, deadline=None)
@given(json_values)
def test_random_json_never_crashes(value):
    try:
        langrrt.World(value)
    except langrrt.InputError:
        pass


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, prefix + (i,))


ALL_PATHS = [p for p in _paths(GOOD) if p]


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(ALL_PATHS), json_values, st.booleans())
def test_corrupted_maps_are_rejected_or_accepted_never_crash(path, value, delete):
    m = copy.deepcopy(GOOD)
    target = m
    for key in path[:-1]:
        target = target[key]
    if delete and isinstance(target, dict):
        del target[path[-1]]
    else:
        target[path[-1]] = value
    try:
        w = langrrt.World(m)
    except langrrt.InputError as e:
        assert str(e).startswith("map"), str(e)
        return
    # Accepted: it must be a valid world that round-trips.
    assert langrrt.World(w.map_json()).map_json() == w.map_json()


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=40))
def test_random_text_never_crashes(text):
    try:
        langrrt.World(text)
    except langrrt.InputError:
        pass
    try:
        langrrt.World(json.dumps({"bounds": text}))
    except langrrt.InputError:
        pass
