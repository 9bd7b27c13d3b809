"""The shared scene CNN: the one network that sees the image (every word reads its features)."""

from __future__ import annotations

import torch
from torch import Tensor, nn

from .view import C_SCENE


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



#: The scene CNNs by name (benchmarks/feature_probe.py probes any of them).
CNNS = {"patch": SceneCNN}
