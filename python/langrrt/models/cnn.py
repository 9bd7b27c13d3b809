"""The shared scene CNN: the one network that sees the image (every word reads its features)."""

from __future__ import annotations

import functools

import torch
from torch import Tensor, nn

from .view import C_FOVEA, C_SCENE


class SceneCNN(nn.Module):
    """Scene view (B, 256, 256, 3) uint8 -> (B, 32, 32, 32): a 4x4 patch embedding of the full-
    resolution image (no pooling first: objects are 4-6 px), then two 3x3 convolutions."""

    def __init__(self):
        super().__init__()
        self.patch = nn.Conv2d(3, 24, 4, stride=4)
        self.down = nn.Conv2d(24, C_SCENE, 3, stride=2, padding=1)
        self.mix = nn.Conv2d(C_SCENE, C_SCENE, 3, padding=1)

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
        return torch.relu(self.mix(x))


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

    def __init__(self, stride: int = 1):
        super().__init__()
        self.c1 = nn.Conv2d(3, 16, 3, padding=1)
        self.c2 = nn.Conv2d(16, 16 * stride, 3, stride=stride, padding=1)
        self.c3 = nn.Conv2d(16 * stride, 32, 3, padding=1)
        self.mix = nn.Conv2d(32, C_SCENE, 3, padding=1)
        self.pool = 8 // stride  #: the max-pool's size, to the 32 x 32 grid

    def forward(self, image: Tensor) -> Tensor:
        x = torch.relu(self.c1(_centred(image)))
        x = torch.relu(self.c2(x))
        x = torch.relu(self.c3(x))
        x = nn.functional.max_pool2d(x, self.pool)
        return torch.relu(self.mix(x))


class OverlapCNN(nn.Module):
    """Windows that hold a whole object: an 8x8 convolution of stride 4 (the windows overlap by
    half, so every object up to 5 px lies wholly inside one), a 1x1 convolution combining the
    templates, a 2x2 max-pool to the grid (the best-placed window of each cell, as an
    object-centred crop would be), and a 3x3 convolution across cells."""

    view_ppm = 20.0

    def __init__(self, templates: int = 48):
        super().__init__()
        self.patch = nn.Conv2d(3, templates, 8, stride=4, padding=2)
        self.combine = nn.Conv2d(templates, templates, 1)
        self.mix = nn.Conv2d(templates, C_SCENE, 3, padding=1)

    def forward(self, image: Tensor) -> Tensor:
        x = torch.relu(self.patch(_centred(image)))
        x = torch.relu(self.combine(x))
        x = nn.functional.max_pool2d(x, 2)
        return torch.relu(self.mix(x))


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


#: The scene CNNs by name (benchmarks/feature_probe.py probes any of them).
CNNS = {"patch": SceneCNN, "overlap": OverlapCNN, "dense": DetectorCNN, "strided": functools.partial(DetectorCNN, 2)}
