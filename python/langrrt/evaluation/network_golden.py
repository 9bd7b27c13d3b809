"""The regression suite's goldens of the network: what every exported module and the Python guide
compute on fixed inputs, compared at a tolerance (`regress.py` runs them; see its comment for why
the learned trees themselves are not pinned bit for bit).

Fixed inputs, the same on every machine: each suite episode's start state (its scene view and
fovea, rendered by the C++ core, whose arithmetic is exact and portable), the states of the
RRT+Oracle path (an exact golden itself), and hidden states, GRU inputs and head inputs drawn from
NumPy's PCG64 generator (portable, unlike torch's vectorised normal sampler, whose bits depend on
the CPU's kernels). The outputs:

- the exported CNN on the start view, the fovea's CNN on the start fovea;
- every word module of the episode's command, in the clause's post order: `project` of the start
  features, `attend` with its children's maps (hidden state zero, and a fixed hidden state), `gru`
  on a fixed input and hidden state;
- the proposal head on fixed inputs (and the start fovea's features);
- the Python guide (`SceneModelGuide`, from model.pt) along the first CHAIN states of the
  RRT+Oracle path, for each clause: per node the stop probability, the move's likelihood q, the
  confidence, the proposal's mean and spread and the gripper's probabilities.

A tensor is kept as a signature (its size, mean, rms, SAMPLES entries at fixed positions and
PROJECTIONS projections onto fixed +-1 vectors); a guide chain as its numbers. `compare` allows
TOLERANCE relative to the output's own scale: above the noise of a changed kernel path, below what
a 1e-3 relative change of a weight tensor does (both measured: docs/testing.md#regression).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import torch

SAMPLES = 24  #: entries of a tensor kept at fixed positions
PROJECTIONS = 4  #: projections onto fixed +-1 vectors (any change anywhere in the tensor moves them)
CHAIN = 12  #: RRT+Oracle path states the Python guide is evaluated along
#: Allowed |now - golden|, relative to the scale of the output (a tensor's rms; a guide number's
#: magnitude, at least 1): measured noise of other kernel paths <= 1.7e-5; a weight tensor perturbed by
#: 1e-3 relative moves the outputs by 4e-4 to 3e-2 (docs/testing.md).
TOLERANCE = 2e-4


def signature(t: torch.Tensor) -> list[float]:
    """[n, mean, rms, samples..., projections...] of a tensor, in float64."""
    v = t.detach().double().reshape(-1).numpy()
    n = v.size
    rng = np.random.default_rng(n)  # positions and signs fixed by the size alone
    idx = rng.choice(n, size=min(n, SAMPLES), replace=False)
    signs = rng.integers(0, 2, size=(PROJECTIONS, n)) * 2.0 - 1.0
    rms = float(np.sqrt(np.mean(v * v)))
    return [float(n), float(v.mean()), rms, *map(float, v[idx]), *map(float, signs @ v / math.sqrt(n))]


def _fixed(rng: np.random.Generator, *shape: int, scale: float = 1.0) -> torch.Tensor:
    return torch.from_numpy((rng.standard_normal(shape) * scale).astype(np.float32))


def _words(tree: str):
    """(clause index, Plan) for each clause of the command."""
    from ..language.tree import parse_sexpr
    from ..models.basics import Plan

    return [(c, Plan.of(clause)) for c, clause in enumerate(parse_sexpr(tree).clauses)]


class ExportedModules:
    """The modules of an export folder, loaded when first asked for: "cnn", "fovea", "head" and each
    word as "word/arity"; `lexicon` lists the words' keys."""

    def __init__(self, export: Path):
        from ..models.export import load_export

        self.folder = Path(export)
        self.manifest = load_export(self.folder)
        if self.manifest["architecture"] != "compositional":
            raise ValueError(f"{export}: the network goldens cover the compositional lexicon only")
        self.paths = {f"{e['word']}/{e['arity']}": e["module"] for e in self.manifest["lexicon"]}
        self.paths["cnn"] = self.manifest["cnn_module"]
        self.paths["head"] = self.manifest["heads"]["module"]
        if "fovea" in self.manifest:
            self.paths["fovea"] = self.manifest["fovea"]["module"]
        self.lexicon = [f"{e['word']}/{e['arity']}" for e in self.manifest["lexicon"]]
        self._root = None

    def __contains__(self, key: str) -> bool:
        return key in self.paths

    def __getitem__(self, key: str):
        from ..models.export import load_script, submodule

        if self._root is None:
            self._root = load_script(self.folder / self.manifest["file"])
        return submodule(self._root, self.paths[key])


def _start_inputs(modules, episode: dict):
    """The start state's scene features and fovea features (None without a fovea)."""
    from .. import _core
    from ..models.view import FOVEA_EXTENT, FOVEA_SIZE, SCENE_PPM, SCENE_SIZE

    world = _core.World(episode["map"])
    s0 = world.initial_state()
    feats = modules["cnn"](torch.from_numpy(world.observe_scene(s0, SCENE_SIZE, SCENE_PPM)[None]))
    fovea = None
    if "fovea" in modules:
        fovea = modules["fovea"](torch.from_numpy(world.observe_batch([s0], FOVEA_SIZE, FOVEA_EXTENT)))
    return feats, fovea


def _word_outputs(out: dict, name: str, word, feats, child_maps, rng) -> torch.Tensor:
    """A word's outputs on the features and its children's maps; returns its map (hidden state zero)."""
    from ..models.view import C_F, HIDDEN

    projected = word.project(feats)
    logmap = word.attend(projected, child_maps, None)
    h = _fixed(rng, 1, HIDDEN, scale=0.5)
    out[f"{name}/project"] = signature(projected)
    out[f"{name}/attend"] = signature(logmap)
    out[f"{name}/attend_h"] = signature(word.attend(projected, child_maps, h))
    out[f"{name}/gru"] = signature(word.gru(_fixed(rng, 1, C_F), h))
    return logmap


@torch.no_grad()
def module_outputs(modules, episode: dict, seed: int) -> dict:
    """{output name: signature} of the modules on this episode's fixed inputs: the CNN and the
    fovea CNN on its start, its command's words in post order (each fed its children's maps), the head."""
    from ..models.view import HIDDEN

    rng = np.random.default_rng(seed)
    feats, fovea = _start_inputs(modules, episode)
    out = {"cnn": signature(feats)}
    if fovea is not None:
        out["fovea"] = signature(fovea)
    for c, plan in _words(episode["tree"]):
        maps: list[torch.Tensor] = []
        for k, (key, kids) in enumerate(zip(plan.keys, plan.children)):
            maps.append(_word_outputs(out, f"clause{c}/{k}:{key}", modules[key], feats, [maps[i] for i in kids], rng))
    args = [_fixed(rng, 1, HIDDEN, scale=0.5), _fixed(rng, 1, 2, scale=2.0), torch.tensor([[0.5, 0.0]])]
    head = modules["head"]
    if getattr(head, "reads_peak", False):  # the peak head: the fovea's place (None without one), then a peak
        args += [fovea, _fixed(rng, 1, 2, scale=2.0)]
    elif fovea is not None:
        args.append(fovea)
    out["head"] = [x for t in head(*args) for x in signature(t)]
    return out


@torch.no_grad()
def lexicon_outputs(modules, episode: dict, seed: int) -> dict:
    """{output name: signature} of every word module of the lexicon, used by a suite command or not,
    on one episode's start features, its children's maps fixed log-softmax maps."""
    from ..models.view import GRID

    rng = np.random.default_rng(seed)
    feats, _ = _start_inputs(modules, episode)
    kids = [torch.log_softmax(_fixed(rng, 1, GRID * GRID, scale=2.0), 1) for _ in range(2)]
    out: dict = {}
    for key in modules.lexicon:
        arity = int(key.rsplit("/", 1)[1])
        _word_outputs(out, key, modules[key], feats, kids[:arity], rng)
    return out


@torch.no_grad()
def guide_chain(net, episode: dict, path_states: list, path_moves: list) -> dict:
    """{clause: numbers} of the Python guide along the path's first CHAIN states (see the module's comment)."""
    from .. import _core
    from ..models.guide import SceneModelGuide

    out = {}
    for c, _ in _words(episode["tree"]):
        guide = SceneModelGuide(net, episode["tree"], _core.World(episode["map"]))
        parent, numbers = None, []
        for i, state in enumerate(path_states[:CHAIN]):
            move = (0.0, 0.0, 0.0, "keep") if i == 0 else tuple(path_moves[i - 1])
            answer, stop, q, conf, (mean, std, grip) = guide.evaluate([(parent, None, move, c, state)])[0]
            numbers += [stop, q, conf, *mean, *std, *grip]
            parent = answer
        out[f"clause{c}"] = numbers
    return out


def _scale(name: str, g: np.ndarray, kind: str) -> np.ndarray:
    """What a deviation of each number is measured against: a tensor signature's rms (its size
    exact), the magnitude of a head's or guide's number (at least 1)."""
    if kind == "modules" and name != "head":
        scale = np.full_like(g, max(g[2], 1e-6))
        scale[0] = 0.0
        return scale
    return np.maximum(np.abs(g), 1.0)


def compare(golden: dict, now: dict, where: str, kind: str) -> list[tuple[str, str, float, float]]:
    """(where, output, golden value, now) for each number out of tolerance, and for an output missing
    on either side (its values then NaN). `kind`: "modules" or "guide"."""
    bad = []
    for name in sorted(set(golden) | set(now)):
        g, n = golden.get(name), now.get(name)
        if g is None or n is None or len(g) != len(n):
            bad.append((where, name, float("nan"), float("nan")))
            continue
        g_arr, n_arr = np.asarray(g, dtype=float), np.asarray(n, dtype=float)
        diff = np.abs(n_arr - g_arr)
        for j in np.flatnonzero(~(diff <= TOLERANCE * _scale(name, g_arr, kind))):
            bad.append((where, f"{name}[{j}]", float(g_arr[j]), float(n_arr[j])))
    return bad


def dumps(data: dict) -> str:
    """JSON with floats at full (repr) precision, one output a line: diffs of the goldens stay readable."""
    lines = ["{"]
    eps = sorted(data)
    for i, ep in enumerate(eps):
        lines.append(f" {json.dumps(ep)}: {{")
        names = sorted(data[ep])
        for j, name in enumerate(names):
            lines.append(f"  {json.dumps(name)}: {json.dumps(data[ep][name])}{',' if j < len(names) - 1 else ''}")
        lines.append(" }" + ("," if i < len(eps) - 1 else ""))
    lines.append("}")
    return "\n".join(lines) + "\n"
