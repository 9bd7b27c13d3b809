import copy

import pytest

import langrrt

ROOM = {
    "bounds": [0, 0, 4, 4],
    "walls": [{"a": [0.05, 0.05], "b": [3.95, 0.05], "thickness": 0.1},
              {"a": [3.95, 0.05], "b": [3.95, 3.95], "thickness": 0.1},
              {"a": [3.95, 3.95], "b": [0.05, 3.95], "thickness": 0.1},
              {"a": [0.05, 3.95], "b": [0.05, 0.05], "thickness": 0.1}],
    "door": None,
    "obstacles": [],
    "objects": [],
    "robot": {"pose": [1.0, 2.0, 0.0], "opening": 0.34, "holding": None},
}


def obj(id, shape, x, y, size="small", color="red", theta=0.0, inside=None, lid=None):
    return {"id": id, "shape": shape, "color": color, "size": size, "pose": [x, y, theta],
            "inside": inside, "lid": lid}


def room(*objects, **fields):
    """The 4 x 4 m test room with the robot at (1, 2) facing +x and the given objects."""
    m = copy.deepcopy(ROOM)
    m["objects"] = list(objects)
    m.update(fields)
    return m


def replay(world, moves):
    """The states a sequence of moves gives from the world's start, each move asserted valid."""
    states = [world.initial_state()]
    for m in moves:
        states.append(world.extend(states[-1], tuple(m)))
        assert states[-1] is not None, f"move {len(states) - 1} is invalid"
    return states


@pytest.fixture
def make_world():
    def make(*objects, **fields):
        return langrrt.World(room(*objects, **fields))
    return make


def demo_folder(folder, count, seed):
    """`count` train-split demonstrations of `seed` written into `folder` (langrrt demos' files)."""
    from langrrt.episodes.files import write_demos

    write_demos("train", count, seed, folder, progress=False, workers=1)
    return folder
