"""The world through the bindings: physics behaviour, determinism, observations, errors."""

import math

import numpy as np
import pytest
from conftest import obj, room

import langrrt

FWD = (0.1, 0.0, 0.0)


def run(world, state, move, n):
    for _ in range(n):
        nxt = world.extend(state, move)
        if nxt is None:
            return state, False
        state = nxt
    return state, True


def test_walls_block_the_robot_and_invalid_moves_return_none(make_world):
    w = make_world()
    s, ok = run(w, w.initial_state(), FWD, 100)
    assert not ok
    assert 3.8 < s.robot_pose[0] + 0.22 < 3.9  # the fingertips stop at the wall's face (3.9)
    nxt, why = w.extend_explained(s, FWD)
    assert nxt is None and why == "robot blocked by static geometry"


def test_obstacles_block_the_robot(make_world):
    w = make_world(obstacles=[{"polygon": [[2.0, 1.5], [2.5, 1.5], [2.5, 2.5], [2.0, 2.5]]}])
    s, ok = run(w, w.initial_state(), FWD, 20)
    assert not ok and 1.9 < s.robot_pose[0] + 0.22 < 2.0


def test_a_push_moves_a_block(make_world):
    w = make_world(obj(0, "block", 1.6, 2.0))
    s, ok = run(w, w.initial_state(), FWD, 10)
    assert ok
    moved = s.object_poses[0, 0] - 1.6
    assert moved == pytest.approx(0.49, abs=0.03)
    assert s.holding_index is None


def test_grasp_carry_release(make_world):
    w = make_world(obj(0, "triangle", 1.11, 2.0))
    s = w.extend(w.initial_state(), (0, 0, 0, "close"))
    assert s.holding_index == 0
    s, ok = run(w, s, (0.1, 0.0, 0.2), 8)
    assert ok
    # Carried: still between the fingers, 0.11 m ahead of the finger roots.
    x, y, th = s.robot_pose
    ox, oy = s.object_poses[0, :2]
    assert math.hypot(ox - (x + 0.11 * math.cos(th)), oy - (y + 0.11 * math.sin(th))) < 1e-9
    s = w.extend(s, (0, 0, 0, "open"))
    assert s.holding_index is None and s.opening == pytest.approx(0.34)
    dropped = s.object_poses[0].copy()
    s, ok = run(w, s, (-0.1, 0, 0), 3)
    assert ok and np.array_equal(s.object_poses[0], dropped)


def test_a_house_is_fixed_and_a_cart_is_pushed_not_grasped(make_world):
    w = make_world(obj(0, "house", 1.8, 2.0, color="yellow"))
    s, ok = run(w, w.initial_state(), FWD, 10)
    assert not ok and np.array_equal(s.object_poses, w.initial_state().object_poses)
    w = make_world(obj(0, "cart", 1.5, 2.0, color="blue"))
    s, ok = run(w, w.initial_state(), FWD, 5)
    assert ok and s.object_poses[0, 0] > 1.55
    assert w.extend(s, (0, 0, 0, "close")).holding_index is None


def test_the_door_opens_only_after_the_button_is_touched():
    m = room(bounds=[0, 0, 5, 4],
             walls=[{"a": [3, 0], "b": [3, 1.6], "thickness": 0.1}, {"a": [3, 2.4], "b": [3, 4], "thickness": 0.1}],
             door={"a": [3, 1.6], "b": [3, 2.4], "button": [2.9, 1.2], "open": False})
    w = langrrt.World(m)
    s, ok = run(w, w.initial_state(), FWD, 30)
    assert not ok and not s.door_open and s.robot_pose[0] < 3
    s, _ = run(w, s, (-0.1, 0, 0), 3)
    s, _ = run(w, s, (0, -0.1, 0), 8)
    assert not s.door_open
    s, _ = run(w, s, (0.05, 0, 0), 20)
    assert s.door_open
    s, _ = run(w, s, (-0.1, 0, 0), 3)
    s, _ = run(w, s, (0, 0.1, 0), 8)
    s, ok = run(w, s, FWD, 12)
    assert ok and s.robot_pose[0] > 3.3


def test_a_lid_keeps_the_object_in_its_cup():
    w = langrrt.World(room(obj(0, "cup", 1.11, 2.0, size="big", color="green", lid="on"),
                           obj(1, "ball", 1.11, 2.0, inside=0)))
    s = w.extend(w.initial_state(), (0, 0, 0, "close"))
    assert s.holding_index == 0 and s.holding_lid and s.inside_index(1) == 0
    s, _ = run(w, s, (0, 0.1, 0), 6)
    assert s.lid(0) == "off" and s.lid_pose(0)[1] > 2.5
    s = w.extend(s, (0, 0, 0, "open"))
    s, _ = run(w, s, (-0.1, 0, 0), 4)
    s, _ = run(w, s, (0, -0.1, 0), 6)
    s, _ = run(w, s, (0.1, 0, 0), 4)
    s = w.extend(s, (0, 0, 0, "close"))
    assert s.holding_index == 1 and s.inside_index(1) is None


def test_save_restore_and_extension_are_exact(make_world):
    w = make_world(obj(0, "block", 1.5, 2.17), obj(1, "triangle", 1.75, 1.8, size="big", color="blue"))
    s, _ = run(w, w.initial_state(), (0.1, 0, 0.05), 2)
    move = (0.12, 0.03, 0.2)
    first = w.extend(s, move)
    assert not np.array_equal(first.object_poses, s.object_poses)  # it really pushes
    run(w, s, (0.1, -0.05, -0.3), 5)  # other extensions in between
    assert w.extend(s, move) == first
    restored = w.state_from_json(w.state_to_json(first))
    assert restored == first
    assert w.extend(restored, move) == w.extend(first, move)
    assert w.state_to_json(w.extend(restored, move)) == w.state_to_json(w.extend(first, move))


@pytest.mark.parametrize("move, message", [
    ((0.2, 0, 0), "exceeds the step size"),
    ((0, 0, 1.0), "exceeds 0.6 rad"),
    ((float("nan"), 0, 0), "not a finite number"),
    ((0, 0, 0, "grab"), "unknown command 'grab'"),
    ((0, 0), "expected 3 or 4 entries"),
])
def test_bad_moves_raise_input_error(make_world, move, message):
    w = make_world()
    with pytest.raises(langrrt.InputError, match=message):
        w.extend(w.initial_state(), move)


def test_observation_is_egocentric_and_shows_the_object(make_world):
    w = make_world(obj(0, "block", 2.0, 2.0, size="big", color="red"))
    img = w.observe(w.initial_state())
    assert img.shape == (64, 64, 3) and img.dtype == np.uint8 and img.flags.c_contiguous
    red = (220, 30, 30)
    assert tuple(img[32 - 16, 32]) == red  # 1 m ahead = 16 px up
    assert tuple(img[32 + 16, 32]) != red
    # The proprioception: opening (normalised) and not holding.
    assert w.proprio(w.initial_state()).tolist() == [1.0, 0.0]
    batch = w.observe_batch([w.initial_state()] * 3)
    assert batch.shape == (3, 64, 64, 3) and np.array_equal(batch[1], img)
    assert w.observe(w.initial_state(), size=32, extent=2.0).shape == (32, 32, 3)


def test_map_render_shows_objects_where_they_are(make_world):
    w = make_world(obj(0, "ball", 2.0, 3.0, size="big", color="blue"))
    img = w.render_map(w.initial_state(), 50.0)
    assert img.shape == (200, 200, 3)
    assert tuple(img[50, 100]) == (40, 80, 230)  # north up: y = 3 is row 50
    with pytest.raises(langrrt.InputError, match="px_per_m"):
        w.render_map(w.initial_state(), 0.1)
