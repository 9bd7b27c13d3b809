"""The proposal head: the root word's map and hidden state -> the move distribution, gripper and stop."""

from __future__ import annotations

import math
from typing import Optional

import torch
from torch import Tensor, nn

from .view import COORD_SCALE, HIDDEN, STEP


class CentroidHead(nn.Module):
    """Root map + hidden -> the proposal; the move's mean is gain(h) x the unit direction to the
    map's centroid in the robot frame, plus a residual. It also reads the centroid's distance and
    bearing and the proprioception (what the stop probability needs most: is the robot there, does
    it hold something). With a fovea (`fovea` features > 0) it reads the fovea's features too: what
    lies between the fingers, which the grip and the stop need."""

    def __init__(self, fovea: int = 0):
        super().__init__()
        self.step, self.coord_scale = float(STEP), COORD_SCALE  # attributes: TorchScript reads no globals
        self.fovea = fovea  #: how many fovea features it reads (0: none)
        self.linear = nn.Linear(HIDDEN + 6 + fovea, 11)
        with torch.no_grad():
            self.linear.weight[10].zero_()
            self.linear.bias[10] = 1.0  # the gain: a full step towards the attended place at first
            self.linear.weight[0:2].zero_()
            self.linear.bias[0:2] = 0.0

    def forward(self, h: Tensor, centroid: Tensor, proprio: Tensor, fovea: Optional[Tensor] = None):  # noqa: UP045 (TorchScript)
        """h (B, H), the root map's centroid in the robot frame (B, 2) metres, proprio (B, 2), the
        fovea's features (B, fovea) where the head reads them."""
        fwd, left = centroid[:, 0], centroid[:, 1]
        dist = torch.sqrt(fwd * fwd + left * left + self.step * self.step)
        ux, uy = fwd / dist, left / dist
        angle = torch.atan2(left, fwd)
        parts = [h, ux.unsqueeze(1), uy.unsqueeze(1), dist.unsqueeze(1) / self.coord_scale,
                 angle.unsqueeze(1) / math.pi, proprio]
        if self.fovea > 0:
            if fovea is None:
                raise ValueError("head: this head reads the fovea's features; none were given")
            parts.append(fovea)
        y = self.linear(torch.cat(parts, 1))
        gain = y[:, 10]
        mean = torch.stack([gain * ux + y[:, 0], gain * uy + y[:, 1], y[:, 2]], 1)
        return mean, y[:, 3:6].clamp(-5.0, 2.0), y[:, 6:9], y[:, 9]

