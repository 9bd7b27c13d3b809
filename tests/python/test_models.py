"""The models' shared pieces: clause plans, the guide adapter, the greedy rollout, loading."""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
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


def test_a_map_from_a_state_starts_there_and_what_it_cannot_say_is_refused():
    from langrrt.models.dagger import map_at

    ep = generate_episode("train", 0, 2)
    world = langrrt.World(ep["map"])
    s = world.extend(world.initial_state(), (0.1, 0.02, 0.1, "keep"))
    m = map_at(world, s)
    again = langrrt.World(m)
    assert again.state_to_json(again.initial_state()) == world.state_to_json(s)
    from conftest import obj, room

    w = langrrt.World(room(obj(0, "triangle", 1.11, 2.0)))
    held = w.extend(w.initial_state(), (0, 0, 0, "close"))
    assert held.holding_index == 0 and map_at(w, held) is None  # a map starts holding nothing


def test_demonstrations_from_the_models_states_are_the_experts_and_a_done_command_gives_zero_moves():
    from langrrt.models.dagger import demo_from, model_states

    torch.manual_seed(0)
    net = SceneNet().eval()
    ep = generate_episode("train", 0, 4)  # (approach house): its end state holds nothing
    world = langrrt.World(ep["map"])
    states = model_states(net, ep, world, np.random.default_rng(0), per_source=2, nodes=30)
    assert [src for src, _ in states].count("tree") == 2
    demo = demo_from(ep, world, states[-1][1], seed=0)
    if demo is not None:  # the expert's path from there satisfies the command
        w = langrrt.World(demo["episode"]["map"])
        assert langrrt.Oracle(w, ep["tree"]).judge([w.state_from_json(s) for s in demo["states"]])["satisfied"]
    # From a state that completes the command: a demonstration of zero moves.
    done_ep = {"map": ep["map"], "tree": ep["tree"], "referents": ep["referents"]}
    from langrrt.episodes.expert import solve

    end = solve(done_ep, world).states[-1]
    zero = demo_from(done_ep, world, end, seed=0)
    assert zero is not None and zero["moves"] == [] and len(zero["states"]) == 1


def test_langrrt_demos_from_a_model_writes_them_and_resumes(tmp_path):
    model = str(Path(__file__).resolve().parents[2] / "export" / "default")
    args = [sys.executable, "-m", "langrrt", "demos", "--from-model", model, "--count", "2", "--seed", "5",
            "--out", str(tmp_path / "d"), "--quiet"]
    r = subprocess.run(args, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    files = sorted((tmp_path / "d").glob("*.json"))
    assert files and all("-rollout" in f.name or "-tree" in f.name for f in files)
    again = subprocess.run(args, capture_output=True, text=True)
    assert again.returncode == 0 and "wrote 0 demonstration(s)" in again.stdout


def test_the_papers_word_module_sees_the_scene_only_through_its_childrens_maps():
    torch.manual_seed(0)
    every, leaves = SceneNet(), SceneNet(word_scene="leaves")
    leaves.load_state_dict(every.state_dict())  # the same weights; the switch is no weight
    ep = generate_episode("train", 0, 4)
    world = langrrt.World(ep["map"])
    s = world.initial_state()
    plan = Plan.of(parse("grab the red ball").tree)
    a = SceneCache(every.eval(), world).step([plan], [s], None)[0]
    b = SceneCache(leaves.eval(), world).step([plan], [s], None)[0]
    assert torch.equal(a.attention[0], b.attention[0])  # the noun, a leaf: the same map
    assert not torch.allclose(a.attention[2], b.attention[2])  # the verb no longer reads F itself
    word = leaves.words["grab_1"]
    f = torch.rand(1, 32, 32, 32)
    assert word.project(f)[0, :16].abs().max() == 0 and word.project(f)[0, 16:].abs().max() > 0
    with pytest.raises(ValueError, match="word scene"):
        SceneNet(word_scene="none")
