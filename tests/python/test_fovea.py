"""The fovea (issue: learning, grasping): an egocentric view around the fingers, fine enough to
show what lies between them, read by the proposal heads through a small CNN of its own."""

import numpy as np
import pytest
import torch
from conftest import obj, room

import langrrt
from langrrt.language import parse
from langrrt.models.basics import Plan
from langrrt.models.cache import SceneCache
from langrrt.models.network import SceneNet
from langrrt.models.view import C_FOVEA, FOVEA_EXTENT, FOVEA_SIZE, fovea_images


def _pixel(forward: float, left: float) -> tuple[int, int]:
    """The fovea pixel (row, col) of a point (forward, left) metres from between the finger roots."""
    ppm = FOVEA_SIZE / FOVEA_EXTENT
    return int(FOVEA_SIZE / 2 - ppm * forward), int(FOVEA_SIZE / 2 - ppm * left)


def test_the_fovea_shows_an_object_between_the_fingers_and_nothing_beyond_its_reach():
    empty = langrrt.World(room())
    held = langrrt.World(room(obj(0, "ball", 1.12, 2.0)))  # between the fingers (the robot at (1, 2) faces +x)
    far = langrrt.World(room(obj(0, "ball", 2.6, 2.0)))  # 1.6 m ahead: outside the 1.6 m fovea
    views = {name: fovea_images(w, [w.initial_state()])[0].numpy() for name, w in
             (("empty", empty), ("held", held), ("far", far))}
    assert views["empty"].shape == (FOVEA_SIZE, FOVEA_SIZE, 3) and views["empty"].dtype == np.uint8
    r, c = _pixel(0.12, 0.0)
    assert (views["held"][r, c] != views["empty"][r, c]).any()
    assert (views["held"][r, c, 0] > views["held"][r, c, 2])  # red
    assert np.array_equal(views["far"], views["empty"])
    # Egocentric: facing -x, a ball at x = 1.2 is behind the palm; the pixel between the fingers is floor.
    turned = langrrt.World(room(obj(0, "ball", 1.2, 2.0), robot={"pose": [1.0, 2.0, np.pi], "opening": 0.34,
                                                                 "holding": None}))
    v = fovea_images(turned, [turned.initial_state()])[0].numpy()
    assert np.array_equal(v[r, c], views["empty"][r, c])
    assert (v[_pixel(-0.2, 0.0)] != views["empty"][_pixel(-0.2, 0.0)]).any()


@pytest.mark.parametrize("arch", ["compositional", "bow"])
def test_the_heads_read_the_fovea_and_a_fovea_network_refuses_to_run_without_one(arch):
    torch.manual_seed(5)
    net = SceneNet(arch, fovea=True).eval()
    assert net.uses_fovea and not SceneNet(arch).uses_fovea
    world = langrrt.World(room(obj(0, "ball", 1.12, 2.0), obj(1, "block", 2.5, 3.0, color="blue")))
    s = world.initial_state()
    plan = Plan.of(parse("grab the red ball").tree)
    feats = net.cnn(torch.from_numpy(world.observe_scene(s)[None]))
    centres = torch.tensor([world.scene_centre()], dtype=torch.float32)
    pose = torch.tensor([s.robot_pose], dtype=torch.float32)
    prop = torch.tensor([[1.0, 0.0]])
    fovea = net.fovea_features(fovea_images(world, [s]))
    assert fovea.shape == (1, C_FOVEA)
    with torch.no_grad():
        a = net.forward_frames([plan], feats, centres, torch.tensor([0]), pose, prop, None, fovea=fovea)
        b = net.forward_frames([plan], feats, centres, torch.tensor([0]), pose, prop, None, fovea=fovea + 1.0)
        assert not torch.allclose(a.grip_logits, b.grip_logits) and not torch.allclose(a.stop_logit, b.stop_logit)
        assert torch.equal(a.logmaps, b.logmaps)  # the fovea reaches the heads alone
        with pytest.raises(ValueError, match="fovea"):
            net.forward_frames([plan], feats, centres, torch.tensor([0]), pose, prop, None)
        # Through the inference cache (what the Python guide runs): one node, and a batch of two.
        cache = SceneCache(net, world)
        s1 = world.extend(s, (0.1, 0.0, 0.2))
        one = cache.step([plan], [s1], None)[0]
        pair = cache.step([plan, plan], [s1, s], None)
        assert torch.allclose(one.mean, pair[0].mean, atol=1e-5)
        assert torch.allclose(one.grip_logits, pair[0].grip_logits, atol=1e-5)
        assert torch.allclose(pair[1].grip_logits, a.grip_logits, atol=1e-5)
