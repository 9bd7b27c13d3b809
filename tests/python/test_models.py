"""The models' shared pieces: clause plans, the guide adapter, the greedy rollout, loading, and
the retired egocentric network that stays as the benchmark's baseline."""

import math
import subprocess
import sys

import pytest
import torch

import langrrt
from langrrt.episodes.scenario import generate_episode
from langrrt.language import parse
from langrrt.models.basics import MOVE_SCALE, Plan, move_log_likelihood
from langrrt.models.cache import SceneCache
from langrrt.models.guide import SceneModelGuide
from langrrt.models.network import SceneNet

torch.set_num_threads(1)


def test_the_network_follows_the_tree():
    a = Plan.of(parse("grab the black ball below the triangle").tree)
    b = Plan.of(parse("grab the ball below the black triangle").tree)
    assert a.keys == ("ball/0", "black/1", "triangle/0", "below/2", "grab/1")
    assert b.keys == ("ball/0", "triangle/0", "black/1", "below/2", "grab/1")
    assert a.children != b.children  # "black" feeds the object in one, the landmark in the other
    torch.manual_seed(0)
    net = SceneNet().eval()
    ep = generate_episode("train", 0, 0)
    world = langrrt.World(ep["map"])
    s = world.initial_state()
    cache = SceneCache(net, world)
    oa = cache.step([a], [s], None)[0]
    ob = cache.step([b], [s], None)[0]
    # The same leaf, but "black" weighs the ball's map in one and the triangle's in the other.
    assert torch.equal(oa.attention[0], ob.attention[0])
    assert (oa.attention[1].log() - ob.attention[2].log()).abs().max() > 1e-2  # maps of 1,024 cells: compare in logs
    assert (oa.hidden[-1] - ob.hidden[-1]).abs().max() > 1e-5  # and the difference reaches the root
    assert len(oa.attention) == 5 and oa.hidden.shape == (5, 1, 64)


def test_guide_adapter_matches_a_direct_forward_pass():
    torch.manual_seed(0)
    net = SceneNet().eval()
    ep = generate_episode("train", 0, 0)
    world = langrrt.World(ep["map"])
    s = world.initial_state()
    guide = SceneModelGuide(net, ep["tree"], world)
    (answer,) = guide.evaluate([(None, None, (0.0, 0.0, 0.0, "keep"), 0, s)])
    plan = guide.plans[0]
    out = SceneCache(net, world).step([plan], [s], None)[0]
    assert answer[1] == pytest.approx(float(torch.sigmoid(out.stop_logit[0])), abs=1e-6)
    assert answer[2] == 1.0  # the root's q
    assert torch.allclose(answer[0][1], out.hidden[:, 0])
    # A child's q is the likelihood of its move under the parent's proposal.
    move = (0.05, -0.1, 0.3, "close")
    child = world.extend(s, move)
    (kid,) = guide.evaluate([(answer[0], None, move, 0, child)])
    ll = move_log_likelihood(out.mean, out.log_std, out.grip_logits,
                             torch.tensor([move[:3]], dtype=torch.float32) / torch.tensor(MOVE_SCALE, dtype=torch.float32),
                             torch.tensor([2]))
    assert kid[2] == pytest.approx(math.exp(min(max(float(ll), -8.0), 4.0)), rel=1e-4)
    # And it steers the C++ planner.
    r = langrrt.plan(ep, guide=SceneModelGuide(net, ep["tree"], world), nodes=30, seed=0)
    assert r.nodes == 30


def test_rnn_only_rolls_out_greedily():
    from langrrt.models.rollout import greedy_rollout

    torch.manual_seed(0)
    net = SceneNet().eval()
    ep = generate_episode("train", 0, 1)
    world = langrrt.World(ep["map"])
    r = greedy_rollout(net, ep, world, max_steps=10, threshold=1.1)  # never stops: runs the limit or hits a wall
    assert 1 <= len(r["states"]) <= 11 and len(r["moves"]) == len(r["states"]) - 1
    assert r["success"] == langrrt.Oracle(world, ep["tree"]).judge(r["states"])["satisfied"]


def test_a_retired_egocentric_model_file_is_refused(tmp_path):
    from langrrt.models.loading import load_model

    torch.save({"arch": "compositional", "model": {}}, tmp_path / "model.pt")
    with pytest.raises(langrrt.InputError, match="egocentric-view model"):
        load_model(tmp_path)
    with pytest.raises(FileNotFoundError, match="no model.pt"):
        load_model(tmp_path / "nothing")


@pytest.fixture(scope="module")
def demo_folder(tmp_path_factory):
    folder = tmp_path_factory.mktemp("demos")
    r = subprocess.run([sys.executable, "-m", "langrrt", "demos", "--count", "3", "--seed", "11", "--out", str(folder),
                        "--quiet"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return folder


def test_the_egocentric_baseline_trains_and_guides(demo_folder):
    """The benchmark's baseline is a working network: its loss has gradients and it steers the planner."""
    from langrrt.baselines import egocentric

    demos = egocentric.load_demos(demo_folder)
    d = demos[0]
    assert d.images.shape == (d.steps + 1, 64, 64, 3) and d.images.dtype == torch.uint8
    assert d.moves.abs().max() <= 1.0 + 1e-6 and d.stop[-1] == 1.0
    torch.manual_seed(0)
    net = egocentric.CompositionalNet()
    loss, n = egocentric.batch_loss(net, demos, 1)
    (loss / n).backward()
    assert n == sum(x.steps for x in demos) and torch.isfinite(loss)
    assert all(p.grad is not None for p in net.cnn.parameters())
    ep = generate_episode("train", 0, 0)
    r = langrrt.plan(ep, guide=egocentric.ModelGuide(net.eval(), ep["tree"]), nodes=20, seed=0)
    assert r.nodes == 20
