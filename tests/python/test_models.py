"""The networks: shapes, gradients, TorchScript, structure from the tree, training, checkpoints,
the guide adapter and the RNN-Only rollout."""

import json
import math
import subprocess
import sys

import pytest
import torch

import langrrt
from langrrt.language import parse
from langrrt.models.modules import C_FEATURES, ProposalHead, SharedCNN, WordModule
from langrrt.models.networks import BowNet, BowWord, CompositionalNet, Plan

torch.set_num_threads(1)


def batch(b=3, seed=0):
    g = torch.Generator().manual_seed(seed)
    return torch.randint(0, 255, (b, 64, 64, 3), dtype=torch.uint8, generator=g), torch.rand(b, 2, generator=g)


@pytest.mark.filterwarnings("ignore:`torch.jit.script` is deprecated:DeprecationWarning")
@pytest.mark.parametrize("module, args", [
    (SharedCNN(), lambda: batch()),
    (WordModule(0), lambda: (torch.rand(3, C_FEATURES, 16, 16), [], torch.rand(3, 64))),
    (WordModule(1), lambda: (torch.rand(3, C_FEATURES, 16, 16), [torch.rand(3, 256)], torch.rand(3, 64))),
    (WordModule(2), lambda: (torch.rand(3, C_FEATURES, 16, 16), [torch.rand(3, 256)] * 2, torch.rand(3, 64))),
    (ProposalHead(), lambda: (torch.rand(3, 64), torch.rand(3, 256))),
    (BowWord(), lambda: (torch.rand(3, C_FEATURES, 16, 16), torch.rand(3, 64))),
])
def test_modules_have_shapes_gradients_and_script(module, args):
    out = module(*args())
    outs = out if isinstance(out, tuple) else (out,)
    assert all(o.shape[0] == 3 for o in outs)
    sum(o.float().sum() for o in outs).backward()
    assert all(p.grad is not None and torch.isfinite(p.grad).all() for p in module.parameters())
    scripted = torch.jit.script(module)
    again = scripted(*args())
    again = again if isinstance(again, tuple) else (again,)
    assert [a.shape for a in again] == [o.shape for o in outs]


def test_word_attention_is_a_grayscale_map_over_the_grid():
    a, h = WordModule(1)(torch.rand(2, C_FEATURES, 16, 16), [torch.rand(2, 256)], torch.zeros(2, 64))
    assert a.shape == (2, 256) and ((a > 0) & (a < 1)).all() and h.shape == (2, 64)


def test_a_modifier_starts_from_the_map_of_what_it_modifies():
    torch.manual_seed(0)
    word = WordModule(1)
    with torch.no_grad():
        word.out.weight.zero_()
        word.out.bias.zero_()  # the word adds nothing yet: its map is its child's
    child = torch.rand(2, 256) * 0.98 + 0.01
    a, _ = word(torch.rand(2, C_FEATURES, 16, 16), [child], torch.zeros(2, 64))
    assert torch.allclose(a, child, atol=1e-5)


def test_the_proposal_starts_towards_the_attended_point():
    head = ProposalHead()
    ahead_left = torch.full((1, 16, 16), 1e-3)
    ahead_left[0, 2, 3] = 1.0  # near the top (ahead) and the left of the view (the robot's left)
    mean, _, _, _ = head(torch.zeros(1, 64), ahead_left.view(1, 256))
    behind_right = torch.flip(ahead_left, (1, 2))
    mean2, _, _, _ = head(torch.zeros(1, 64), behind_right.view(1, 256))
    forward, lateral = (mean - mean2)[0, :2]
    assert forward > 1.0 and lateral > 1.0


def test_the_network_follows_the_tree():
    a = Plan.of(parse("grab the black ball below the triangle").tree)
    b = Plan.of(parse("grab the ball below the black triangle").tree)
    assert a.keys == ("ball/0", "black/1", "triangle/0", "below/2", "grab/1")
    assert b.keys == ("ball/0", "triangle/0", "black/1", "below/2", "grab/1")
    assert a.children != b.children  # "black" feeds the object in one, the landmark in the other
    torch.manual_seed(0)
    net = CompositionalNet()
    image, proprio = batch(1)
    oa = net.step(a, image, proprio, net.initial_hidden(a, 1))
    ob = net.step(b, image, proprio, net.initial_hidden(b, 1))
    # The same leaf, but "black" weighs the ball's map in one and the triangle's in the other.
    assert torch.equal(oa.attention[0], ob.attention[0])
    assert (oa.attention[1] - ob.attention[2]).abs().mean() > 0.02
    assert (oa.hidden[-1] - ob.hidden[-1]).abs().max() > 1e-4  # and the difference reaches the root
    assert len(oa.attention) == 5 and oa.hidden.shape == (5, 1, 64)


def test_bow_combines_independent_experts():
    torch.manual_seed(0)
    net = BowNet()
    plan = Plan.of(parse("push the red block").tree)
    image, proprio = batch(2)
    out = net.step(plan, image, proprio, net.initial_hidden(plan, 2))
    # The product of Gaussian experts is sharper than any one expert.
    _, _, _, log_std, _, _ = net.words["red"](net.cnn(image, proprio), torch.zeros(2, 64))
    assert (out.log_std <= log_std + 1e-6).all() and len(out.attention) == 3


@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    folder = tmp_path_factory.mktemp("demos")
    r = subprocess.run([sys.executable, "-m", "langrrt", "demos", "--count", "6", "--seed", "11", "--out", str(folder),
                        "--quiet", "--workers", "2"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    from langrrt.models.data import load_demos

    return folder, load_demos(folder)


def test_demonstrations_load_as_tensors(demos):
    _, ds = demos
    d = ds[0]
    assert d.images.shape == (d.steps + 1, 64, 64, 3) and d.images.dtype == torch.uint8
    assert d.moves.abs().max() <= 1.0 + 1e-6 and d.stop[-1] == 1.0 and d.stop[:-1].sum() <= len(d.plans) - 1


def test_a_tiny_training_run_drives_the_loss_down(demos, tmp_path):
    from langrrt.models.train import TrainConfig, train

    folder, ds = demos
    cfg = TrainConfig(epochs_phase1=12, epochs_phase2=2, batch=6, val_episodes=0, threads=1)
    rec = train(folder, tmp_path / "m", cfg, progress=False, demos=ds)
    losses = [e["loss"] for e in rec["phases"]["1"]]
    assert losses[-1] < losses[0] - 0.5, losses
    assert (tmp_path / "m" / "model.pt").exists() and json.loads((tmp_path / "m" / "training.json").read_text())


def test_resume_gives_the_same_next_steps(demos, tmp_path):
    from langrrt.models.train import TrainConfig, load_checkpoint, train

    folder, ds = demos
    full = TrainConfig(epochs_phase1=3, epochs_phase2=1, batch=3, val_episodes=0, threads=1)
    train(folder, tmp_path / "a", full, progress=False, demos=ds)
    # A run killed after its second epoch, then resumed to the end.
    killed = TrainConfig(epochs_phase1=3, epochs_phase2=1, batch=3, val_episodes=0, threads=1, halt_after=2)
    train(folder, tmp_path / "b", killed, progress=False, demos=ds)
    assert load_checkpoint(tmp_path / "b" / "checkpoint.pt")["epoch"] == 2
    assert not (tmp_path / "b" / "model.pt").exists()
    train(folder, tmp_path / "b", full, resume=True, progress=False, demos=ds)
    a = torch.load(tmp_path / "a" / "model.pt", weights_only=True)["model"]
    b = torch.load(tmp_path / "b" / "model.pt", weights_only=True)["model"]
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def test_guide_adapter_matches_a_direct_forward_pass():
    from langrrt.models.guide import ModelGuide
    from langrrt.scenario import generate_episode

    torch.manual_seed(0)
    net = CompositionalNet().eval()
    ep = generate_episode("train", 0, 0)
    world = langrrt.World(ep["map"])
    s = world.initial_state()
    guide = ModelGuide(net, ep["tree"])
    obs = world.observe(s)
    (answer,) = guide.evaluate([(None, obs, (0.0, 0.0, 0.0, "keep"), 0, s)])
    plan = guide.plans[0]
    with torch.no_grad():
        out = net.step(plan, torch.from_numpy(obs[None]), torch.from_numpy(world.proprio(s)[None]),
                       net.initial_hidden(plan, 1))
    assert answer[1] == pytest.approx(float(torch.sigmoid(out.stop_logit[0])), abs=1e-6)
    assert answer[2] == 1.0  # the root's q
    assert torch.allclose(answer[0][1], out.hidden[:, 0])
    # A child's q is the likelihood of its move under the parent's proposal.
    from langrrt.models.data import MOVE_SCALE
    from langrrt.models.modules import move_log_likelihood

    move = (0.05, -0.1, 0.3, "close")
    child = world.extend(s, move)
    (kid,) = guide.evaluate([(answer[0], world.observe(child), move, 0, child)])
    ll = move_log_likelihood(out.mean, out.log_std, out.grip_logits,
                             torch.tensor([move[:3]], dtype=torch.float32) / torch.tensor(MOVE_SCALE, dtype=torch.float32),
                             torch.tensor([2]))
    assert kid[2] == pytest.approx(math.exp(min(max(float(ll), -8.0), 4.0)), rel=1e-4)
    # And it steers the C++ planner.
    r = langrrt.plan(ep, guide=guide, nodes=30, seed=0)
    assert r.nodes == 30


def test_rnn_only_rolls_out_greedily(tmp_path):
    from langrrt.models.rollout import greedy_rollout
    from langrrt.scenario import generate_episode

    torch.manual_seed(0)
    net = CompositionalNet().eval()
    ep = generate_episode("train", 0, 1)
    world = langrrt.World(ep["map"])
    r = greedy_rollout(net, ep, world, max_steps=10, threshold=1.1)  # never stops: runs the limit or hits a wall
    assert 1 <= len(r["states"]) <= 11 and len(r["moves"]) == len(r["states"]) - 1
    assert r["success"] == langrrt.Oracle(world, ep["tree"]).judge(r["states"])["satisfied"]


def test_plan_with_a_trained_model_folder(demos, tmp_path):
    from langrrt.models.train import TrainConfig, train

    folder, ds = demos
    train(folder, tmp_path / "m", TrainConfig(epochs_phase1=1, epochs_phase2=1, val_episodes=0, threads=1),
          progress=False, demos=ds)
    ep = json.loads(next(iter(sorted(folder.iterdir()))).read_text())["episode"]
    for planner in ("ours", "bow", "rnn"):
        r = langrrt.plan(ep, planner, nodes=20, seed=0, model=str(tmp_path / "m"))
        assert r.success in (True, False)
    with pytest.raises(langrrt.InputError, match="no model.pt"):
        langrrt.plan(ep, "ours", model=str(tmp_path / "nothing"))
