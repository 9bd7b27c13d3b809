"""The proposal head's readouts of the root's map (models.head): the centroid, and the peak (the
map's soft-argmax at a learned temperature) that the move's mean drives at."""

import pytest
import torch

from langrrt.models.head import HEADS, PEAK_TEMPERATURE, CentroidHead
from langrrt.models.view import CELL_OFFSETS, GRID, HIDDEN


def _diffuse_map_with_a_peak(cell: int, share: float) -> torch.Tensor:
    """A log-map: `share` of the mass on one cell, the rest spread evenly over every cell."""
    p = torch.full((1, GRID * GRID), (1.0 - share) / (GRID * GRID))
    p[0, cell] += share
    return p.log()


def _driving(head: CentroidHead) -> CentroidHead:
    with torch.no_grad():  # a move made of the gains alone: a full step towards what the head reads
        head.linear.weight.zero_()
        head.linear.bias.zero_()
        head.linear.bias[11 if head.reads_peak else 10] = 1.0
    return head


def test_the_peak_is_where_a_diffuse_map_is_surest_and_the_centroid_is_not():
    cell = 3 * GRID + 28  # far from the view's centre
    lm = _diffuse_map_with_a_peak(cell, 0.3)  # about 300x uniform at its peak, yet most mass elsewhere
    head = CentroidHead(readout="peak")
    assert head.log_temperature.exp().item() == pytest.approx(PEAK_TEMPERATURE)
    peak = head.peak(lm, CELL_OFFSETS)[0]
    centroid = (lm.exp() @ CELL_OFFSETS)[0]
    target = CELL_OFFSETS[cell]
    assert torch.dist(peak, target) < 0.01 * target.norm()
    assert torch.dist(centroid, target) > 0.6 * target.norm()


def test_a_peak_head_drives_at_the_peak_and_a_centroid_head_at_the_centroid():
    h, proprio = torch.zeros(1, HIDDEN), torch.zeros(1, 2)
    centroid, peak = torch.tensor([[0.1, 0.0]]), torch.tensor([[0.0, 2.0]])  # the peak on the robot's left
    mean = _driving(CentroidHead(readout="peak"))(h, centroid, proprio, None, peak)[0][0]
    assert mean[1] > 0.99 and abs(mean[0]) < 0.01 and mean[2] == 0.0
    mean = _driving(CentroidHead())(h, centroid, proprio)[0][0]
    assert mean[0] > 0.5 and abs(mean[1]) < 1e-6


def test_a_peak_head_asks_for_its_peak_and_its_temperature_learns():
    head = CentroidHead(readout="peak")
    with pytest.raises(ValueError, match="peak"):
        head(torch.zeros(1, HIDDEN), torch.zeros(1, 2), torch.zeros(1, 2))
    lm = _diffuse_map_with_a_peak(5, 0.05)
    head.peak(lm, CELL_OFFSETS).sum().backward()
    assert head.log_temperature.grad is not None and head.log_temperature.grad.abs() > 0


def test_a_centroid_heads_file_holds_what_it_always_did():
    # (the shipped models' heads: no temperature in their state dict, eleven outputs)
    head = CentroidHead()
    assert set(head.state_dict()) == {"linear.weight", "linear.bias"} and head.linear.out_features == 11
    assert set(CentroidHead(readout="peak").state_dict()) == {"linear.weight", "linear.bias", "log_temperature"}
    with pytest.raises(ValueError, match="head: expected one of"):
        CentroidHead(readout="argmax")
    assert HEADS == ("centroid", "peak")
