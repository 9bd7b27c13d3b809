"""`langrrt export`: TorchScript modules (one file) that compute what the trained ones compute, a
manifest, atomic writing, and clear errors."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch

import langrrt
import langrrt.models.export as export
from langrrt.models.loading import load_model
from langrrt.models.export import (FORMAT_VERSION, LEXICON_FILE, PROBES_FILE, code_block, code_digests, export_model,
                                   load_export, load_script, submodule)

DEFAULT = Path(__file__).resolve().parents[2] / "export" / "default"


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    out = tmp_path_factory.mktemp("exp") / "default"
    return out, export_model(DEFAULT, out)


def test_the_manifest_describes_the_lexicon_and_the_view(exported):
    out, manifest = exported
    assert manifest == json.loads((out / "manifest.json").read_text()) == load_export(out)
    assert manifest["format_version"] == FORMAT_VERSION and manifest["architecture"] == "compositional"
    assert manifest["observation"]["size"] == 256 and manifest["observation"]["px_per_m"] == 20.0
    assert manifest["grid"] == 32 and manifest["hidden"] == 64 and manifest["torch_version"] == torch.__version__
    words = {(e["word"], e["arity"]) for e in manifest["lexicon"]}
    assert {("grab", 1), ("ball", 0), ("push", 2), ("on_the_left_of", 2)} <= words
    assert manifest["file"] == LEXICON_FILE and manifest["probes"]["file"] == PROBES_FILE
    assert sorted(p.name for p in out.iterdir()) == sorted([LEXICON_FILE, "manifest.json", PROBES_FILE])
    root = load_script(out / LEXICON_FILE)  # every module the manifest names is in the one file
    for path in [e["module"] for e in manifest["lexicon"]] + [manifest["cnn_module"], manifest["heads"]["module"]]:
        assert isinstance(submodule(root, path), torch.jit.ScriptModule), path


def test_every_exported_module_computes_what_the_trained_one_does(exported):
    out, manifest = exported
    net = load_model(DEFAULT)
    root = load_script(out / manifest["file"])
    torch.manual_seed(0)
    image = torch.randint(0, 256, (2, 256, 256, 3), dtype=torch.uint8)
    with torch.no_grad():
        feats = net.cnn(image)
        assert torch.allclose(submodule(root, manifest["cnn_module"])(image), feats, atol=1e-5)
        h = torch.randn(2, 64)
        for e in manifest["lexicon"]:
            mine, theirs = net.words[f"{e['word']}_{e['arity']}"], submodule(root, e["module"])
            p = mine.project(feats)
            assert torch.allclose(theirs.project(feats), p, atol=1e-5)
            kids = [torch.log_softmax(torch.randn(2, 1024), 1) for _ in range(e["arity"])]
            for hidden in (h, None):
                assert torch.allclose(theirs.attend(p, kids, hidden), mine.attend(p, kids, hidden), atol=1e-5)
            x = torch.randn(2, 36)
            assert torch.allclose(theirs.gru(x, h), mine.cell(x, h), atol=1e-6)
        head = submodule(root, manifest["heads"]["module"])
        args = (torch.randn(3, 64), torch.randn(3, 2), torch.rand(3, 2))
        if net.uses_fovea:  # the shipped default reads the fovea: its CNN exported beside the rest
            fovea_image = torch.randint(0, 256, (3, 64, 64, 3), dtype=torch.uint8)
            f = net.fovea(fovea_image)
            assert torch.allclose(submodule(root, manifest["fovea"]["module"])(fovea_image), f, atol=1e-5)
            args = (*args, f)
        if net.head.reads_peak:  # the peak head: also the root map's peak (in the robot frame); its own method too
            args = (*args[:3], args[3] if len(args) > 3 else None, torch.randn(3, 2))
            logmap, offsets = torch.log_softmax(torch.randn(3, 1024), 1), torch.randn(1024, 2)
            assert torch.allclose(head.peak(logmap, offsets), net.head.peak(logmap, offsets), atol=1e-6)
        assert all(torch.allclose(a, b, atol=1e-6) for a, b in zip(head(*args), net.head(*args)))


def test_the_stored_probes_are_the_trained_modules_answers_and_the_digests_follow_the_code(exported):
    # What the C++ lexicon checks its loops against at load, in place of running the scripted
    # methods: the answers of the very modules that were trained, on the inputs stored beside them.
    out, manifest = exported
    net = load_model(DEFAULT).eval()
    probes = torch.load(out / PROBES_FILE)
    assert set(probes) == {"cnn:window_cells", "cnn:mix_cells", "fovea:forward", "head:forward", "head:peak"}
    trained = {"cnn": net.cnn, "fovea": net.fovea, "head": net.head}
    with torch.no_grad():
        for key, probe in probes.items():
            path, method = key.split(":")
            answer = getattr(trained[path], method)(*probe["inputs"])
            if isinstance(answer, tuple):
                answer = torch.cat([t.reshape(-1) for t in answer])
            assert torch.allclose(answer, probe["output"], atol=1e-5), key
    # The digests: of the code each probed module's classes are written in (its submodules' too)
    # and of the archive's functions; a block of another module's code is not among them.
    code = manifest["probes"]["code"]
    assert set(code) == {"cnn", "fovea", "head"}
    classes = {path: {header for _, header in e["blocks"] if header.startswith("class ")} for path, e in code.items()}
    assert "class CentroidHead(Module):" in classes["head"] and "class FoveaCNN(Module):" in classes["fovea"]
    assert "class FoveaCNN(Module):" not in classes["cnn"] and "class SparseDetectorCNN(Module):" in classes["cnn"]
    root = load_script(out / LEXICON_FILE)
    assert code_digests(out / LEXICON_FILE, root, sorted(code)) == code  # the same again from the same file
    text = b"class A(Module):\n  x : int\n\n  def f(self):\n    pass\ndef g(y: int,\n    z: int) -> int:\n  return y\n"
    assert code_block(text, "class A(Module):") == b"class A(Module):\n  x : int\n\n  def f(self):\n    pass\n"
    assert code_block(text, "def g(y: int,") == b"def g(y: int,\n    z: int) -> int:\n  return y\n"
    assert code_block(text, "class B(Module):") is None and code_block(text, "") == text


def test_a_failed_export_leaves_nothing_and_the_old_export_stands(exported, tmp_path, monkeypatch):
    out = tmp_path / "x"
    export_model(DEFAULT, out)
    before = (out / "manifest.json").read_text()
    calls = []

    def failing_save(module, path):
        calls.append(path)
        raise OSError("disk full")

    monkeypatch.setattr(export, "save_script", failing_save)
    with pytest.raises(OSError, match="disk full"):
        export_model(DEFAULT, out)
    assert len(calls) == 1
    assert (out / "manifest.json").read_text() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x"]  # no temporary folder left behind


def test_bad_exports_and_models_are_named(exported, tmp_path):
    out, _ = exported
    with pytest.raises(langrrt.InputError, match="manifest.json: missing"):
        load_export(tmp_path)
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "manifest.json").write_text(json.dumps({"format_version": 99, "lexicon": []}))
    with pytest.raises(langrrt.InputError, match=f"format_version 99, expected {FORMAT_VERSION}"):
        load_export(bad)
    (bad / "manifest.json").write_text(json.dumps({"format_version": FORMAT_VERSION, "file": LEXICON_FILE}))
    with pytest.raises(langrrt.InputError, match=f"{LEXICON_FILE}: missing"):
        load_export(bad)
    (bad / LEXICON_FILE).write_text("")
    with pytest.raises(langrrt.InputError, match=f"{PROBES_FILE}: missing"):
        load_export(bad)
    (bad / "manifest.json").write_text("{")
    with pytest.raises(langrrt.InputError, match="not JSON"):
        load_export(bad)
    r = subprocess.run([sys.executable, "-m", "langrrt", "export", "--model", str(tmp_path / "none"), "--out",
                        str(tmp_path / "o")], capture_output=True, text=True)
    assert r.returncode == 2 and "no model.pt" in r.stderr and not (tmp_path / "o").exists()
