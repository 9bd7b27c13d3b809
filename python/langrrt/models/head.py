"""The proposal head: the root word's map and hidden state -> the move distribution, gripper and stop.

Two readouts of the root's map (HEADS): "centroid", the map's mean position (a diffuse map's
centroid lies near the middle of the room, whatever its peak says), and "peak", which adds the
map's soft-argmax at a learned temperature (`peak`): the place the map is surest of, with its
distance and bearing, and a second gain that drives the move's mean straight at it.
"""

from __future__ import annotations

import math
from typing import List, Optional

import torch
from torch import Tensor, nn

from .view import COORD_SCALE, HIDDEN, STEP

#: The heads' readouts of the root's map (a model's file records which one it has).
HEADS = ("centroid", "peak")
#: The peak readout's temperature at first: softmax(T x log-map) is the map raised to the power T.
PEAK_TEMPERATURE = 4.0
#: How the heads read the stop (a model's file records which): "linear", one row of the linear
#: layer, a slope on each input shared by every verb; "gated", that row plus a read-out whose
#: weights the root's hidden state gates (issue 45: leave is done far from its map, approach near
#: it, and one shared slope on the distance cannot say both): sum_r (U h)_r (V x)_r over the
#: inputs other than h, U starting at zero (so the head starts as the linear one).
STOPS = ("linear", "gated")
#: The gated stop's rank (R above).
STOP_RANK = 8
#: The linear layer's output row that is the stop logit (forward's y[:, 9], written there as a
#: literal: TorchScript reads no globals).
STOP_ROW = 9


class CentroidHead(nn.Module):
    """Root map + hidden -> the proposal; the move's mean is gain(h) x the unit direction to the
    map's centroid in the robot frame, plus a residual. It also reads the centroid's distance and
    bearing and the proprioception (what the stop probability needs most: is the robot there, does
    it hold something). With a fovea (`fovea` features > 0) it reads the fovea's features too: what
    lies between the fingers, which the grip and the stop need."""

    __constants__ = ["gated"]  # (a constant to TorchScript: the gated branch is compiled only where it exists)

    def __init__(self, fovea: int = 0, readout: str = "centroid", stop: str = "linear"):
        super().__init__()
        if readout not in HEADS:
            raise ValueError(f"head: expected one of {', '.join(HEADS)}, not {readout!r}")
        if stop not in STOPS:
            raise ValueError(f"stop: expected one of {', '.join(STOPS)}, not {stop!r}")
        self.step, self.coord_scale = float(STEP), COORD_SCALE  # attributes: TorchScript reads no globals
        self.fovea = fovea  #: how many fovea features it reads (0: none)
        self.reads_peak = readout == "peak"  #: whether it reads the root map's peak (the C++ guide asks this)
        self.linear = nn.Linear(HIDDEN + 6 + fovea + (4 if self.reads_peak else 0), 12 if self.reads_peak else 11)
        self.gated = stop == "gated"  #: whether the stop has the gated read-out (STOPS)
        if self.gated:
            self.stop_gate = nn.Linear(HIDDEN, STOP_RANK)  #: U: the hidden state's gates (zero at first)
            self.stop_read = nn.Linear(6 + fovea + (4 if self.reads_peak else 0), STOP_RANK, bias=False)  #: V
            with torch.no_grad():
                self.stop_gate.weight.zero_()
                self.stop_gate.bias.zero_()
        if self.reads_peak:  # the peak's temperature, learned (log scale)
            self.log_temperature = nn.Parameter(torch.tensor(math.log(PEAK_TEMPERATURE)))
        else:  # (a constant outside the state dict, so a centroid head's file holds what it always did)
            self.register_buffer("log_temperature", torch.tensor(0.0), persistent=False)
        with torch.no_grad():
            self.linear.weight[10:].zero_()
            # The gains: a full step towards the attended place at first (the peak, where it is read).
            self.linear.bias[10] = 0.0 if self.reads_peak else 1.0
            if self.reads_peak:
                self.linear.bias[11] = 1.0
            self.linear.weight[0:2].zero_()
            self.linear.bias[0:2] = 0.0

    @torch.jit.export
    def peak(self, logmap: Tensor, offsets: Tensor) -> Tensor:
        """The map's soft-argmax at the learned temperature: log-maps (B, G*G), each cell's place
        (G*G, 2) -> the weighted place (B, 2). The caller turns it into the robot's frame."""
        return torch.softmax(logmap * self.log_temperature.exp(), 1) @ offsets

    def _bearing(self, point: Tensor) -> List[Tensor]:
        """A place in the robot frame (B, 2) -> its unit direction (softened within a step), its
        distance and its bearing, each (B, 1)."""
        fwd, left = point[:, 0], point[:, 1]
        dist = torch.sqrt(fwd * fwd + left * left + self.step * self.step)
        angle = torch.atan2(left, fwd)
        return [(fwd / dist).unsqueeze(1), (left / dist).unsqueeze(1), dist.unsqueeze(1) / self.coord_scale,
                angle.unsqueeze(1) / math.pi]

    def forward(self, h: Tensor, centroid: Tensor, proprio: Tensor, fovea: Optional[Tensor] = None,  # noqa: UP045 (TorchScript)
                peak: Optional[Tensor] = None):  # noqa: UP045
        """h (B, H), the root map's centroid in the robot frame (B, 2) metres, proprio (B, 2), the
        fovea's features (B, fovea) where the head reads them, the map's peak (`peak`, in the
        robot frame) where it reads that."""
        at = self._bearing(centroid)
        parts = [h] + at + [proprio]
        if self.fovea > 0:
            if fovea is None:
                raise ValueError("head: this head reads the fovea's features; none were given")
            parts.append(fovea)
        to_peak: List[Tensor] = []
        if self.reads_peak:
            if peak is None:
                raise ValueError("head: this head reads the map's peak; none was given")
            to_peak = self._bearing(peak)
            parts.extend(to_peak)
        x = torch.cat(parts, 1)
        y = self.linear(x)
        stop = y[:, 9]
        if self.gated:
            stop = stop + (self.stop_gate(h) * self.stop_read(x[:, h.shape[1]:])).sum(1)
        gain = y[:, 10:11]
        move = gain * torch.cat(at[:2], 1) + y[:, 0:2]
        if self.reads_peak:
            move = move + y[:, 11:12] * torch.cat(to_peak[:2], 1)
        mean = torch.cat([move, y[:, 2:3]], 1)
        return mean, y[:, 3:6].clamp(-5.0, 2.0), y[:, 6:9], stop

