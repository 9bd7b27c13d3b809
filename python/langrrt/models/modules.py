"""The network's modules (DESIGN §6), each with a fixed TorchScript-compatible signature.

- `SharedCNN`: observation (B, 3, 64, 64) uint8 + proprioception (B, 2) -> feature map F (B, C, 16, 16):
  parallel 1x1, 5x5 and 7x7 convolutions over the half-resolution image (the authors' DeRRT
  layout), then a strided 3x3 convolution down to a 16 x 16 grid.
- `WordModule`: one per (lexicon word, arity). Its attention network weighs F by each child's
  attention map, adds the word's hidden state, and predicts this word's attention map over the
  grid; its GRU cell takes F pooled under that map and updates the word's hidden state. Leaves
  see F alone. Words talk to each other only through attention maps.
- `ProposalHead`: on the root word's hidden state: the move distribution (mean and log spread of
  forward, lateral, turn, normalised by the step bounds), the gripper logits (keep, open, close)
  and the stop logit.
"""

from __future__ import annotations

from typing import List, Tuple

import torch
from torch import Tensor, nn

C_FEATURES = 32  #: channels of F
GRID = 16  #: F is GRID x GRID
HIDDEN = 64  #: a word's hidden state
ATTENTION = 16  #: width of the attention network


class SharedCNN(nn.Module):
    def __init__(self, channels: int = C_FEATURES):
        super().__init__()
        self.b1 = nn.Conv2d(5, 16, 1)
        self.b5 = nn.Conv2d(5, 16, 5, padding=2)
        self.b7 = nn.Conv2d(5, 16, 7, padding=3)
        self.down = nn.Conv2d(48, channels, 3, stride=2, padding=1)

    def forward(self, image: Tensor, proprio: Tensor) -> Tensor:
        x = image.permute(0, 3, 1, 2).float() / 255.0  # (B, 3, 64, 64)
        x = nn.functional.avg_pool2d(x, 2)  # (B, 3, 32, 32)
        p = proprio.float()[:, :, None, None].expand(-1, -1, x.shape[2], x.shape[3])
        x = torch.cat([x, p], 1)
        x = torch.relu(torch.cat([self.b1(x), self.b5(x), self.b7(x)], 1))
        return torch.relu(self.down(x))  # (B, C, 16, 16)


class WordModule(nn.Module):
    def __init__(self, arity: int, channels: int = C_FEATURES, hidden: int = HIDDEN, width: int = ATTENTION):
        super().__init__()
        self.arity = arity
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
        (this word's attention map (B, G*G), new hidden (B, H))."""
        b, c, g, _ = features.shape
        z = self.own(features) + self.from_hidden(h)[:, :, None, None]
        for i, conv in enumerate(self.children_in):
            z = z + conv(features * child_maps[i].view(b, 1, g, g))
        logits = self.out(torch.relu(z)).view(b, g * g)
        attention = torch.softmax(logits, dim=1)
        pooled = torch.bmm(features.view(b, c, g * g), attention[:, :, None]).squeeze(2)  # (B, C)
        return attention, self.cell(pooled, h)


class ProposalHead(nn.Module):
    def __init__(self, hidden: int = HIDDEN):
        super().__init__()
        self.linear = nn.Linear(hidden, 10)

    def forward(self, h: Tensor) -> Tuple[Tensor, Tensor, Tensor, Tensor]:
        """-> (mean (B, 3), log std (B, 3), gripper logits (B, 3), stop logit (B,))"""
        y = self.linear(h)
        return y[:, 0:3], y[:, 3:6].clamp(-5.0, 2.0), y[:, 6:9], y[:, 9]


def move_log_likelihood(mean: Tensor, log_std: Tensor, grip_logits: Tensor, move: Tensor, grip: Tensor) -> Tensor:
    """Log-likelihood of normalised moves (B, 3) and gripper classes (B,) under a proposal."""
    z = (move - mean) / log_std.exp()
    gauss = -0.5 * (z * z).sum(1) - log_std.sum(1) - 1.5 * 1.8378770664093453  # log(2 pi)
    return gauss + torch.log_softmax(grip_logits, 1).gather(1, grip[:, None]).squeeze(1)


def confidence_from_spread(log_std: Tensor) -> Tensor:
    """Confidence in [0, 1]: 1 for a sharp proposal, about 0.37 at the prior spread (std 1)."""
    return torch.exp(-log_std.exp().mean(1))
