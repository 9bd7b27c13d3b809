"""Scene features per arrangement of one map, for inference (the Python guide, the rollout,
explain). How a new arrangement's features are computed follows the CNN's geometry (models.cnn):
which cells a change reaches and the crop with its halo (`_core.scene_window`), or the view's
distinct windows (`_core.WindowCache`): the C++ core's arithmetic, the one the C++ guide uses too."""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor

from .. import _core
from .network import FrameOutputs, SceneNet
from .view import C_SCENE, GRID, SCENE_PPM, SCENE_SIZE, fovea_images, proprio_of
from .word import paste


class SceneCache:
    """Scene features per arrangement for one map, computed when first seen: tree nodes that move
    nothing share their parent's. A node that moves something (a push, what the robot carries) has
    its features computed from its parent's: the CNN runs only on the window of cells the change
    can reach (a crop of the view with a halo), pasted into the parent's features, and each word's
    projection likewise (`windows`). For a CNN of "windows" geometry, each distinct window of the
    episode's views is computed once and the cells mixed per arrangement. Equal views share one row."""

    def __init__(self, net: SceneNet, world: _core.World):
        self.net, self.world = net, world
        #: the CNN's geometry: "crop" recomputes a changed window alone, "windows" each distinct
        #: window once, "whole" the whole view
        self.geometry = dict(type(net.cnn).GEOMETRY)
        exact = net.exact_features  # (the features ceiling: no view, no CNN)
        self.incremental = self.geometry["kind"] == "crop" and not exact
        self.window_cache = (_core.WindowCache(self.geometry, SCENE_SIZE)
                             if self.geometry["kind"] == "windows" and not exact else None)
        self.window_cells = torch.empty(0, 0)  # per row of window_cache, its cell's features
        self.centre = torch.tensor([world.scene_centre(SCENE_SIZE, SCENE_PPM)], dtype=torch.float32)
        self.index: dict[bytes, int] = {}  # arrangement (State.scene_key) -> row of the features
        self.states: list = []  # per row, a state showing it (to render it again)
        self.windows: dict[int, tuple] = {}  # row -> (parent row, i0, i1, j0, j1): what differs from the parent
        self._rows: list[Tensor] = []  # the features, one (C, G, G) per row
        #: (word, arrangement) -> the word's scene projection; the rows and windows for forward_frames
        self.projections: dict = {"windows": self.windows, "rows": self._rows}

    def _view(self, state) -> np.ndarray:
        return self.world.observe_scene(state, SCENE_SIZE, SCENE_PPM)

    @torch.no_grad()
    def lookup(self, states, parents=None) -> Tensor:
        """Rows of `features()` for each state; `parents[i]`, the row of the state's tree parent
        (or None), lets a new arrangement be computed from its parent's."""
        rows = []
        for i, s in enumerate(states):
            key = s.scene_key()
            row = self.index.get(key)
            if row is None:
                parent = None if parents is None else parents[i]
                row = self.index[key] = self._compute(s, parent)
            rows.append(row)
        return torch.tensor(rows)

    def _compute(self, state, parent: int | None) -> int:
        if self.net.exact_features:  # the features ceiling's: from the world, not from a view
            self._rows.append(self.net.features_of([(self.world, state)])[0])  # type: ignore[operator]
            self.states.append(state)
            return len(self._rows) - 1
        image = self._view(state)
        window = None
        if parent is not None and self.incremental:
            window = _core.scene_window(self._view(self.states[parent]), image, GRID, self.geometry)
            if window is None:
                return parent  # the same view: the same features
            if window["whole"]:
                window = None  # most of the view: the whole CNN is as cheap
        if self.window_cache is not None:
            feats = self._windowed(image)
        elif window is None:
            feats = self.net.cnn(torch.from_numpy(image[None]))[0].contiguous()
        else:
            (i0, i1, j0, j1), (a0, _, b0, _), (y0, y1, x0, x1) = window["cells"], window["crop_cells"], window["crop_px"]
            crop = np.ascontiguousarray(image[y0:y1, x0:x1])
            part = self.net.cnn(torch.from_numpy(crop[None]))[0, :, i0 - a0:i1 - a0 + 1, j0 - b0:j1 - b0 + 1]
            feats = paste(self._rows[parent].view(C_SCENE, -1), part, window["cells"]).view(C_SCENE, GRID, GRID)
        self._rows.append(feats)
        self.states.append(state)
        row = len(self._rows) - 1
        if window is not None:
            self.windows[row] = (parent,) + window["cells"]
        return row

    def _windowed(self, image: np.ndarray) -> Tensor:
        """The features of a view from the episode's window cache (the C++ guide: TorchGuide::sceneRow)."""
        assert self.window_cache is not None
        index, windows, borders = self.window_cache.add(image)
        if len(windows):
            new = self.net.cnn.window_cells(torch.from_numpy(windows), torch.from_numpy(borders))
            self.window_cells = new if self.window_cells.numel() == 0 else torch.cat([self.window_cells, new])
        return self.net.cnn.mix_cells(self.window_cells, torch.from_numpy(index).view(1, GRID, GRID))[0].contiguous()

    @property
    def _shown(self) -> "_Shown":
        if not hasattr(self, "_shown_rows"):
            self._shown_rows = _Shown(self)
        return self._shown_rows

    def features(self) -> Tensor:
        return torch.stack(self._rows)

    @torch.no_grad()
    def step(self, plans, states, hidden, parents=None) -> "FrameOutputs":
        """The network on (plan, state, hidden) triples; `parents` as in lookup."""
        idx = self.lookup(states, parents)
        if self.net.ceiling:  # its maps are the referent masks of what each row shows
            self.net.bind_rows(self._shown)  # type: ignore[operator]  # CeilingNet's
        pose = torch.tensor([s.robot_pose for s in states], dtype=torch.float32)
        prop = torch.tensor([proprio_of(s) for s in states], dtype=torch.float32)
        # The rows are read through projections["rows"]; one node needs no stacked copy of them all.
        feats = self._rows[0][None] if len(states) == 1 else torch.stack(self._rows)
        fovea = self.net.fovea_features(fovea_images(self.world, states)) if self.net.uses_fovea else None
        outs = self.net.forward_frames(plans, feats, self.centre.expand(len(self._rows), 2), idx, pose, prop, hidden,
                                       self.projections, fovea=fovea)
        outs.scene_rows = idx.tolist()  #: each frame's row (a node's children compute theirs from it)
        return outs



class _Shown:
    """A SceneCache's rows as (world, state) pairs (what a ceiling model's masks are made of)."""

    def __init__(self, cache: SceneCache):
        self.cache = cache

    def __getitem__(self, row: int):
        return self.cache.world, self.cache.states[row]
