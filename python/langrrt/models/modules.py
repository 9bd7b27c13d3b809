"""The network's modules (DESIGN §6), each with a fixed TorchScript-compatible signature.

- `SharedCNN`: observation (B, 64, 64, 3) uint8 + proprioception (B, 2) -> feature map F (B, C, 16, 16):
  parallel 1x1, 5x5 and 7x7 convolutions over the half-resolution image (the authors' DeRRT
  layout), then a strided 3x3 convolution down to a 16 x 16 grid, and two fixed coordinate
  channels (x, y across the grid) so that features pooled under an attention map also say where
  the attended region is.
- `WordModule`: one per (lexicon word, arity). Its attention network weighs F by each child's
  attention map, adds the word's hidden state, and predicts this word's attention map over the
  grid: a grayscale map in (0, 1) per cell (the paper's "grayscale map that is multiplied by the
  current observation"), starting from its first child's map; its GRU cell takes F pooled under
  that map and updates the word's hidden state. Leaves see F alone. Words talk to each other only
  through attention maps.
- `ProposalHead`: on the root word's attention map and hidden state (the paper: "the attention
  map of the final word and the output of its RNN are used to predict the direction of movement
  and the success probability"): the move distribution (mean and log spread of forward, lateral,
  turn, normalised by the step bounds), the gripper logits (keep, open, close) and the stop logit.
  The view is egocentric, so a map's position on the grid is the direction to move in.
"""

from __future__ import annotations

import math

from typing import List, Tuple

import torch
from torch import Tensor, nn

C_LEARNED = 32  #: learned channels of F
C_FEATURES = C_LEARNED + 2  #: channels of F: the learned ones and the two coordinate channels
GRID = 16  #: F is GRID x GRID
HIDDEN = 64  #: a word's hidden state
ATTENTION = 16  #: width of the attention network
LOGIT_GAIN = 5.0  #: attention logits' gain: maps with contrast from the start, learning at a useful pace
CENTROID_GAIN = 2.0  #: initial move mean per unit of the attention centroid (half a view away: a full step)


def _coordinates(grid: int) -> Tensor:
    """(2, grid, grid): x (across, robot's right positive) and y (up the image, ahead) in [-1, 1]."""
    r = torch.linspace(-1.0, 1.0, grid)
    return torch.stack([r[None, :].expand(grid, grid), -r[:, None].expand(grid, grid)])


class SharedCNN(nn.Module):
    def __init__(self, channels: int = C_LEARNED, grid: int = GRID):
        super().__init__()
        self.b1 = nn.Conv2d(5, 16, 1)
        self.b5 = nn.Conv2d(5, 16, 5, padding=2)
        self.b7 = nn.Conv2d(5, 16, 7, padding=3)
        self.down = nn.Conv2d(48, channels, 3, stride=2, padding=1)
        self.register_buffer("coords", _coordinates(grid), persistent=False)

    def forward(self, image: Tensor, proprio: Tensor) -> Tensor:
        x = (image.permute(0, 3, 1, 2).float() - 128.0) / 64.0  # (B, 3, 64, 64), centred: the contrast is the signal
        x = nn.functional.avg_pool2d(x, 2)  # (B, 3, 32, 32)
        p = proprio.float()[:, :, None, None].expand(-1, -1, x.shape[2], x.shape[3])
        x = torch.cat([x, p], 1)
        x = torch.relu(torch.cat([self.b1(x), self.b5(x), self.b7(x)], 1))
        f = torch.relu(self.down(x))
        return torch.cat([f, self.coords[None].expand(f.shape[0], -1, -1, -1)], 1)  # (B, C, 16, 16)


class WordModule(nn.Module):
    def __init__(self, arity: int, channels: int = C_FEATURES, hidden: int = HIDDEN, width: int = ATTENTION):
        super().__init__()
        self.arity = arity
        self.logit_gain = LOGIT_GAIN
        self.own = nn.Conv2d(channels, width, 1)  # F itself (every word sees the scene)
        self.children_in = nn.ModuleList([nn.Conv2d(channels, width, 1) for _ in range(arity)])
        self.from_hidden = nn.Linear(hidden, width)
        self.out = nn.Conv2d(width, 1, 1)
        self.cell = nn.GRUCell(channels, hidden)
        for name, p in self.cell.named_parameters():  # orthogonal recurrent weights (DeRRT)
            if "weight_hh" in name:
                for k in range(3):
                    nn.init.orthogonal_(p.data[k * hidden:(k + 1) * hidden])

    def forward(self, features: Tensor, child_maps: List[Tensor], h: Tensor) -> Tuple[Tensor, Tensor]:
        """features (B, C, G, G), child maps [(B, G*G)] x arity, hidden (B, H) ->
        (this word's attention map (B, G*G), values in (0, 1); new hidden (B, H))."""
        b, c, g, _ = features.shape
        z = self.own(features) + self.from_hidden(h)[:, :, None, None]
        for i, conv in enumerate(self.children_in):
            z = z + conv(features * child_maps[i].view(b, 1, g, g))
        logits = self.logit_gain * self.out(torch.relu(z)).view(b, g * g)
        if self.arity > 0:
            # The first child is what this word is about (the noun a modifier narrows, the object a
            # relation locates or a verb acts on): its map passes through, in logits, and the word
            # learns what to add. Composition then works from the start, and the demonstrated
            # moves reach the leaves' maps directly.
            first = child_maps[0].clamp(1e-4, 1.0 - 1e-4)
            logits = logits + torch.log(first) - torch.log1p(-first)
        attention = torch.sigmoid(logits)
        pooled = torch.bmm(features.view(b, c, g * g), attention[:, :, None]).squeeze(2) / float(g * g)  # (B, C)
        return attention, self.cell(pooled, h)


class ProposalHead(nn.Module):
    def __init__(self, hidden: int = HIDDEN, grid: int = GRID):
        super().__init__()
        self.cells = grid * grid
        self.linear = nn.Linear(hidden + self.cells, 10)
        # The mean move starts as the attended point (the normalised map's centroid): ahead in the
        # image is forward, left is the robot's left. Only a starting point, learnt away as needed.
        with torch.no_grad():
            x, y = _coordinates(grid).view(2, self.cells)
            self.linear.weight[0, hidden:] = CENTROID_GAIN * y / self.cells
            self.linear.weight[1, hidden:] = -CENTROID_GAIN * x / self.cells

    def forward(self, h: Tensor, attention: Tensor) -> Tuple[Tensor, Tensor, Tensor, Tensor]:
        """hidden (B, H), attention map (B, G*G) -> (mean (B, 3), log std (B, 3), gripper logits (B, 3),
        stop logit (B,))."""
        where = attention * (float(self.cells) / (attention.sum(1, keepdim=True) + 1e-6))  # mean 1 over the grid
        y = self.linear(torch.cat([h, where], 1))
        return y[:, 0:3], y[:, 3:6].clamp(-5.0, 2.0), y[:, 6:9], y[:, 9]


def move_log_likelihood(mean: Tensor, log_std: Tensor, grip_logits: Tensor, move: Tensor, grip: Tensor) -> Tensor:
    """Log-likelihood of normalised moves (B, 3) and gripper classes (B,) under a proposal."""
    z = (move - mean) / log_std.exp()
    gauss = -0.5 * (z * z).sum(1) - log_std.sum(1) - 1.5 * 1.8378770664093453  # log(2 pi)
    return gauss + torch.log_softmax(grip_logits, 1).gather(1, grip[:, None]).squeeze(1)


def confidence_from_spread(log_std: Tensor) -> Tensor:
    """Confidence in [0, 1]: 1 for a sharp proposal, about 0.37 at the prior spread (std 1)."""
    return torch.exp(-log_std.exp().mean(1))


def confidence_of(std: list) -> float:
    """confidence_from_spread for one proposal's standard deviations, in plain floats."""
    return math.exp(-sum(std) / len(std))
