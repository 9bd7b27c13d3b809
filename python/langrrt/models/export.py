"""`langrrt export`: the lexicon as TorchScript, for a planner without Python (DESIGN §6).

One TorchScript file, `lexicon.pt`, holding the same modules as in training (scripted, not traced,
so every method keeps its control flow) as submodules of one container, so that loading compiles
each module class's code once rather than once per word (a per-module file costs libtorch about
7 ms to load; 40 of them were most of `langrrt-plan`'s start-up):

- `cnn`: the shared CNN, scene view (B, 256, 256, 3) uint8 -> features (B, 32, 32, 32);
- `words.<word>_<arity>` (BoW: `words.<word>`): each word module, with `project(features)` (its
  convolutions' scene part), `attend(projected, child_log_maps, hidden or None)` (its log-map) and
  `gru(x, hidden)`;
- `head` (compositional) or `heads.<word>` (BoW): the proposal head,
  `forward(hidden, centroid_in_robot_frame, proprioception[, fovea])` -> (mean, log_std, grip_logits, stop_logit);
- `fovea` (models with a fovea): the fovea's CNN, fovea (1, 64, 64, 3) uint8 -> features (1, 16),
  the heads' fourth input.

`manifest.json` says how to put them together: the format version, the file, the architecture,
the relation (what a word with children reads of where its children attend: models.word.RELATIONS),
the lexicon (word, arity, module), the observation (the scene view's size, scale and frame), the
grid, the hidden and attention sizes, the move scale, the stop threshold, and the torch version.

`probes.pt` holds what the modules whose arithmetic the C++ guide runs in its own loops (the
"windows" CNN's window_cells and mix_cells, the fovea CNN, the heads) answer through their
scripted methods on fixed inputs, asked of the lexicon.pt just written (`probe_answers`), and the
manifest's `probes.code` the sha256 of the code that answered (`code_digests`): the C++ lexicon
checks its loops against those answers when it loads the export, and refuses a lexicon.pt whose
code is not that code, without compiling any TorchScript (compiling it was most of langrrt-plan's
start-up).
The export is written to a temporary folder beside `out` and renamed into place: a failed export
leaves nothing half-written.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
import warnings
import zipfile
from pathlib import Path

import torch

from .. import _core
from .basics import MOVE_SCALE
from .cnn import FEATURE_NORM_EPS
from .word import near_kernel

FORMAT_VERSION = 6

#: The one TorchScript file of an export, the submodule path of its CNN, and the file of its probes.
LEXICON_FILE, CNN_MODULE, PROBES_FILE = "lexicon.pt", "cnn", "probes.pt"


class _Exported(torch.nn.Module):
    """The exported modules under one root (the manifest names each by its dotted path in it);
    `forward` is the CNN's, so the file is a module of its own to TorchScript."""

    def __init__(self, cnn: torch.nn.Module, words: torch.nn.ModuleDict, head: torch.nn.Module | None,
                 heads: torch.nn.ModuleDict | None, fovea: torch.nn.Module | None):
        super().__init__()
        self.cnn, self.words = cnn, words
        if head is not None:
            self.head = head
        if heads is not None:
            self.heads = heads
        if fovea is not None:
            self.fovea = fovea

    def forward(self, view: torch.Tensor) -> torch.Tensor:
        return self.cnn(view)


def submodule(root, path: str):
    """The module at dotted `path` (a manifest's "module") in a loaded `lexicon.pt`."""
    for name in path.split("."):
        root = getattr(root, name)
    return root


_JIT_DEPRECATED = r"`torch\.jit\.\w+` is deprecated"


def save_script(module: torch.nn.Module, path: Path) -> None:
    """torch.jit.script + torch.jit.save, their deprecation warnings (torch 2.13 points to
    torch.export) silenced: TorchScript is what libtorch's C++ loader reads, the project's fixed shape."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=_JIT_DEPRECATED, category=DeprecationWarning)
        torch.jit.save(torch.jit.script(module), str(path))


def load_script(path: str | os.PathLike):
    """torch.jit.load, its deprecation warning silenced (see save_script)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=_JIT_DEPRECATED, category=DeprecationWarning)
        return torch.jit.load(str(path))


def _ramp(n: int, scale: float) -> torch.Tensor:
    """Fixed, unremarkable probe values (1, n): no two alike, of both signs."""
    return torch.linspace(-scale, 1.3 * scale, n).view(1, n)


def probe_answers(root, manifest: dict) -> dict:
    """What each module whose arithmetic the C++ guide runs in its own loops answers through its
    scripted method on fixed inputs, `root` being the lexicon.pt the export wrote, loaded back:
    {"MODULE:METHOD": {"inputs": [...], "output": float32}} (a tuple's parts flattened and
    concatenated), what probes.pt holds. The windows CNN's window_cells on windows of varied bytes,
    one of each border class, and its mix_cells on cells of both signs scattered over a 6x6 grid
    (every corner, edge and inside neighbourhood); the fovea CNN on an image of varied bytes; each
    head's forward and, where it reads the peak, its peak, on ramps."""
    probes: dict = {}

    def ask(path: str, method: str, *inputs) -> None:
        with torch.no_grad():
            out = getattr(submodule(root, path), method)(*inputs)
        if isinstance(out, tuple):
            out = torch.cat([t.reshape(-1) for t in out])
        probes[f"{path}:{method}"] = {"inputs": list(inputs), "output": out.float().contiguous()}

    geometry = manifest["cnn_geometry"]
    if geometry["kind"] == "windows":
        side = int(geometry["cell_px"]) + 2 * int(geometry["halo_px"])
        windows = torch.arange(9 * 3 * side * side).mul(29).remainder(251).to(torch.uint8).view(9, 3, side, side)
        ask(CNN_MODULE, "window_cells", windows, torch.arange(9))
        cin = submodule(root, CNN_MODULE).mix.weight.shape[1]
        ask(CNN_MODULE, "mix_cells", torch.linspace(-1.0, 1.7, 5 * cin).view(5, cin),
            torch.arange(36).mul(7).remainder(5).view(1, 6, 6))
    if "fovea" in manifest:
        size = int(manifest["fovea"]["size"])
        ask(manifest["fovea"]["module"], "forward",
            torch.arange(size * size * 3).mul(37).remainder(256).to(torch.uint8).view(1, size, size, 3))
    heads = manifest["heads"]
    for path in [heads["module"]] if "module" in heads else list(heads["modules"].values()):
        head = submodule(root, path)
        fovea, peak = int(head.fovea), bool(head.reads_peak)
        hidden = head.linear.weight.shape[1] - 6 - fovea - (4 if peak else 0)
        ask(path, "forward", _ramp(hidden, 0.7), _ramp(2, 1.5), _ramp(2, 0.4), _ramp(fovea, 0.9) if fovea else None,
            _ramp(2, 2.1) if peak else None)
        if peak:
            ask(path, "peak", torch.log_softmax(_ramp(16, 3.0), 1), _ramp(32, 4.0).view(16, 2))
    return probes


def _top_level(data: bytes) -> list[str]:
    """The lines of TorchScript code `data` that start in the first column (a class, a function)."""
    return [line.decode() for line in data.split(b"\n") if line and not line.startswith(b" ")]


def code_block(data: bytes, header: str) -> bytes | None:
    """The block of code `data` that the line `header` opens: that line and every line after it
    up to the next one that starts in the first column (cpp/torchscript/export_probes.cpp:
    codeBlock, the same rule); an empty header, the whole of `data`; None where no line is it."""
    if not header:
        return data
    want, n, pos = header.encode(), len(data), 0

    def line_end(p: int) -> int:
        e = data.find(b"\n", p)
        return n if e < 0 else e

    while pos < n:
        end = line_end(pos)
        nxt = min(end + 1, n)
        if data[pos:end] == want:
            stop = nxt
            while stop < n and data[stop:stop + 1] in (b" ", b"\n"):
                stop = min(line_end(stop) + 1, n)
            return data[pos:stop]
        pos = nxt
    return None


def code_digests(archive: Path, root, paths: list[str]) -> dict:
    """For each module path, the blocks of lexicon.pt's code that its probed methods may run and
    their sha256 (the manifest's probes.code): the classes of the module and of its submodules,
    every function of the archive (any class may call one) and its constants. Each block is
    hashed as its record's name, a newline, its text and a NUL, in the order listed (the C++
    lexicon hashes them again: cpp/torchscript/export_probes.cpp, ExportCode::same)."""
    with zipfile.ZipFile(archive) as z:  # records named as libtorch's reader names them, without the archive's folder
        records = {name.split("/", 1)[1]: z.read(name) for name in z.namelist()
                   if name.split("/", 1)[1].startswith("code/") and name.endswith(".py")
                   or name.split("/", 1)[1] == "constants.pkl"}
    functions = [[rec, line] for rec in sorted(r for r in records if r.endswith(".py"))
                 for line in _top_level(records[rec]) if not line.startswith("class ")]
    out = {}
    for path in paths:
        blocks = []
        for qualified in sorted({m._c._type().qualified_name() for m in submodule(root, path).modules()}):
            qualifier, name = qualified.rsplit(".", 1)
            rec = "code/" + qualifier.replace(".", "/") + ".py"
            blocks.append([rec, next(line for line in _top_level(records[rec]) if line.startswith(f"class {name}("))])
        blocks += functions + [["constants.pkl", ""]]
        digest = hashlib.sha256()
        for rec, header in blocks:
            block = code_block(records[rec], header)
            assert block is not None, (rec, header)
            digest.update(rec.encode() + b"\n" + block + b"\0")
        out[path] = {"blocks": blocks, "sha256": digest.hexdigest()}
    return out


def export_model(model: str | os.PathLike, out: str | os.PathLike) -> dict:
    """Export the scene-view model in folder `model` to folder `out`; returns the manifest."""
    from .loading import load_model
    from .network import SceneNet
    from .view import (
        ATTENTION,
        C_FOVEA,
        C_ROBOT,
        C_SCENE,
        CELL_OFFSETS,
        COORD_SCALE,
        FOVEA_EXTENT,
        FOVEA_SIZE,
        GRID,
        HIDDEN,
        SCENE_PPM,
        SCENE_SIZE,
    )
    from ..planning.defaults import DEFAULTS

    try:
        net = load_model(model)
    except FileNotFoundError as e:
        raise _core.InputError(f"model: {e}") from None
    if not isinstance(net, SceneNet):
        raise _core.InputError(f"model: {model} is not a scene-view model (only those export)")
    if net.ceiling:
        raise _core.InputError(f"model: {model} is a ceiling model (its maps come from the oracle): diagnostic "
                               "only, it does not export")
    if not getattr(type(net.cnn), "EXPORTS", True):
        raise _core.InputError(f"model: {model}: its CNN ({net.cnn_name}) is not one the C++ guide runs yet; it "
                               "plans through the Python guide (langrrt plan / eval)")
    if net.exact_features:
        raise _core.InputError(f"model: {model} is a features-ceiling model (its features come from the world): "
                               "diagnostic only, it does not export")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        net.eval()
        lexicon = []
        for key in net.words:
            word, arity = (key.rsplit("_", 1)[0], int(key.rsplit("_", 1)[1])) if net.arch == "compositional" else (key, 0)
            lexicon.append({"word": word, "arity": arity, "module": f"words.{key}"})
        if net.arch == "compositional":
            heads = {"module": "head"}
        else:
            heads = {"modules": {w: f"heads.{w}" for w in net.heads}}
        fovea = {}
        if net.uses_fovea:
            fovea = {"fovea": {"module": "fovea", "size": FOVEA_SIZE, "extent_m": FOVEA_EXTENT, "channels": C_FOVEA,
                               "frame": "World.observe: centred between the finger roots, fingers up, the robot drawn"}}
        save_script(_Exported(net.cnn, net.words, net.head if net.arch == "compositional" else None,
                              net.heads if net.arch != "compositional" else None, net.fovea), tmp / LEXICON_FILE)
        manifest = {
            "format_version": FORMAT_VERSION,
            "file": LEXICON_FILE,
            "cnn_module": CNN_MODULE,
            "architecture": net.arch,
            "cnn": net.cnn_name,
            "cnn_geometry": type(net.cnn).GEOMETRY,  # how the guides compute a new arrangement's features
            # what the CNN's forward and mix_cells apply last (models.cnn.normalised); the C++ guide's mix too
            "feature_norm": {"kind": net.feature_norm, "eps": FEATURE_NORM_EPS},
            # what a word with children reads of where each child attends (models.word.RELATIONS)
            "relation": {"kind": net.relation,
                         **({"near_kernel": near_kernel().tolist()} if net.relation == "centroid-near" else {})},
            "lexicon": lexicon,
            "heads": heads,
            "observation": {"view": "scene", "size": SCENE_SIZE, "px_per_m": SCENE_PPM,
                            "frame": "the whole map, north up, centred on World.scene_centre, without the robot"},
            **fovea,
            "grid": GRID, "cell_offsets_m": [float(CELL_OFFSETS[0, 0]), float(CELL_OFFSETS[0, 1])],
            "scene_channels": C_SCENE, "robot_inputs": C_ROBOT, "hidden": HIDDEN, "attention": ATTENTION,
            "coord_scale": COORD_SCALE, "move_scale": list(MOVE_SCALE),
            "stop_threshold": float(DEFAULTS["stop_threshold"]),
            "torch_version": torch.__version__,
            "source_model": str(model),
            "source_sha256": model_digest(model),
        }
        # The loops' references, asked of the file just written (what the C++ lexicon reads), and
        # the digests of the code that answered them.
        root = load_script(tmp / LEXICON_FILE)
        probes = probe_answers(root, manifest)
        torch.save(probes, tmp / PROBES_FILE)
        paths = sorted({key.split(":")[0] for key in probes})
        manifest["probes"] = {"file": PROBES_FILE, "code": code_digests(tmp / LEXICON_FILE, root, paths)}
        (tmp / "manifest.json").write_text(json.dumps(manifest, indent=1) + "\n")
        old = None
        if out.exists():
            old = out.parent / f".{out.name}.old.{os.getpid()}"
            out.rename(old)
        tmp.rename(out)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        return manifest
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


_DIGESTS: dict = {}


def model_digest(model: str | os.PathLike) -> str:
    """sha256 of a model folder's weights: an export records it, so a retrained model is never
    planned with the export of its predecessor. Kept per (file, size, mtime): planning asks for
    it on every plan, and hashing the weights each time would cost a few ms a plan."""
    path = Path(model) / "model.pt"
    st = path.stat()
    key = (str(path.resolve()), st.st_size, st.st_mtime_ns)
    if key not in _DIGESTS:
        _DIGESTS[key] = hashlib.sha256(path.read_bytes()).hexdigest()
    return _DIGESTS[key]


def export_dir(model: str | os.PathLike) -> Path:
    """Where `langrrt export --model M` writes by default, and where planning looks: M/torchscript."""
    return Path(model) / "torchscript"


def fresh_export(model: str | os.PathLike) -> Path | None:
    """The export folder of `model` if there is one written from these very weights by this
    version's format, else None (an older format's is written again by `langrrt export`)."""
    folder = export_dir(model)
    try:
        manifest = json.loads((folder / "manifest.json").read_text())
        fresh = (manifest.get("source_sha256") == model_digest(model)
                 and manifest.get("format_version") == FORMAT_VERSION)
        return folder if fresh else None
    except (OSError, ValueError):
        return None


def load_export(folder: str | os.PathLike) -> dict:
    """The manifest of an export, checked: InputError naming the file and what is wrong."""
    folder = Path(folder)
    path = folder / "manifest.json"
    try:
        manifest = json.loads(path.read_text())
    except FileNotFoundError:
        raise _core.InputError(f"{path}: missing (not an export folder?)") from None
    except json.JSONDecodeError as e:
        raise _core.InputError(f"{path}: not JSON ({e.msg} at line {e.lineno})") from None
    if not isinstance(manifest, dict):
        raise _core.InputError(f"{path}: expected an object")
    if manifest.get("format_version") != FORMAT_VERSION:
        raise _core.InputError(f"{path}: format_version {manifest.get('format_version')!r}, expected {FORMAT_VERSION}")
    if not (folder / LEXICON_FILE).exists():
        raise _core.InputError(f"{folder / LEXICON_FILE}: missing (the export's modules)")
    if not (folder / PROBES_FILE).exists():
        raise _core.InputError(f"{folder / PROBES_FILE}: missing (the export's probes)")
    return manifest


__all__ = ["CNN_MODULE", "FORMAT_VERSION", "LEXICON_FILE", "PROBES_FILE", "code_block", "code_digests", "export_dir",
           "export_model", "fresh_export", "load_export", "load_script", "model_digest", "probe_answers", "save_script",
           "submodule"]
