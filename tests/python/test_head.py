"""The proposal head's readouts of the root's map (models.head): the centroid, and the peak (the
map's soft-argmax at a learned temperature) that the move's mean drives at."""

import warnings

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


def test_a_gated_stop_starts_as_the_linear_one_and_can_slope_each_way_by_the_hidden_state():
    from langrrt.models.head import STOP_RANK

    torch.manual_seed(0)
    linear, gated = CentroidHead(readout="peak"), CentroidHead(readout="peak", stop="gated")
    gated.linear.load_state_dict(linear.linear.state_dict())
    gated.log_temperature.data.copy_(linear.log_temperature.data)
    h = torch.randn(2, HIDDEN)
    near, far = torch.tensor([[0.3, 0.0]]), torch.tensor([[4.0, 0.0]])
    prop = torch.zeros(1, 2)

    def stop(head, hi, at):
        return head(h[hi:hi + 1], at, prop, None, at)[3].item()

    assert stop(gated, 0, near) == stop(linear, 0, near)  # the gates start at zero
    # One read-out of the distance, its sign set by the hidden state: h0 ("approach") stops
    # nearer, h1 ("leave") farther, which one shared slope cannot give both.
    with torch.no_grad():
        gated.linear.weight.zero_()
        gated.stop_read.weight.zero_()
        gated.stop_read.weight[0, 2] = 1.0  # the distance to the map's centroid
        gated.stop_gate.weight.zero_()
        gated.stop_gate.weight[0] = (h[1] - h[0]) / (h[1] - h[0]).norm() ** 2  # gate 0 at h0 -> -1/2 .. +1/2 at h1
        gated.stop_gate.bias[0] = -(gated.stop_gate.weight[0] @ (h[0] + h[1]) / 2)
    assert STOP_RANK >= 1
    assert stop(gated, 0, near) > stop(gated, 0, far) and stop(gated, 1, near) < stop(gated, 1, far)
    with warnings.catch_warnings():  # (torch 2.13 deprecates TorchScript; the export still writes it)
        warnings.simplefilter("ignore", DeprecationWarning)
        scripted = torch.jit.script(gated)
    assert scripted(h[:1], far, prop, None, far)[3].item() == pytest.approx(stop(gated, 0, far))
