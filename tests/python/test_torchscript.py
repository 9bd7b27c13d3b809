"""The C++ TorchScript guide (langrrt._torch) and `langrrt-plan`: the same answers and the same
trees as the Python guide, the fast path chosen when an export is fresh, and bad exports or
episodes named in one line with exit status 2."""

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from langrrt import _core
from langrrt.episodes.scenario import generate_episode
from langrrt.models.guide import SceneModelGuide
from langrrt.models.export import export_model, fresh_export
from langrrt.planning.plan import load_cached, plan

_torch = pytest.importorskip("langrrt._torch", reason="built without libtorch (LANGRRT_WITH_TORCH=OFF)")

ROOT = Path(__file__).resolve().parents[2]
MODELS = {"compositional": ROOT / "export" / "default", "bow": ROOT / "export" / "default-bow"}
PLAN = Path(sys.executable).with_name("langrrt-plan")


@pytest.fixture(scope="module")
def exports(tmp_path_factory):
    """Each shipped model exported afresh (the tests do not lean on make setup's copies)."""
    out = {}
    # The paper's word module (words with children see the scene only through their children's
    # maps): the default's weights under that switch, a model of its own for these tests.
    leaves = tmp_path_factory.mktemp("leaves")
    ck = torch.load(MODELS["compositional"] / "model.pt", weights_only=True)
    torch.save(dict(ck, word_scene="leaves"), leaves / "model.pt")
    MODELS["leaves"] = leaves
    # Another scene CNN (no incremental windows: its features are computed on the whole view).
    other = tmp_path_factory.mktemp("overlap")
    torch.manual_seed(3)
    from langrrt.models.network import SceneNet

    torch.save({"arch": "compositional", "view": "scene", "cnn": "overlap", "model": SceneNet(cnn="overlap").state_dict()},
               other / "model.pt")
    MODELS["overlap"] = other
    # The sparse full-resolution detector: its windows deduplicated inside cnn.pt, in C++ as in Python.
    sparse = tmp_path_factory.mktemp("sparse")
    torch.manual_seed(5)
    torch.save({"arch": "compositional", "view": "scene", "cnn": "sparse", "model": SceneNet(cnn="sparse").state_dict()},
               sparse / "model.pt")
    MODELS["sparse"] = sparse
    # Its features layer-normed per cell where the CNN hands them to the words (--feature-norm
    # layer): in the scripted mix_cells, and in the C++ guide's own mix.
    normed = tmp_path_factory.mktemp("sparse-norm")
    torch.manual_seed(7)
    torch.save({"arch": "compositional", "view": "scene", "cnn": "sparse", "feature_norm": "layer",
                "model": SceneNet(cnn="sparse", feature_norm="layer").state_dict()}, normed / "model.pt")
    MODELS["sparse-norm"] = normed
    # Models with a fovea (the heads' fourth input, rendered per node in C++), both architectures.
    for name, arch in (("fovea", "compositional"), ("fovea-bow", "bow")):
        folder = tmp_path_factory.mktemp(name)
        torch.manual_seed(4)
        torch.save({"arch": arch, "view": "scene", "fovea": True, "model": SceneNet(arch, fovea=True).state_dict()},
                   folder / "model.pt")
        MODELS[name] = folder
    # Peak heads (the map's soft-argmax into the head, at a learned temperature): with a fovea
    # (compositional), and without one (BoW: None in the fovea's place).
    for name, arch, fovea in (("peak", "compositional", True), ("peak-bow", "bow", False)):
        folder = tmp_path_factory.mktemp(name)
        torch.manual_seed(6)
        net = SceneNet(arch, fovea=fovea, readout="peak")
        with torch.no_grad():
            for p in net.parameters():
                if p.dim() == 0:  # the temperatures: not their starting value
                    p.fill_(0.9)
        torch.save({"arch": arch, "view": "scene", "fovea": fovea, "readout": "peak", "model": net.state_dict()},
                   folder / "model.pt")
        MODELS[name] = folder
    # Words that read where their children attend (--relation): the offsets from each child's
    # centroid (and its nearness), or from its soft peak, in the C++ guide's loops as in Python.
    for relation in ("centroid", "peak", "centroid-near"):
        folder = tmp_path_factory.mktemp(relation)
        torch.manual_seed(8)
        net = SceneNet(cnn="sparse", relation=relation)
        with torch.no_grad():
            for name, p in net.named_parameters():
                if name.endswith("where.weight"):  # (a term that moves the maps: larger than its start)
                    p.mul_(4.0)
                elif p.dim() == 0:
                    p.fill_(0.9)
        torch.save({"arch": "compositional", "view": "scene", "cnn": "sparse", "relation": relation,
                    "model": net.state_dict()}, folder / "model.pt")
        MODELS["relation-" + relation] = folder
    # A gated stop (the root's hidden state gates a second read-out of the stop), both architectures.
    for name, arch in (("gated-stop", "compositional"), ("gated-stop-bow", "bow")):
        folder = tmp_path_factory.mktemp(name)
        torch.manual_seed(9)
        net = SceneNet(arch, readout="peak", stop="gated")
        with torch.no_grad():
            for key, p in net.named_parameters():
                if "stop_gate" in key:  # (zero at first: the test wants the gated term in the stop)
                    p.normal_(0.0, 0.5)
        torch.save({"arch": arch, "view": "scene", "readout": "peak", "stop": "gated", "model": net.state_dict()},
                   folder / "model.pt")
        MODELS[name] = folder
    for arch, model in MODELS.items():
        folder = tmp_path_factory.mktemp("exp") / arch
        export_model(model, folder)
        out[arch] = folder
    return out


class _Paired(_core.Guide):
    """The Python guide grows the tree; the C++ guide answers each of its queries too (with its own
    state for the parent), and both answers are kept. The C++ guide's arithmetic is its own
    (cpp/torchscript/node_kernels.h), so its own tree may part from this one where a rounding
    tips a choice: the answers on one tree are what compares."""

    def __init__(self, lead, follow):
        super().__init__()
        self.lead, self.follow = lead, follow
        self.needs_observation = False
        self.pairs = []

    def evaluate(self, queries):
        answers = self.lead.evaluate([(None if p is None else p[0], obs, move, c, s) for p, obs, move, c, s in queries])
        native = self.follow.answer([(None if p is None else p[1], move, c, s) for p, _, move, c, s in queries])
        self.pairs.extend((q[3], a[1:], b[1:]) for q, a, b in zip(queries, answers, native))
        return [((a[0], b[0]),) + tuple(a[1:]) for a, b in zip(answers, native)]


def _paired(arch, exports, ep, nodes=120, params=None, held=None):
    """The Python guide's tree with the C++ guide's answers beside its own at every node, and the C++
    guide's own plan."""
    world = _core.World(ep["map"])
    net = load_cached(str(MODELS[arch]))
    lexicon = _torch.Lexicon(str(exports[arch]))
    follow = _torch.TorchGuide(lexicon, world, ep["tree"])
    if held is not None:
        follow.held_rows = held
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        paired = _Paired(SceneModelGuide(net, ep["tree"], world), follow)
        with torch.no_grad():
            py = _core.plan(world, ep["tree"], paired, nodes, 3, params=params or {}, record_nodes=True)
        cpp = _core.plan(world, ep["tree"], _torch.TorchGuide(lexicon, world, ep["tree"]), nodes, 3, params=params or {},
                         record_nodes=True)
    finally:
        torch.set_num_threads(threads)
    return py, paired.pairs, cpp


def _assert_answers_agree(pairs):
    for clause, (stop, q, conf, proposal), (stop_c, q_c, conf_c, proposal_c) in pairs:
        assert stop_c == pytest.approx(stop, abs=1e-4)
        assert q_c == pytest.approx(q, rel=1e-3, abs=1e-6)
        assert conf_c == pytest.approx(conf, abs=1e-4)
        for xs, ys in zip(proposal, proposal_c):  # mean, stddev, gripper
            assert list(ys) == pytest.approx(list(xs), abs=1e-4)


@pytest.mark.parametrize("arch", ["compositional", "bow", "leaves", "overlap", "sparse", "sparse-norm", "fovea",
                                  "fovea-bow", "peak", "peak-bow", "relation-centroid", "relation-peak",
                                  "relation-centroid-near", "gated-stop", "gated-stop-bow"])
@pytest.mark.parametrize("split", ["test-56", "seq-2"])
def test_the_cpp_guide_answers_as_the_python_guide_on_every_node_of_its_tree(arch, split, exports):
    ep = generate_episode(split, 5, 1)
    assert ep["tree"].startswith("(seq") == (split == "seq-2")
    # A low stop threshold, so that the tree reaches the second clause (its hidden states fresh).
    py, pairs, cpp = _paired(arch, exports, ep, params={"stop_threshold": 0.1} if split == "seq-2" else None)
    assert len(pairs) == py["nodes"] == cpp["nodes"]
    _assert_answers_agree(pairs)
    clauses = {a[0] for a in py["node_outputs"]}
    assert clauses == ({0, 1} if split == "seq-2" else {0})
    # The C++ guide's own tree reaches as far (the same clauses).
    assert {a[0] for a in cpp["node_outputs"]} == clauses


def test_arrangements_let_go_and_made_again_give_the_same_tree(exports):
    # The guide holds a bounded number of arrangements whole; the others keep only what they are
    # made of (their cells' neighbourhoods for the shipped "windows" CNN, a window's features and
    # projections for a "crop" one), and are made again when a node needs them. Holding one
    # changes nothing: the same tree to the last bit, and answers as the Python guide's (which
    # holds them all) on every node of its tree.
    ep = generate_episode("test", 13, 0)  # a grasp: the held object moves, arrangements by the dozen
    world = _core.World(ep["map"])
    lexicon = _torch.Lexicon(str(exports["compositional"]))
    trees = []
    for held in (None, 1):
        guide = _torch.TorchGuide(lexicon, world, ep["tree"])
        if held is not None:
            guide.held_rows = held
        trees.append(_core.plan(world, ep["tree"], guide, 300, 1, record_nodes=True))
        assert guide.arrangements > 10
        # A fovea image seen before reuses its features (the Python guide runs the CNN on every
        # node); every node's fovea is one or the other.
        assert guide.fovea_runs > 0 and guide.fovea_hits > 0
        assert guide.fovea_runs + guide.fovea_hits == len(trees[-1]["node_outputs"])
    assert trees[0]["node_outputs"] == trees[1]["node_outputs"] and trees[0]["path"] == trees[1]["path"]
    _, pairs, _ = _paired("compositional", exports, ep, nodes=300, held=1)
    _assert_answers_agree(pairs)
    with pytest.raises(_core.InputError, match="held rows: expected at least 1"):
        _torch.TorchGuide(lexicon, world, ep["tree"]).held_rows = 0


def test_planning_takes_the_fast_path_with_a_fresh_export_and_says_so(exports, tmp_path):
    model = tmp_path / "model"
    model.mkdir()
    shutil.copy(MODELS["compositional"] / "model.pt", model / "model.pt")
    ep = generate_episode("test", 9, 3)
    assert fresh_export(model) is None
    assert plan(ep, "ours", nodes=60, model=str(model)).guide == "python"
    with pytest.raises(_core.InputError, match="no export of these weights"):
        plan(ep, "ours", nodes=60, model=str(model), guide_path="torchscript")
    export_model(model, model / "torchscript")
    fast = plan(ep, "ours", nodes=60, model=str(model))
    slow = plan(ep, "ours", nodes=60, model=str(model), guide_path="python")
    assert fast.guide == "torchscript" and slow.guide == "python"
    # (the C++ guide's own arithmetic: the same tree here, its path to float rounding)
    assert len(fast.path) == len(slow.path) and fast.stop_prob == pytest.approx(slow.stop_prob, abs=1e-4)
    for a, b in zip(fast.path, slow.path):
        assert a == pytest.approx(b, abs=1e-5)
    (model / "model.pt").write_bytes((model / "model.pt").read_bytes() + b"\0")  # weights changed: export stale
    assert fresh_export(model) is None


def _run_plan(*args):
    return subprocess.run([str(PLAN), *map(str, args)], capture_output=True, text=True, timeout=120)


@pytest.fixture(scope="module")
def episode_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("ep") / "ep.json"
    path.write_text(json.dumps(generate_episode("test", 9, 2)))
    return path


def test_langrrt_plan_prints_what_langrrt_plan_json_prints(exports, episode_file, tmp_path):
    r = _run_plan("--episode", episode_file, "--model", exports["compositional"], "--nodes", 80, "--seed", 2, "--json",
                  "--out", tmp_path / "r.json", "--render", tmp_path / "r.png")
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout)
    assert got == json.loads((tmp_path / "r.json").read_text())
    py = subprocess.run([sys.executable, "-m", "langrrt", "plan", "--episode", str(episode_file), "--planner", "ours",
                         "--nodes", "80", "--seed", "2", "--json", "--guide", "torchscript"], capture_output=True, text=True)
    assert py.returncode == 0, py.stderr
    want = json.loads(py.stdout)
    for key in ("success", "nodes", "iterations", "path", "moves", "states", "final_state", "reason",
                "first_success_nodes", "planner", "seed", "command", "guide"):
        assert got[key] == want[key], key
    assert got["guide"] == "torchscript"
    from PIL import Image

    with Image.open(tmp_path / "r.png") as im:
        assert im.size[0] > 100 and im.mode == "RGB"
    help_text = _run_plan("--help").stdout
    assert "parsing English stays in Python" in help_text


@pytest.mark.parametrize("planner", ["rrt", "oracle"])
def test_langrrt_plan_runs_the_baselines_without_a_model_as_langrrt_plan_does(planner, episode_file):
    r = _run_plan("--episode", episode_file, "--planner", planner, "--nodes", 300, "--seed", 3, "--json")
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout)
    py = subprocess.run([sys.executable, "-m", "langrrt", "plan", "--episode", str(episode_file), "--planner", planner,
                         "--nodes", "300", "--seed", "3", "--json"], capture_output=True, text=True)
    assert py.returncode == 0, py.stderr
    want = json.loads(py.stdout)
    assert set(got) == set(want) | {"peak_memory_mb"} and got["peak_memory_mb"] > 10
    for key in set(want) - {"seconds"}:
        assert got[key] == want[key], key
    assert got["planner"] == planner and got["guide"] is None and got["nodes"] == 300
    bad = _run_plan("--episode", episode_file, "--planner", planner, "--model", "export/default")
    assert bad.returncode == 2 and "takes no model" in bad.stderr
    bad = _run_plan("--episode", episode_file, "--planner", "ours")
    assert bad.returncode == 2 and bad.stderr.startswith("error: --planner: expected model, rrt or oracle")


def test_langrrt_plan_plans_a_folder_of_episodes_with_one_load_as_it_plans_each(exports, tmp_path):
    folder = tmp_path / "eps"
    folder.mkdir()
    for i in range(3):
        (folder / f"e{i}.json").write_text(json.dumps(generate_episode("test", 9, 5 + i)))
    (folder / "notes.txt").write_text("not an episode")
    r = _run_plan("--episodes", folder, "--model", exports["compositional"], "--nodes", 40, "--seed", 1, "--json")
    assert r.returncode == 0, r.stderr
    lines = [json.loads(line) for line in r.stdout.splitlines()]
    assert [x["episode"] for x in lines] == [str(folder / f"e{i}.json") for i in range(3)]
    for i, got in enumerate(lines):  # the same as planning each alone
        one = _run_plan("--episode", folder / f"e{i}.json", "--model", exports["compositional"], "--nodes", 40,
                        "--seed", 1, "--json")
        want = json.loads(one.stdout)
        timing = {"seconds", "peak_memory_mb"}  # (the folder's process holds more than a single plan's)
        assert {k: v for k, v in got.items() if k not in timing} == {k: v for k, v in want.items() if k not in timing}
    (folder / "e9.json").write_text("{")  # a bad file: said before anything is planned
    r = _run_plan("--episodes", folder, "--model", exports["compositional"], "--nodes", 40)
    assert r.returncode == 2 and r.stdout == "" and "e9.json" in r.stderr
    # A command the lexicon cannot compose (its words are loaded as it is composed): also said first.
    (folder / "e9.json").write_text(json.dumps(dict(generate_episode("test", 9, 5), tree="(approach (frobnicate))")))
    r = _run_plan("--episodes", folder, "--model", exports["compositional"], "--nodes", 40)
    assert r.returncode == 2 and r.stdout == "" and "e9.json" in r.stderr and "frobnicate" in r.stderr, r.stderr
    for flags, message in ((["--episodes", tmp_path / "none"], "no such directory"),
                           (["--episodes", folder, "--episode", folder / "e0.json"], "give one"),
                           (["--episodes", folder, "--out", tmp_path / "r.json"], "take one episode")):
        r = _run_plan(*flags, "--model", exports["compositional"])
        assert r.returncode == 2 and message in r.stderr, r.stderr


def _broken(exports, tmp_path, edit):
    folder = tmp_path / "broken"
    shutil.copytree(exports["compositional"], folder)
    edit(folder)
    return folder


def _manifest_edit(change):
    def edit(folder):
        m = json.loads((folder / "manifest.json").read_text())
        change(m)
        (folder / "manifest.json").write_text(json.dumps(m))
    return edit


def _edit_code(folder, source, old, new):
    """The export's scripted code of `source` with `old` replaced (the same length): a module that
    loads, but computes something else than the C++ guide's ATen replica of it."""
    import zipfile

    path = folder / "lexicon.pt"
    edited = folder / "edited.pt"
    with zipfile.ZipFile(path) as zin, zipfile.ZipFile(edited, "w", zipfile.ZIP_STORED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename.endswith(source):
                assert old in data and len(old) == len(new), item.filename
                data = data.replace(old, new)
            zout.writestr(item, data)
    edited.replace(path)


def _edit_probe(key, change):
    """The export's stored probe `key` ("head:forward") with its answer changed: the C++ loops,
    checked against it at load, no longer give it."""
    def edit(folder):
        probes = torch.load(folder / "probes.pt")
        probes[key]["output"] = change(probes[key]["output"])
        torch.save(probes, folder / "probes.pt")
    return edit


def _first_word(m):  # (block/0: the test episode's command uses it)
    return m["lexicon"][0]


def _of_arity(m, arity):
    return next(e for e in m["lexicon"] if e["arity"] == arity)


CASES = {
    "missing folder": (None, "no such directory"),
    "malformed manifest": (lambda f: (f / "manifest.json").write_text("{not json"), "manifest.json: not JSON"),
    "another format version": (_manifest_edit(lambda m: m.update(format_version=99)), "format_version 99"),
    "missing word module": (_manifest_edit(lambda m: _first_word(m).update(module="words.nothing")), "missing word module"),
    "missing file": (lambda f: (f / "lexicon.pt").unlink(), "lexicon.pt: missing"),
    "arity disagrees": (_manifest_edit(lambda m: _first_word(m).update(module=_of_arity(m, 1)["module"])), "arity"),
    "shapes disagree": (_manifest_edit(lambda m: m.update(hidden=32)), "has shape"),
    "not a module": (lambda f: (f / "lexicon.pt").write_text("junk"), "lexicon.pt: not a TorchScript module"),
    "a word that is no word module": (_manifest_edit(lambda m: _first_word(m).update(module="head")), "not a word module"),
    "a head unlike this build's": (lambda f: _edit_code(f, "models/head.py", b"torch.select(torch.slice(y), 1, 9)",
                                                      b"torch.select(torch.slice(y), 1, 8)"),
                                   "not the proposal head this build runs"),
    "a fovea CNN unlike this build's": (lambda f: _edit_code(f, "models/cnn.py", b"x6 = torch.relu(",
                                                             b"x6 = torch.tanh("), "not the fovea CNN this build runs"),
    "a head that is no module": (_manifest_edit(lambda m: m["heads"].update(module="words")), "not a proposal head"),
    "no CNN geometry": (_manifest_edit(lambda m: m.pop("cnn_geometry")), "cnn_geometry"),
    "an unknown CNN geometry": (_manifest_edit(lambda m: m["cnn_geometry"].update(kind="tiles")),
                                "kind: expected whole, crop or windows, not 'tiles'"),
    "a crop geometry without its reach": (_manifest_edit(lambda m: m.update(cnn_geometry={
        "kind": "crop", "cell_px": 8, "reach_before": 15, "reach_after": 12})), "halo"),
    "a windows geometry without its halo": (_manifest_edit(lambda m: m.update(cnn_geometry={
        "kind": "windows", "cell_px": 8, "pad_value": 128})), "halo_px"),
    "no feature norm": (_manifest_edit(lambda m: m.pop("feature_norm")), "feature_norm: missing field"),
    "an unknown feature norm": (_manifest_edit(lambda m: m["feature_norm"].update(kind="batch")),
                                "feature_norm: kind: expected none or layer, not 'batch'"),
    "a feature norm its CNN does not apply": (_manifest_edit(lambda m: m["feature_norm"].update(kind="layer")),
                                              "its mix_cells is not the 3x3 mix across cells this build runs"),
    "no relation": (_manifest_edit(lambda m: m.pop("relation")), "relation: missing field"),
    "an unknown relation": (_manifest_edit(lambda m: m["relation"].update(kind="grid")),
                            "relation: kind: expected none, centroid, peak or centroid-near, not 'grid'"),
    "a relation its words do not read": (_manifest_edit(lambda m: m["relation"].update(kind="centroid")),
                                         "not a word module (no where.weight)"),
    "a nearness kernel of an even length": (_manifest_edit(lambda m: m.update(relation={
        "kind": "centroid-near", "near_kernel": [[0.5, 0.5]]})), "near_kernel: expected rows of an odd number of taps"),
    # What the loops are checked against: the scripted methods' answers that the export stored,
    # and the digest of the code that gave them.
    "a tampered stored probe of the head": (_edit_probe("head:forward", lambda t: t + 0.01),
                                            "not the proposal head this build runs (a probe differs)"),
    "a tampered stored probe of the window CNN": (_edit_probe("cnn:window_cells", lambda t: t * 1.01 + 0.01),
                                                  "not the window CNN this build runs (a probe differs)"),
    "a stored probe of another shape": (_edit_probe("fovea:forward", lambda t: t[:, :8]),
                                        "not the fovea CNN this build runs (a probe differs)"),
    "no stored probe of the head's peak": (lambda f: torch.save({k: v for k, v in torch.load(f / "probes.pt").items()
                                                                 if k != "head:peak"}, f / "probes.pt"),
                                           "no stored probe of its peak"),
    "a code digest that is not the code's": (_manifest_edit(lambda m: m["probes"]["code"]["head"].update(sha256="0" * 64)),
                                             "not the proposal head this build runs (its code is not the code"),
    "missing probes": (lambda f: (f / "probes.pt").unlink(), "probes.pt: missing"),
    "probes that are no probes": (lambda f: (f / "probes.pt").write_text("junk"), "probes.pt: not a probe file"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_a_bad_export_is_named_in_one_line_with_status_2_and_raises_from_python(case, exports, episode_file, tmp_path):
    edit, message = CASES[case]
    folder = tmp_path / "nowhere" if edit is None else _broken(exports, tmp_path, edit)
    r = _run_plan("--episode", episode_file, "--model", folder, "--nodes", 20)
    assert r.returncode == 2 and r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], r.stderr
    assert str(folder) in lines[0]
    ep = json.loads(episode_file.read_text())
    with pytest.raises(_core.InputError, match=re.escape(message.split(":")[-1].strip())):
        # (a word module is checked when a command first uses it: this one's does)
        _torch.TorchGuide(_torch.Lexicon(str(folder)), _core.World(ep["map"]), ep["tree"])



@pytest.mark.parametrize("content, message", [
    ("[1, 2]", "expected a JSON object"),
    ('{"tree": "(touch ball)"}', "map: missing field"),
    ("{oops", "not JSON"),
    ('{"map": {"bounds": [0, 0, 1, 1]}, "tree": "(touch ball)"}', "map"),
    ('{"map": {}, "tree": "(touch ball)", "version": 7}', "unsupported episode version"),
])
def test_a_bad_episode_is_named_with_status_2(content, message, exports, tmp_path):
    path = tmp_path / "bad.json"
    path.write_text(content)
    r = _run_plan("--episode", path, "--model", exports["compositional"])
    assert r.returncode == 2 and message in r.stderr and str(path) in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_an_episode_the_lexicon_cannot_compose_or_a_bad_flag_is_named(exports, episode_file, tmp_path):
    ep = json.loads(episode_file.read_text())
    ep["tree"] = "(touch (ball ball))"
    bad = tmp_path / "bad-tree.json"
    bad.write_text(json.dumps(ep))
    r = _run_plan("--episode", bad, "--model", exports["compositional"])
    assert r.returncode == 2 and "tree" in r.stderr and str(bad) in r.stderr
    r = _run_plan("--episode", episode_file, "--model", exports["compositional"], "--nodes", "many")
    assert r.returncode == 2 and "--nodes" in r.stderr


def test_langrrt_plan_takes_a_model_folder_as_langrrt_plan_does_and_refuses_a_stale_export(exports, episode_file,
                                                                                          tmp_path):
    model = tmp_path / "model"
    model.mkdir()
    shutil.copy(MODELS["compositional"] / "model.pt", model / "model.pt")
    r = _run_plan("--episode", episode_file, "--model", model, "--nodes", 40)
    assert r.returncode == 2 and r.stderr.startswith(f"error: model: {model}: no export in torchscript/")
    assert f"langrrt export --model {model}" in r.stderr
    shutil.copytree(exports["compositional"], model / "torchscript")
    via_model = _run_plan("--episode", episode_file, "--model", model, "--nodes", 40, "--json")
    via_export = _run_plan("--episode", episode_file, "--model", model / "torchscript", "--nodes", 40, "--json")
    assert via_model.returncode == 0 and via_export.returncode == 0, via_model.stderr + via_export.stderr
    a, b = json.loads(via_model.stdout), json.loads(via_export.stdout)
    assert a.pop("model") == str(model) and b.pop("model") == str(model / "torchscript")
    for timing in ("seconds", "peak_memory_mb"):
        a.pop(timing), b.pop(timing)
    assert a == b
    (model / "model.pt").write_bytes((model / "model.pt").read_bytes() + b"\0")  # new weights: the export is stale
    r = _run_plan("--episode", episode_file, "--model", model, "--nodes", 40)
    assert r.returncode == 2 and "the export in torchscript/ is not of these weights" in r.stderr and r.stdout == ""
    empty = tmp_path / "empty"
    empty.mkdir()
    r = _run_plan("--episode", tmp_path / "missing.json", "--model", empty)
    assert r.returncode == 2 and r.stderr.startswith(f"error: model: {empty}: no model.pt or manifest.json")


def test_an_export_whose_words_read_relations_its_manifest_does_not_name_is_refused(exports, tmp_path):
    folder = tmp_path / "relation-unnamed"
    shutil.copytree(exports["relation-centroid"], folder)
    _manifest_edit(lambda m: m["relation"].update(kind="none"))(folder)
    with pytest.raises(_core.InputError, match="reads relation inputs"):
        _torch.Lexicon(str(folder))
