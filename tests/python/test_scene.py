"""The scene view and the networks on it: what it shows, the cache, batching across trees, training,
planning with a scene model."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import obj, room

import langrrt
from langrrt.language import parse
from langrrt.models.basics import Plan
from langrrt.models.cache import SceneCache
from langrrt.models.cnn import SceneCNN
from langrrt.models.network import SceneNet


def test_a_small_object_in_the_far_corner_behind_the_robot_is_visible():
    m = room(obj(0, "ball", 0.3, 0.3, color="red"))  # the robot at (1, 2) faces +x, away from it
    m["robot"]["pose"] = [3.4, 3.4, 0.785]
    world = langrrt.World(m)
    img = world.observe_scene(world.initial_state())
    assert img.shape == (256, 256, 3) and img.dtype == np.uint8
    red = np.all(np.abs(img.astype(int) - np.array(langrrt._core.color_table()["red"])) < 25, axis=2)
    rows, cols = np.nonzero(red)
    assert red.sum() >= 9  # a 0.18 m ball at 20 px/m
    # Where the scene's geometry says it is: the map's centre (2, 2) at the image's centre.
    assert abs(cols.mean() - (128 + 20 * (0.3 - 2.0))) < 1.5 and abs(rows.mean() - (128 - 20 * (0.3 - 2.0))) < 1.5
    # The egocentric 64 x 64 view of the shipped models does not show it.
    ego = world.observe(world.initial_state()).astype(int)
    assert not np.any(np.all(np.abs(ego - np.array(langrrt._core.color_table()["red"])) < 25, axis=2))


def test_a_map_too_large_for_the_scene_view_is_an_error():
    m = room()
    m["bounds"] = [0, 0, 14, 4]
    world = langrrt.World(m)
    with pytest.raises(langrrt.InputError, match="does not fit the scene view"):
        world.observe_scene(world.initial_state())


def test_a_cached_scene_gives_the_features_of_a_fresh_run():
    torch.manual_seed(0)
    net = SceneNet().eval()
    world = langrrt.World(room(obj(0, "ball", 2.6, 2.0), obj(1, "block", 1.5, 3.0, color="blue")))
    s0 = world.initial_state()
    s1 = world.extend(s0, (0.1, 0.0, 0.2))  # the robot moves, nothing else: the same arrangement
    s2 = world.extend(s0, (0.0, 0.0, 0.0, "close"))
    cache = SceneCache(net, world)
    idx = cache.lookup([s0, s1])
    assert idx.tolist() == [0, 0] and len(cache.index) == 1
    with torch.no_grad():
        fresh = net.cnn(torch.from_numpy(world.observe_scene(s1)[None]))[0]
    assert torch.equal(cache.features()[0], fresh)
    moved = world.extend(s0, (0.15, 0.0, 0.0))
    for _ in range(8):
        moved = world.extend(moved, (0.15, 0.0, 0.0)) or moved
    assert cache.lookup([moved]).tolist() == [1] or moved.object_poses.tolist() == s0.object_poses.tolist()
    assert cache.lookup([s2]).tolist()[0] == 0  # closing the fingers on nothing changes no arrangement


def test_a_push_recomputes_only_the_window_it_reaches_and_gives_the_features_and_maps_of_a_fresh_run():
    torch.manual_seed(0)
    net = SceneNet().eval()
    world = langrrt.World(room(obj(0, "ball", 1.8, 2.0), obj(1, "block", 3.0, 3.3, color="blue")))
    s0 = world.initial_state()
    pushed = s0
    for _ in range(6):  # the robot (at the room's centre, facing +x) drives into the ball
        pushed = world.extend(pushed, (0.15, 0.0, 0.0)) or pushed
    assert pushed.object_poses[0].tolist() != s0.object_poses[0].tolist()
    before, after = world.observe_scene(s0), world.observe_scene(pushed)
    w = langrrt._core.scene_window(before, after, 32, SceneCNN.GEOMETRY)
    (i0, i1, j0, j1), (a0, a1, b0, b1) = w["cells"], w["crop_cells"]
    assert (i1 - i0 + 1) * (j1 - j0 + 1) < 64 and not w["whole"]  # a few cells around the ball, not the view
    assert a0 == max(0, i0 - 2) and b1 == min(31, j1 + 2) and w["crop_px"] == (8 * a0, 8 * a1 + 8, 8 * b0, 8 * b1 + 8)
    # Every pixel that differs lies within the changed cells' receptive field.
    ys, xs = (before != after).any(2).nonzero()
    assert 8 * i0 - 12 <= ys.min() and ys.max() <= 8 * i1 + 15 and 8 * j0 - 12 <= xs.min() and xs.max() <= 8 * j1 + 15
    assert langrrt._core.scene_window(before, before, 32, SceneCNN.GEOMETRY) is None
    cache = SceneCache(net, world)
    plan = Plan.of(parse("push the ball").tree.clauses[0])
    cache.step([plan], [s0], [torch.zeros(plan.words, 64)])
    out = cache.step([plan], [pushed], [torch.zeros(plan.words, 64)], parents=[0])
    assert cache.windows[1][0] == 0  # computed from its parent's
    fresh = SceneCache(net, world)
    ref = fresh.step([plan], [pushed], [torch.zeros(plan.words, 64)])
    assert 1 not in fresh.windows
    assert torch.allclose(cache.features()[1], fresh.features()[0], atol=1e-6)
    assert torch.allclose(out.mean, ref.mean, atol=1e-5) and torch.allclose(out.logmaps, ref.logmaps, atol=1e-4)


@pytest.mark.parametrize("arch,readout,relation", [
    ("compositional", "centroid", "none"), ("bow", "centroid", "none"), ("compositional", "peak", "none"),
    ("bow", "peak", "none"), ("compositional", "peak", "centroid"), ("compositional", "centroid", "peak"),
    ("compositional", "peak", "centroid-near")])
def test_batching_across_trees_gives_the_per_tree_loss_and_gradients(arch, readout, relation):
    torch.manual_seed(1)
    net = SceneNet(arch, readout=readout, relation=relation)
    world = langrrt.World(room(obj(0, "ball", 2.6, 2.0), obj(1, "block", 1.5, 3.0, color="blue")))
    states = [world.initial_state(), world.extend(world.initial_state(), (0.1, 0.05, 0.3))]
    plans = [Plan.of(parse(t).tree) for t in ("push the red ball towards the blue block", "grab the ball",
                                                "approach the blue block near the ball")]
    frames = [(0, 0), (1, 1), (2, 0)]
    feats = net.cnn(torch.from_numpy(np.stack([world.observe_scene(s) for s in states])))
    centres = torch.tensor([world.scene_centre()] * len(states), dtype=torch.float32)
    pose = torch.tensor([states[s].robot_pose for _, s in frames], dtype=torch.float32)
    prop = torch.tensor([[1.0, 0.0]] * 3)
    hidden = [torch.randn(plans[p].words, 64) * 0.1 for p, _ in frames]
    index = torch.tensor([s for _, s in frames])

    def loss_of(outs):
        return sum((o.mean ** 2).sum() + o.stop_logit.sum() + o.attention[-1].max() for o in outs)

    together = list(net.forward_frames([plans[p] for p, _ in frames], feats, centres, index, pose, prop, hidden))
    alone = [net.forward_frames([plans[p]], feats, centres, index[k:k + 1], pose[k:k + 1], prop[k:k + 1],
                                [hidden[k]])[0] for k, (p, _) in enumerate(frames)]
    for a, b in zip(together, alone):
        assert torch.allclose(a.mean, b.mean, atol=1e-5) and torch.allclose(a.stop_logit, b.stop_logit, atol=1e-5)
        assert all(torch.allclose(x, y, atol=1e-6) for x, y in zip(a.attention, b.attention))
    params = [p for p in net.parameters()]
    g1 = torch.autograd.grad(loss_of(together), params, allow_unused=True, retain_graph=True)
    g2 = torch.autograd.grad(loss_of(alone), params, allow_unused=True)
    for x, y in zip(g1, g2):
        assert (x is None) == (y is None)
        if x is not None:
            assert torch.allclose(x, y, atol=1e-4, rtol=1e-3)


@pytest.mark.parametrize("arch,readout,relation", [
    ("compositional", "centroid", "none"), ("bow", "centroid", "none"), ("compositional", "peak", "none"),
    ("compositional", "peak", "centroid"), ("compositional", "centroid", "peak"), ("compositional", "peak", "centroid-near")])
def test_a_tree_node_alone_gives_what_the_batch_gives_and_zero_hidden_states_may_be_shared(arch, readout, relation):
    # One node at a time (the planner's case: folded projections, stacked GRUs) against a batch
    # of two; and hidden None (frames training: maps once per command and arrangement) against
    # explicit zeros.
    torch.manual_seed(2)
    net = SceneNet(arch, readout=readout, relation=relation).eval()
    world = langrrt.World(room(obj(0, "ball", 2.6, 2.0), obj(1, "block", 1.5, 3.0, color="blue")))
    s0 = world.initial_state()
    s1 = world.extend(s0, (0.1, 0.05, 0.3))
    plan = Plan.of(parse("push the red ball towards the blue block").tree)
    h = torch.randn(plan.words, 64) * 0.3
    cache = SceneCache(net, world)
    with torch.no_grad():
        for hidden in ([h], None):
            one = cache.step([plan], [s1], hidden)[0]
            pair = cache.step([plan, plan], [s1, s0], None if hidden is None else [h, h])[0]
            for a, b in ((one.mean, pair.mean), (one.stop_logit, pair.stop_logit), (one.hidden, pair.hidden),
                         (one.grip_logits, pair.grip_logits), *zip(one.attention, pair.attention)):
                assert torch.allclose(a, b, atol=1e-5)
        zeros = cache.step([plan, plan], [s1, s0], [torch.zeros(plan.words, 64)] * 2)
        shared = cache.step([plan, plan], [s1, s0], None)
        assert torch.allclose(zeros.mean, shared.mean, atol=1e-6) and torch.allclose(zeros.hidden, shared.hidden, atol=1e-6)
        assert not torch.allclose(zeros.mean[0], zeros.mean[1])  # the robot's pose still reaches the head


def test_maps_are_distributions_and_a_modifier_starts_from_its_noun():
    net = SceneNet().eval()
    world = langrrt.World(room(obj(0, "ball", 2.6, 2.0)))
    out = SceneCache(net, world).step([Plan.of(parse("grab the red ball").tree)], [world.initial_state()],
                                      [torch.zeros(3, 64)])[0]
    for a in out.attention:
        assert torch.allclose(a.sum(), torch.tensor(1.0), atol=1e-4) and (a >= 0).all()
    assert out.mean.shape == (1, 3) and out.hidden.shape == (3, 1, 64)


@pytest.fixture(scope="module")
def demo_folders(tmp_path_factory):
    out = {}
    for name, seed, count in (("train", 31, 12), ("val", 32, 4)):
        folder = tmp_path_factory.mktemp(name)
        r = subprocess.run([sys.executable, "-m", "langrrt", "demos", "--count", str(count), "--seed", str(seed),
                            "--out", str(folder), "--quiet", "--workers", "2"], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        out[name] = folder
    return out


def test_langrrt_train_on_the_scene_view_records_diagnostics_and_plans(demo_folders, tmp_path):
    out = tmp_path / "m"
    r = subprocess.run([sys.executable, "-m", "langrrt", "train", "--data", str(demo_folders["train"]), "--out", str(out),
                        "--epochs-frames", "2", "--epochs-recurrent", "1", "--epochs2", "1", "--batch", "4",
                        "--val-data", str(demo_folders["val"]), "--threads", "1", "--quiet"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    rec = json.loads((out / "training.json").read_text())
    assert [e["stage"] for e in rec["epochs"]] == ["frames", "frames", "recurrent", "stop"]
    assert all(-1 <= e["diagnostics"]["direction_agreement"] <= 1 for e in rec["epochs"])
    assert (out / "curves.png").read_bytes()[:4] == b"\x89PNG"
    ep = json.loads(sorted(demo_folders["val"].iterdir())[0].read_text())["episode"]
    for planner in ("ours", "rnn"):
        result = langrrt.plan(ep, planner, nodes=60, seed=0, model=str(out))
        assert result.nodes >= 1 and result.success in (True, False)
    again = langrrt.plan(ep, "ours", nodes=60, seed=0, model=str(out))
    assert again.path == langrrt.plan(ep, "ours", nodes=60, seed=0, model=str(out)).path
    d = subprocess.run([sys.executable, "-m", "langrrt", "diagnose", "--model", str(out), "--data", str(demo_folders["val"]),
                        "--json"], capture_output=True, text=True)
    assert d.returncode == 0, d.stderr
    diag = json.loads(d.stdout)
    assert diag["n"] > 0 and set(diag["leaf_attention"]) <= {"noun", "color"} and diag["leaf_attention"]
    assert all(0 <= v["share"] <= 1 and 0 < v["chance"] < 1 for v in diag["leaf_attention"].values())


def test_training_with_extra_demonstrations_validation_episodes_and_the_papers_word_module(demo_folders, tmp_path):
    eps = tmp_path / "eps"
    r = subprocess.run([sys.executable, "-m", "langrrt", "maps", "--split", "test-2", "--count", "2", "--seed", "33",
                        "--out", str(eps), "--quiet"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    out = tmp_path / "m"
    r = subprocess.run([sys.executable, "-m", "langrrt", "train", "--data", str(demo_folders["train"]), "--out", str(out),
                        "--extra-data", str(demo_folders["val"]), "--epochs-frames", "1", "--epochs-recurrent", "0",
                        "--epochs2", "1", "--batch", "4", "--val-episodes", str(eps), "--word-scene", "leaves",
                        "--threads", "1", "--quiet"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    rec = json.loads((out / "training.json").read_text())
    assert rec["demonstrations"] == 16 and rec["extra_data"] == str(demo_folders["val"])
    start = rec["epochs"][-1]["diagnostics"]["start"]
    assert start["episodes"] == 2 and "all" in start["closed_loop_reach"] and "patient_phrase" in start["object_accuracy"]
    assert torch.load(out / "model.pt", weights_only=True)["word_scene"] == "leaves"
    from langrrt.models.loading import load_model

    assert load_model(out).word_scene == "leaves"
    bad = subprocess.run([sys.executable, "-m", "langrrt", "train", "--data", str(demo_folders["train"]), "--out",
                          str(out), "--extra-data", str(tmp_path / "none")], capture_output=True, text=True)
    assert bad.returncode == 2 and "--extra-data" in bad.stderr


def test_training_with_a_fovea_saves_a_model_that_plans_the_same_through_either_guide(demo_folders, tmp_path):
    from langrrt.models.loading import load_model
    from langrrt.models.export import export_model

    out = tmp_path / "m"
    r = subprocess.run([sys.executable, "-m", "langrrt", "train", "--data", str(demo_folders["train"]), "--out", str(out),
                        "--epochs-frames", "1", "--epochs-recurrent", "1", "--epochs2", "1", "--batch", "4", "--fovea",
                        "--val-data", str(demo_folders["val"]), "--threads", "1", "--quiet"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    rec = json.loads((out / "training.json").read_text())
    assert rec["config"]["fovea"] is True and "gripper_accuracy" in rec["epochs"][-1]["diagnostics"]
    net = load_model(out)
    assert net.uses_fovea and any(k.startswith("fovea.") for k in net.state_dict())
    ep = json.loads(sorted(demo_folders["val"].iterdir())[0].read_text())["episode"]
    slow = langrrt.plan(ep, "ours", nodes=60, seed=0, model=str(out))
    assert slow.guide == "python"
    manifest = export_model(out, out / "torchscript")
    assert manifest["fovea"]["size"] == 64 and manifest["fovea"]["channels"] == 16
    fast = langrrt.plan(ep, "ours", nodes=60, seed=0, model=str(out))
    assert fast.guide in ("torchscript", "python")  # torchscript where langrrt._torch was built
    # (the C++ guide's own arithmetic: the same tree here, its path to float rounding)
    assert len(fast.path) == len(slow.path)
    for a, b in zip(fast.path, slow.path):
        assert a == pytest.approx(b, abs=1e-5)


def test_a_time_budget_ends_each_stage_when_its_share_is_spent(demo_folders, tmp_path):
    from langrrt.models.train import SceneTrainConfig, train_scene

    # A budget far below one batch's time: each stage runs one batch, once, however many epochs
    # were asked for (not an epoch of one batch per epoch asked).
    cfg = SceneTrainConfig(epochs_frames=4, epochs_recurrent=3, epochs_stop=3, minutes=1e-4, threads=1)
    rec = train_scene(demo_folders["train"], tmp_path / "m", cfg, progress=False)
    assert [e["stage"] for e in rec["epochs"]] == ["frames", "recurrent", "stop"]
    assert (tmp_path / "m" / "model.pt").exists()


def test_the_frames_targets_gathered_whole_are_the_frame_by_frame_ones(demo_folders):
    from langrrt.models.data import load_scene_demos
    from langrrt.models.train import _targets

    demos = load_scene_demos(demo_folders["train"])
    frames = [(b, t) for b, d in enumerate(demos) for t in range(d.steps + 1)]
    assert all(torch.equal(x, y) for x, y in zip(_targets(demos), _targets(demos, frames)))


def test_the_auxiliary_target_is_where_a_segment_ends_but_for_leave_its_patient(demo_folders):
    from langrrt.models.data import PATIENT_TARGET_VERBS, load_scene_demos

    seen = set()
    for d in load_scene_demos(demo_folders["train"]):
        cells = d.cells.numpy()
        near = 0.71 * np.linalg.norm(cells[1] - cells[0])  # the nearest cell is within half a diagonal
        for t in range(d.steps + 1):
            c = int(d.clause[t])
            if c >= len(d.verbs) or np.isnan(float(d.patient[t, 0])):
                continue
            peak = cells[int(d.aux[t].argmax())]
            patient_gap = np.linalg.norm(peak - d.patient[t, :2].numpy())
            if d.verbs[c] in PATIENT_TARGET_VERBS:
                assert patient_gap < near, (d.tree, t)
            ends = [i for i in range(d.steps + 1) if int(d.clause[i]) == c and d.stop[i] > 0]
            end = d.robot[ends[0] if ends else d.steps, :2].numpy()
            if d.verbs[c] not in PATIENT_TARGET_VERBS:
                assert np.linalg.norm(peak - end) < near, (d.tree, t)
            seen.add(d.verbs[c] in PATIENT_TARGET_VERBS)
    assert seen == {True, False}  # the fixture's demonstrations hold a leave and another verb


def test_bfloat16_training_features_are_close_to_float32_and_the_precision_is_checked(demo_folders):
    from langrrt.models.data import load_scene_demos
    from langrrt.models.frames import cnn_bf16, demo_features
    from langrrt.models.train import frames_loss

    assert cnn_bf16("bf16") and not cnn_bf16("fp32")
    with pytest.raises(ValueError, match="cnn precision"):
        cnn_bf16("fp16")
    demos = load_scene_demos(demo_folders["train"])[:4]
    torch.manual_seed(0)
    net = SceneNet()
    f32, f16 = demo_features(net, demos, "fp32")[0], demo_features(net, demos, "bf16")[0]
    assert f16.dtype == torch.float32  # everything after the CNN stays float32
    assert (f16 - f32).abs().max() < 0.05 * f32.abs().max()
    l32, n32 = frames_loss(net, demos, 1.0, 1.0, "fp32")
    l16, n16 = frames_loss(net, demos, 1.0, 1.0, "bf16")
    assert n32 == n16 and abs(l16.item() - l32.item()) < 0.02 * abs(l32.item())
    l16.backward()
    assert net.cnn.patch.weight.grad is not None and net.cnn.patch.weight.grad.dtype == torch.float32


def _train(*args):
    return subprocess.run([sys.executable, "-m", "langrrt", "train", "--epochs-frames", "1", "--epochs-recurrent", "1",
                           "--epochs2", "1", "--batch", "4", "--threads", "1", "--quiet", *map(str, args)],
                          capture_output=True, text=True)


def _trees(folder):
    from langrrt.language.tree import parse_sexpr

    return [parse_sexpr(json.loads(f.read_text())["episode"]["tree"]) for f in sorted(folder.iterdir())]


def _common_noun(folder) -> str:
    """The noun the most demonstrations of `folder` use."""
    from collections import Counter

    from langrrt.language.lexicon import NOUNS

    return Counter(w for t in _trees(folder) for w in t.words if w in NOUNS).most_common(1)[0][0]


@pytest.mark.parametrize("arch", ["compositional", "bow"])
def test_a_new_word_learns_alone_on_its_demonstrations_and_the_rest_of_the_lexicon_stays(demo_folders, tmp_path, arch):
    from langrrt.models.loading import load_model
    from langrrt.models.train import word_parameters

    trees = _trees(demo_folders["train"])
    word = _common_noun(demo_folders["train"])
    uses = sum(word in t.words for t in trees)
    assert 0 < uses < len(trees)
    base, new = tmp_path / "base", tmp_path / "new"
    r = _train("--data", demo_folders["train"], "--out", base, "--exclude-word", word, "--arch", arch)
    assert r.returncode == 0, r.stderr
    assert json.loads((base / "training.json").read_text())["demonstrations"] == len(trees) - uses
    r = _train("--data", demo_folders["train"], "--out", new, "--new-word", word, "--from", base, "--limit", "2")
    assert r.returncode == 0, r.stderr
    rec = json.loads((new / "training.json").read_text())
    assert rec["demonstrations"] == min(2, uses) and [e["stage"] for e in rec["epochs"]] == ["frames", "recurrent"]
    before, after = load_model(str(base)), load_model(str(new))
    own = {id(p) for p in word_parameters(after, word)}
    changed = {name for (name, p), q in zip(after.named_parameters(), before.parameters()) if not torch.equal(p, q)}
    assert changed and all(id(dict(after.named_parameters())[n]) in own for n in changed)
    if arch == "bow":  # BoW's word has a head of its own, which learns with it
        assert any(n.startswith(f"heads.{word}.") for n in changed)


@pytest.mark.parametrize("args, message", [
    (["--new-word", "wug"], "--new-word: 'wug' is not a word of the lexicon"),
    (["--new-word", "cup"], "--new-word: give the model whose lexicon the word joins (--from MODEL)"),
    (["--exclude-word", "cup,wug"], "--exclude-word: 'wug' is not a word of the lexicon"),
])
def test_few_shot_flags_are_checked_before_training(demo_folders, tmp_path, args, message):
    r = _train("--data", demo_folders["train"], "--out", tmp_path / "m", *args)
    assert r.returncode == 2 and message in r.stderr and not (tmp_path / "m").exists()


def test_the_few_shot_benchmark_trains_each_shot_and_scores_the_word_on_commands_that_use_it(demo_folders, tmp_path):
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
    import few_shot

    out, word = tmp_path / "fs", _common_noun(demo_folders["train"])
    for arch in few_shot.ARCHS:  # tiny bases in place of the recipe's (the script trains them only if absent)
        r = _train("--data", demo_folders["train"], "--arch", arch, "--out", out / f"base-{arch}", "--exclude-word", word)
        assert r.returncode == 0, r.stderr
    assert few_shot.main(["--word", word, "--data", str(demo_folders["train"]), "--out", str(out), "--shots", "2",
                          "--shot-minutes", "0.05", "--count", "1", "--scan", "40", "--nodes", "15", "--seed", "3",
                          "--workers", "1", "--json-out", str(tmp_path / "fs.json")]) == 0
    got = json.loads((tmp_path / "fs.json").read_text())
    assert set(got["models"]) == {"compositional 0", "bow 0", "compositional 2", "bow 2"}
    for column in ("two", "five_six"):
        col = got["results"][column]
        assert col["n"] == 1 and 0 <= col["oracle"] <= 1
        for name in got["models"]:
            assert 0 <= col[name]["success_rate"] <= 1 and col[name]["maps"] >= 1
            assert 0 <= col[name]["object_accuracy"] <= 1 and 0 < col[name]["object_chance"] <= 1
    assert json.loads((out / "compositional-2" / "training.json").read_text())["demonstrations"] == 2
