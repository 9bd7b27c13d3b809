"""The sparse full-resolution detector (models.cnn.SparseDetectorCNN): the dense detector's features
and gradients, computed on the view's distinct windows only."""

import warnings

import numpy as np
import pytest
import torch

from langrrt import _core
from langrrt.episodes.scenario import generate_episode
from langrrt.models.cnn import DetectorCNN, SparseDetectorCNN
from langrrt.models.view import SCENE_PPM, SCENE_SIZE


@pytest.fixture(scope="module")
def pair():
    torch.manual_seed(11)
    sparse = SparseDetectorCNN()
    dense = DetectorCNN()
    dense.load_state_dict(sparse.state_dict())
    return sparse.eval(), dense.eval()


def _views(states_of):
    out = []
    for split, index in (("test", 0), ("obstacles", 1), ("cuplid", 2), ("door", 3)):
        ep = generate_episode(split, 9, index)
        world = _core.World(ep["map"])
        out += [world.observe_scene(s, SCENE_SIZE, SCENE_PPM) for s in states_of(world)]
    return torch.from_numpy(np.stack(out))


def _close(a, b):
    return float((a - b).abs().max()) <= 1e-5 * max(1.0, float(b.abs().max()))


def test_it_equals_the_dense_detector_on_real_views_and_after_a_move(pair):
    sparse, dense = pair

    def states(world):
        s0 = world.initial_state()
        s1 = world.extend(s0, (0.15, 0.0, 0.3)) or s0
        return [s0, s1]

    views = _views(states)
    with torch.no_grad():
        assert _close(sparse(views), dense(views))
    _, _, inverse = sparse.windows(views)
    assert int(inverse.max()) + 1 < inverse.numel() / 4  # most windows repeat (floor, outside, walls)


def test_it_equals_the_dense_detector_at_the_border_and_on_uniform_and_noisy_views(pair):
    sparse, dense = pair
    rng = np.random.default_rng(2)
    views = np.full((4, SCENE_SIZE, SCENE_SIZE, 3), 200, np.uint8)
    views[1, :5, :7] = (255, 0, 0)  # a corner
    views[1, -3:, 100:120] = (0, 0, 255)  # the bottom edge
    views[1, 50:60, -2:] = 128  # the right edge, in the value the padding centres to zero
    views[2] = rng.integers(0, 256, views[2].shape)  # every window distinct
    views[3, ::2] = 0  # stripes: few distinct windows, none uniform
    views = torch.from_numpy(views)
    with torch.no_grad():
        assert _close(sparse(views), dense(views))
    win, border, _ = sparse.windows(views[:1])
    assert len(win) == 9 and sorted(border.tolist()) == list(range(9))  # a uniform view: one window a border class


def test_its_parameter_gradients_are_the_dense_detectors(pair):
    sparse, dense = pair
    views = _views(lambda world: [world.initial_state()])[:3]
    grads = []
    for net in (sparse, dense):
        net.zero_grad()
        (net(views) ** 2).sum().backward()
        grads.append({n: p.grad.clone() for n, p in net.named_parameters()})
    for name, g in grads[1].items():
        assert float((grads[0][name] - g).abs().max()) <= 1e-4 * float(g.abs().max()), name


def test_a_hash_collision_falls_back_to_comparing_windows_byte_for_byte(pair):
    _, dense = pair
    colliding = SparseDetectorCNN().eval()
    colliding.load_state_dict(dense.state_dict())
    colliding.hash_weights.zero_()  # every window of a border class now hashes alike
    views = _views(lambda world: [world.initial_state()])[:2]
    with torch.no_grad():
        assert _close(colliding(views), dense(views))


def test_it_scripts_to_the_same_features(pair):
    sparse, _ = pair
    views = _views(lambda world: [world.initial_state()])[:2]
    with warnings.catch_warnings():  # torch 2.13 deprecates TorchScript; libtorch's C++ loader reads it
        warnings.simplefilter("ignore", DeprecationWarning)
        scripted = torch.jit.script(sparse)
    with torch.no_grad():
        assert _close(scripted(views), sparse(views))


def test_the_guides_window_cache_gives_the_cnns_features_and_computes_a_move_from_a_few_windows(pair):
    from langrrt.models.cache import SceneCache
    from langrrt.models.network import SceneNet

    torch.manual_seed(3)
    net = SceneNet(cnn="sparse").eval()
    ep = generate_episode("test", 9, 4)
    world = _core.World(ep["map"])
    s0 = world.initial_state()
    pushed = s0
    for _ in range(20):  # drive ahead until something moves (or give up: then only the robot moved)
        pushed = world.extend(pushed, (0.15, 0.0, 0.0)) or world.extend(pushed, (0.0, 0.0, 0.5)) or pushed
    cache = SceneCache(net, world)
    assert cache.geometry == SparseDetectorCNN.GEOMETRY and cache.window_cache is not None
    rows0 = cache.lookup([s0])
    first = cache.window_cache.rows
    assert 9 <= first < 300  # a view's distinct windows, of its 1,024 cells
    with torch.no_grad():
        for state, row in ((s0, int(rows0[0])), (pushed, int(cache.lookup([pushed], [int(rows0[0])])[0]))):
            full = net.cnn(torch.from_numpy(world.observe_scene(state, SCENE_SIZE, SCENE_PPM)[None]))[0]
            assert _close(cache.features()[row], full)
    if pushed.scene_key() != s0.scene_key():
        assert cache.window_cache.rows - first <= 40  # the cells around what moved, not the view


def test_a_model_whose_cnn_geometry_is_not_this_versions_is_refused(tmp_path):
    from langrrt.models.loading import load_model
    from langrrt.models.network import SceneNet

    net = SceneNet(cnn="sparse")
    torch.save({"arch": "compositional", "view": "scene", "cnn": "sparse", "model": net.state_dict(),
                "cnn_geometry": dict(SparseDetectorCNN.GEOMETRY, halo_px=4)}, tmp_path / "model.pt")
    with pytest.raises(_core.InputError, match="geometry"):
        load_model(tmp_path)
    torch.save({"arch": "compositional", "view": "scene", "cnn": "sparse", "model": net.state_dict(),
                "cnn_geometry": SparseDetectorCNN.GEOMETRY}, tmp_path / "model.pt")
    assert isinstance(load_model(tmp_path).cnn, SparseDetectorCNN)


def test_the_window_cache_refuses_a_geometry_without_its_numbers():
    with pytest.raises(_core.InputError, match="halo_px"):
        _core.WindowCache({"kind": "windows", "cell_px": 8, "pad_value": 128}, SCENE_SIZE)
    with pytest.raises(_core.InputError, match="whole number"):
        _core.WindowCache(SparseDetectorCNN.GEOMETRY, 250)
