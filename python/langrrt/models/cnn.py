"""The shared scene CNN: the one network that sees the image (every word reads its features).

Each CNN states its own geometry (`GEOMETRY`): what a change to the view reaches, the one thing
the guides' feature caches need to know of it. It travels in model.pt and the export's manifest,
and the C++ core reads its numbers from there (cpp/features/scene_window.h keeps none):
- "crop": a crop of the view with a halo recomputes the cells a change reaches (cell_px,
  reach_before, reach_after, halo: cell i reads pixel rows cell_px*i - reach_after ..
  cell_px*i + reach_before);
- "windows": a cell reads only its cell_px square and halo_px pixels around it, so features are
  computed per distinct window (the view padded with pad_value) and then mixed across cells
  (`window_cells`, `mix_cells`);
- "whole": the whole view for every new arrangement.
"""

from __future__ import annotations

import functools

import torch
from torch import Tensor, nn

from .view import C_FOVEA, C_SCENE

#: How the scene CNN's features are normalised where it hands them to the words: "none", or
#: "layer" (each cell's channels to mean 0 and variance 1, no learned scale: the words' attention
#: then sees features at unit scale whatever trained the CNN, issue 43's "x 30" failure).
FEATURE_NORMS = ("none", "layer")
#: The layer norm's epsilon (a cell whose channels are all equal, empty floor, stays 0).
FEATURE_NORM_EPS = 1e-3


def normalised(x: Tensor, kind: str, eps: float = FEATURE_NORM_EPS) -> Tensor:
    """Features (B, C, G, G) normalised as `kind` (FEATURE_NORMS) says, over the channels of each cell."""
    if kind == "layer":
        mean = x.mean(1, keepdim=True)
        centred = x - mean
        return centred * torch.rsqrt((centred * centred).mean(1, keepdim=True) + eps)
    return x


class SceneCNN(nn.Module):
    """Scene view (B, 256, 256, 3) uint8 -> (B, 32, 32, 32): a 4x4 patch embedding of the full-
    resolution image (no pooling first: objects are 4-6 px), then two 3x3 convolutions."""

    #: the 4-px patch, then a 3x3 of stride 2 (padded) and a 3x3 (padded): cell i reads pixel rows
    #: 8i - 12 .. 8i + 15, and a crop's own zero padding reaches two cells in from its edge
    GEOMETRY = {"kind": "crop", "cell_px": 8, "reach_before": 15, "reach_after": 12, "halo": 2}

    def __init__(self):
        super().__init__()
        self.patch = nn.Conv2d(3, 24, 4, stride=4)
        self.down = nn.Conv2d(24, C_SCENE, 3, stride=2, padding=1)
        self.mix = nn.Conv2d(C_SCENE, C_SCENE, 3, padding=1)
        self.feature_norm = "none"  #: FEATURE_NORMS: set by the network that reads the features

    def forward(self, image: Tensor) -> Tensor:
        # The input's centring, (x - 128) / 64, folded into the first convolution: one pass fewer
        # over the largest tensor.
        bias = self.patch.bias
        assert bias is not None  # (for TorchScript)
        w = self.patch.weight * (1.0 / 64.0)
        b = bias - 128.0 * w.sum((1, 2, 3))
        if image.stride(0) != image[0].numel():  # numpy's x[None] has batch stride 0: the convolution's
            image = image.new_empty(image.shape).copy_(image)  # rounding depends on it, so one layout always
        x = image.float().permute(0, 3, 1, 2)  # converted in its own layout (a third faster than permuted)
        x = torch.relu(nn.functional.conv2d(x, w, b, stride=4))
        x = torch.relu(self.down(x))
        return normalised(torch.relu(self.mix(x)), self.feature_norm)


def _centred(image: Tensor) -> Tensor:
    """uint8 (B, H, W, 3) -> float (B, 3, H, W), (x - 128) / 64."""
    if image.stride(0) != image[0].numel():
        image = image.new_empty(image.shape).copy_(image)
    return (image.float().permute(0, 3, 1, 2) - 128.0) / 64.0


class DetectorCNN(nn.Module):
    """Shape detectors from full resolution, then a max over each cell: a 3x3 convolution on the
    256 x 256 view, a 3x3 of stride `stride` and a 3x3 (a receptive field of 7 px, or 11 px with
    stride 2: a whole object), a max-pool to the grid (each cell holds the strongest response of
    its 0.4 m, wherever the object lies in it, as an object-centred crop would), and a 3x3
    convolution across cells. 13x (stride 2) to 27x (stride 1) the patch CNN's cost."""

    view_ppm = 20.0
    GEOMETRY: dict[str, int | str] = {"kind": "whole"}

    def __init__(self, stride: int = 1):
        super().__init__()
        self.c1 = nn.Conv2d(3, 16, 3, padding=1)
        self.c2 = nn.Conv2d(16, 16 * stride, 3, stride=stride, padding=1)
        self.c3 = nn.Conv2d(16 * stride, 32, 3, padding=1)
        self.mix = nn.Conv2d(32, C_SCENE, 3, padding=1)
        self.pool = 8 // stride  #: the max-pool's size, to the 32 x 32 grid
        self.feature_norm = "none"  #: FEATURE_NORMS: set by the network that reads the features

    def forward(self, image: Tensor) -> Tensor:
        x = torch.relu(self.c1(_centred(image)))
        x = torch.relu(self.c2(x))
        x = torch.relu(self.c3(x))
        x = nn.functional.max_pool2d(x, self.pool)
        return normalised(torch.relu(self.mix(x)), self.feature_norm)


class SparseDetectorCNN(DetectorCNN):
    """DetectorCNN (stride 1) computed only where the view is not the same: equal to its dense
    forward (to float rounding; values and gradients), at a few times the patch CNN's cost.

    A cell's features depend only on its 8x8 pixels and a 3-pixel halo (three 3x3 layers): a 14x14
    window. Most windows of a scene view are empty floor or the dark outside, and many others repeat
    (a wall's straight run): about 77 of the 1,024 are distinct in a view. So the three layers run
    as valid convolutions on the distinct windows only (deduplicated by a 64-bit hash of their
    bytes with the cell's border class, checked byte for byte), and the cells' maxima are gathered
    back to the 32x32 grid before `mix`. Exactness at the image border: every layer of the dense
    pass zero-pads its own input, so each layer's outputs that lie outside the image are zeroed (a
    mask per border class), and the input's own padding is the value that centres to zero.
    The guides keep a cache of window features per episode (`_core.WindowCache`, the same in C++)
    and call `window_cells` on the new windows and `mix_cells` on the grid."""

    GEOMETRY: dict[str, int | str] = {"kind": "windows", "cell_px": 8, "halo_px": 3, "pad_value": 128,
                "layers": "three 3x3 convolutions, each zero-padding its own input (masked per border class), "
                          "a max per cell, then mix (3x3 across cells)"}

    def __init__(self):
        super().__init__(stride=1)
        self.cell_px = 8  #: pixels a cell (256 / 32); attributes, as TorchScript reads no class constants
        self.halo_px = 3  #: pixels beyond the cell that the three 3x3 layers reach
        g = torch.Generator().manual_seed(0x5EED)
        #: odd multipliers of the window hash, along a window's rows and down its columns (a fixed
        #: buffer: the same hash in training and export)
        self.register_buffer("hash_weights", torch.randint(1, 2**62, (2 * 14,), generator=g) * 2 + 1,
                             persistent=False)

    def windows(self, image: Tensor):
        """uint8 (B, H, W, 3) -> the distinct windows (U, 3, 14, 14) uint8, the border class of each
        (U,), and for every cell (B * G * G,) the index of its window."""
        b, h, w, _ = image.shape
        c, r = self.cell_px, self.halo_px
        size = c + 2 * r
        gh, gw = h // c, w // c
        padded = nn.functional.pad(image.permute(0, 3, 1, 2), (r, r, r, r), value=128.0)  # (x - 128) / 64 = 0
        win = padded.unfold(2, size, c).unfold(3, size, c)  # (B, 3, GH, GW, size, size), a view
        rows = torch.arange(gh).clamp(max=1) + (torch.arange(gh) == gh - 1).long()  # 0 top, 1 inside, 2 bottom
        cols = torch.arange(gw).clamp(max=1) + (torch.arange(gw) == gw - 1).long()
        border = (rows[:, None] * 3 + cols[None, :]).reshape(-1).repeat(b)
        # A separable hash (wrapping modulo 2^64) of each window's pixels: each pixel's colour as one
        # number, a weighted sum along the window's rows at every pixel row, then down the columns;
        # a few megabytes where hashing the windows' bytes one by one moves hundreds.
        px = padded.long()
        px = px[:, 0] + 256 * px[:, 1] + 65536 * px[:, 2]  # (B, H + 2r, W + 2r)
        weights = self.hash_weights
        assert isinstance(weights, Tensor)
        along = (px.unfold(2, size, c) * weights[:size]).sum(-1)  # (B, H + 2r, GW)
        key = (along.unfold(1, size, c) * weights[size:2 * size]).sum(-1)  # (B, GH, GW)
        key = key.reshape(-1) * 16 + border
        _, inverse = torch.unique(key, return_inverse=True)
        first = _first_of_each(inverse)
        win = win.permute(0, 2, 3, 1, 4, 5).reshape(b * gh * gw, 3, size, size)
        if not bool((win == win[first[inverse]]).all()):  # a hash collision: never seen; stay exact
            flat = torch.cat([win.reshape(win.shape[0], -1).long(), border[:, None]], 1)
            _, inverse = torch.unique(flat, dim=0, return_inverse=True)
            first = _first_of_each(inverse)
        return win[first], border[first], inverse

    def _masks(self, border: Tensor, n: int, offset: int) -> Tensor:
        """(U, 1, n, n): 1 where a layer's output at window position q (image pixel q - offset from
        the cell's first) lies inside the image, for each window's border class."""
        q = torch.arange(n) - offset
        top = (q >= 0).float()
        bottom = (q < self.cell_px).float()  # the last cell ends at the image's edge
        inside = torch.ones(n)
        lines = torch.stack([top, inside, bottom])  # by row (or column) class
        return (lines[border // 3][:, :, None] * lines[border % 3][:, None, :]).unsqueeze(1)

    @torch.jit.export
    def window_cells(self, win: Tensor, border: Tensor) -> Tensor:
        """Windows (U, 3, 14, 14) uint8 and their border classes (U,) -> each window's cell (U, 32)."""
        x = (win.float() - 128.0) / 64.0
        x = torch.relu(nn.functional.conv2d(x, self.c1.weight, self.c1.bias))  # 12 x 12: pixels -2 .. 9 of the cell
        x = x * self._masks(border, 12, 2)
        x = torch.relu(nn.functional.conv2d(x, self.c2.weight, self.c2.bias))  # 10 x 10: pixels -1 .. 8
        x = x * self._masks(border, 10, 1)
        x = torch.relu(nn.functional.conv2d(x, self.c3.weight, self.c3.bias))  # 8 x 8: the cell itself
        return nn.functional.max_pool2d(x, self.cell_px).flatten(1)

    @torch.jit.export
    def mix_cells(self, cells: Tensor, index: Tensor) -> Tensor:
        """Window cells (R, 32) and each grid cell's row (B, GH, GW) -> the features (B, C, GH, GW)."""
        grid = cells[index].permute(0, 3, 1, 2)
        return normalised(torch.relu(self.mix(grid)), self.feature_norm)

    def forward(self, image: Tensor) -> Tensor:
        b, h, w, _ = image.shape
        win, border, inverse = self.windows(image)
        return self.mix_cells(self.window_cells(win, border), inverse.view(b, h // self.cell_px, w // self.cell_px))


class LabelledSparseCNN(SparseDetectorCNN):
    """The sparse CNN whose features are its own pretrained label head's answer, in the form of
    the features ceiling's (issue 43: words learn on one-hot attributes in an epoch, on a
    backbone's 32 mixed channels hardly): per cell, 1 - p(nothing), then p(each shape), p(each
    colour), p(each size) from the label head (models.pretrain.LabelHead: a 1x1 convolution and a
    softmax per attribute), laid out as features_ceiling.EXACT_CHANNELS, the rest zero. It starts
    from a backbone file that holds the head (`--cnn sparse-labels --backbone FILE`, a `--cnn
    sparse --pretrain-minutes` run's OUT/backbone.pt). Python only for now: the C++ guide runs no
    label head, so the export refuses it."""

    BACKBONE = "sparse"  #: the CNN whose pretrained backbone files it reads
    EXPORTS = False  #: the C++ guide runs no label head (models.export refuses it)

    def __init__(self):
        super().__init__()
        from ..shapes import COLORS, SHAPES, SIZES

        #: the label head's 1x1 read-outs, shape, colour and size (each with "nothing" last)
        self.labels = nn.ModuleList([nn.Conv2d(C_SCENE, len(v) + 1, 1) for v in (SHAPES, COLORS, SIZES)])
        self.channels = C_SCENE  #: the features' channels (the answer's 18, then zeros)

    def answer(self, x: Tensor) -> Tensor:
        """Features (B, C, G, G) -> the label head's probabilities laid out as EXACT_CHANNELS."""
        parts: list[Tensor] = []
        for k, head in enumerate(self.labels):
            p = torch.softmax(head(x), 1)
            if k == 0:
                parts.append(1.0 - p[:, -1:])  # occupied: anything but "nothing"
            parts.append(p[:, :-1])
        out = torch.cat(parts, 1)
        b, c, g, w = out.shape
        return torch.cat([out, out.new_zeros(b, self.channels - c, g, w)], 1)

    @torch.jit.export
    def mix_cells(self, cells: Tensor, index: Tensor) -> Tensor:
        grid = cells[index].permute(0, 3, 1, 2)
        return normalised(self.answer(torch.relu(self.mix(grid))), self.feature_norm)


def _first_of_each(inverse: Tensor) -> Tensor:
    """For each group of `inverse` (torch.unique's), the index of its first member."""
    n = inverse.shape[0]
    first = torch.full((int(inverse.max()) + 1,), n, dtype=torch.long)
    return first.scatter_reduce(0, inverse, torch.arange(n), reduce="amin")


class OverlapCNN(nn.Module):
    """Windows that hold a whole object: an 8x8 convolution of stride 4 (the windows overlap by
    half, so every object up to 5 px lies wholly inside one), a 1x1 convolution combining the
    templates, a 2x2 max-pool to the grid (the best-placed window of each cell, as an
    object-centred crop would be), and a 3x3 convolution across cells."""

    view_ppm = 20.0
    GEOMETRY = {"kind": "whole"}

    def __init__(self, templates: int = 48):
        super().__init__()
        self.patch = nn.Conv2d(3, templates, 8, stride=4, padding=2)
        self.combine = nn.Conv2d(templates, templates, 1)
        self.mix = nn.Conv2d(templates, C_SCENE, 3, padding=1)
        self.feature_norm = "none"  #: FEATURE_NORMS: set by the network that reads the features

    def forward(self, image: Tensor) -> Tensor:
        x = torch.relu(self.patch(_centred(image)))
        x = torch.relu(self.combine(x))
        x = nn.functional.max_pool2d(x, 2)
        return normalised(torch.relu(self.mix(x)), self.feature_norm)


class FoveaCNN(nn.Module):
    """Fovea (B, 64, 64, 3) uint8 -> (B, C_FOVEA): three strided convolutions (64 -> 16 -> 8 -> 4
    px; the first 4x4 of stride 4 is a 10 cm patch, a finger's length in three) and a linear
    layer over the 4 x 4 grid, which keeps where things lie relative to the fingers."""

    def __init__(self):
        super().__init__()
        self.patch = nn.Conv2d(3, 16, 4, stride=4)
        self.down = nn.Conv2d(16, 32, 3, stride=2, padding=1)
        self.down2 = nn.Conv2d(32, 32, 3, stride=2, padding=1)
        self.out = nn.Linear(32 * 4 * 4, C_FOVEA)

    def forward(self, image: Tensor) -> Tensor:
        x = torch.relu(self.patch(_centred(image)))
        x = torch.relu(self.down(x))
        x = torch.relu(self.down2(x))
        return torch.relu(self.out(x.flatten(1)))


class ColourDetectorCNN(nn.Module):
    """A hand-set colour detector, nothing learned (a diagnostic CNN: `--cnn colours`): the view is
    drawn in flat colours (World.render: no shading, no antialiasing), so a pixel is an object's
    colour exactly when it is that colour. Channel 1 + k is 1 on a cell holding a pixel of the k-th
    colour (shapes.COLORS, within a tolerance far below the distance between any two of the
    palette, the floor, the walls and the outside), channel 0 on a cell holding any of them, the
    rest zero. A colour word can learn on these features in a few epochs; if it does not, what
    fails is the words or their training, not the features (the test that says so:
    tests/python/test_features_ceiling.py)."""

    GEOMETRY = {"kind": "whole"}

    def __init__(self):
        super().__init__()
        from ..shapes import COLOR_RGB, COLORS

        self.register_buffer("palette", torch.tensor([COLOR_RGB[c] for c in COLORS], dtype=torch.float32))
        self.cell_px = 8  #: pixels a cell (256 / 32)
        #: the squared RGB distance at which a pixel stops matching (the nearest two of the palette,
        #: the floor, the walls and the outside: 2,700 apart)
        self.tolerance = 300.0
        self.feature_norm = "none"  #: FEATURE_NORMS: set by the network that reads the features

    def forward(self, image: Tensor) -> Tensor:
        palette = self.palette
        assert isinstance(palette, Tensor)
        d2 = ((image.float()[:, :, :, None, :] - palette) ** 2).sum(-1)  # (B, H, W, colours)
        match = torch.relu(1.0 - d2 * (1.0 / self.tolerance)).permute(0, 3, 1, 2)
        cells = nn.functional.max_pool2d(match, self.cell_px)  # (B, colours, G, G)
        b, k, g, _ = cells.shape
        rest = cells.new_zeros(b, C_SCENE - 1 - k, g, g)
        return normalised(torch.cat([cells.amax(1, keepdim=True), cells, rest], 1), self.feature_norm)


#: The scene CNNs by name (benchmarks/feature_probe.py probes any of them).
CNNS = {"patch": SceneCNN, "overlap": OverlapCNN, "dense": DetectorCNN, "strided": functools.partial(DetectorCNN, 2),
        "sparse": SparseDetectorCNN, "sparse-labels": LabelledSparseCNN, "colours": ColourDetectorCNN}
