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
from langrrt.models.export import FORMAT_VERSION, LEXICON_FILE, export_model, load_export, load_script, submodule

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
    assert manifest["file"] == LEXICON_FILE and sorted(p.name for p in out.iterdir()) == [LEXICON_FILE, "manifest.json"]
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
    (bad / "manifest.json").write_text("{")
    with pytest.raises(langrrt.InputError, match="not JSON"):
        load_export(bad)
    r = subprocess.run([sys.executable, "-m", "langrrt", "export", "--model", str(tmp_path / "none"), "--out",
                        str(tmp_path / "o")], capture_output=True, text=True)
    assert r.returncode == 2 and "no model.pt" in r.stderr and not (tmp_path / "o").exists()
