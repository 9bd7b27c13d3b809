"""The scene view's geometry (issue: grounding): what every scene network shares.

The view. Every tree node sees every object: the C++ scene view (`World.observe_scene`: the whole
map north up at 20 px/m, 256 x 256, without the robot) goes through a light CNN once per
*arrangement* of objects, lids and door (`State.scene_key`, C++), so nodes that move nothing reuse their
parent's features. F is (32, 32, 32), a cell 0.4 m. The robot reaches every word through its
GRU's input: where the word's map lies in the robot's frame (forward, left, in units of 5 m; the
map's centroid, what pooling the frame's coordinate planes under the map gives) and the
proprioception (opening, holding).
"""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor

from .. import _core

SCENE_SIZE = 256  #: scene view pixels a side
SCENE_PPM = 20.0  #: its scale, px per metre (12.8 m a side)
GRID = 32  #: F is GRID x GRID (0.4 m a cell)
C_SCENE = 32  #: learned channels of the scene features
C_ROBOT = 4  #: what a word's GRU reads of the robot: its map's centroid in the robot frame (2), opening, holding
C_F = C_SCENE + C_ROBOT
HIDDEN = 64
ATTENTION = 16
COORD_SCALE = 5.0  #: metres per unit of the robot-frame planes
#: The fovea (issue: learning, grasping): the egocentric view around the fingers (`World.observe`:
#: centred on the point between the finger roots, fingers up, the robot drawn) at 40 px/m, fine
#: enough to see whether an object lies between the fingers, which the 0.4 m cells are not.
FOVEA_SIZE = 64  #: fovea pixels a side
FOVEA_EXTENT = 1.6  #: metres across (40 px/m)
C_FOVEA = 16  #: the fovea CNN's features, read by the proposal head
_C = _core.constants()
STEP = _C["max_step"]
_MAX_OPENING = _C["max_opening"]


def cell_world(centre: tuple[float, float], grid: int = GRID, size: int = SCENE_SIZE, ppm: float = SCENE_PPM) -> np.ndarray:
    """(grid * grid, 2) world (x, y) of each cell's centre, row-major, row 0 at the top (north)."""
    half = size / 2 / ppm
    c = (np.arange(grid) + 0.5) / grid * 2.0 - 1.0
    xs, ys = np.meshgrid(c * half, -c * half)
    return np.stack([centre[0] + xs.ravel(), centre[1] + ys.ravel()], 1).astype(np.float32)


#: (G*G, 2) each cell's offset from the view's centre (m): a map's cells are its centre plus these.
CELL_OFFSETS = torch.from_numpy(cell_world((0.0, 0.0)))


def robot_frame(points: Tensor, pose: Tensor) -> Tensor:
    """World points (N, 2), robot poses (N, 3) -> the points in the robot's frame (N, 2): (forward, left) in metres."""
    dx, dy = points[:, 0] - pose[:, 0], points[:, 1] - pose[:, 1]
    c, s = torch.cos(pose[:, 2]), torch.sin(pose[:, 2])
    return torch.stack([c * dx + s * dy, -s * dx + c * dy], 1)


def fovea_images(world, states) -> Tensor:
    """(N, FOVEA_SIZE, FOVEA_SIZE, 3) uint8: the fovea of each state of one map, rendered in C++."""
    return torch.from_numpy(world.observe_batch(list(states), FOVEA_SIZE, FOVEA_EXTENT))


def proprio_of(state) -> list[float]:
    """The proprioception a word's GRU reads: the opening (0..1) and whether the robot holds something."""
    return [state.opening / _MAX_OPENING, 0.0 if state.holding_index is None else 1.0]
