"""The map generator: valid, reproducible, and each split obeys its distribution."""

import json
import subprocess
import sys

import numpy as np
import pytest

import langrrt
from langrrt.episodes.maps import SPLITS, generate_map

MARGIN = SPLITS["train"].margin


def room_box(m):
    xmin, ymin, xmax, ymax = m["bounds"]
    return xmin + MARGIN, ymin + MARGIN, xmax - MARGIN, ymax - MARGIN


@pytest.mark.parametrize("split", sorted(SPLITS))
def test_maps_are_valid_and_load_back_identically(split):
    for i in range(20):
        m = generate_map(split, 1, i)
        w = langrrt.World(m)
        assert w.map_json() == m
        assert 2 <= len(m["objects"]) <= 8


def test_same_seed_same_map_other_seed_other_map():
    assert generate_map("test", 3, 5) == generate_map("test", 3, 5)
    assert generate_map("test", 3, 5) != generate_map("test", 4, 5)
    assert generate_map("test", 3, 5) != generate_map("test", 3, 6)


def test_train_maps_are_simpler():
    for i in range(60):
        m = generate_map("train", 2, i)
        assert m["obstacles"] == [] and m["door"] is None
        assert all(o["lid"] is None and o["inside"] is None for o in m["objects"])
        assert len(m["objects"]) <= 5
        x0, y0, x1, y1 = room_box(m)
        for o in m["objects"]:  # every object inside the room
            assert x0 < o["pose"][0] < x1 and y0 < o["pose"][1] < y1


def test_splits_have_their_features():
    n = 40
    maps = {s: [generate_map(s, 5, i) for i in range(n)] for s in SPLITS}
    assert all(1 <= len(m["obstacles"]) <= 4 for m in maps["obstacles"])
    assert all(m["obstacles"] == [] for m in maps["test"])
    assert all(m["door"] is not None and not m["door"]["open"] for m in maps["door"])
    assert all(m["door"] is None for m in maps["test"])
    # Door maps put something outside, beyond the door's wall.
    for m in maps["door"]:
        x0, y0, x1, y1 = room_box(m)
        assert any(o["pose"][0] > x1 for o in m["objects"])
    # Cups with lids holding something: in every cuplid map, in some test maps, in no train map.
    def full_lidded(m):
        return sum(1 for o in m["objects"] if o["inside"] is not None)
    assert all(full_lidded(m) >= 1 for m in maps["cuplid"])
    assert sum(full_lidded(m) for m in maps["cuplid"]) > 2 * sum(full_lidded(m) for m in maps["test"])
    # Test maps have objects outside the room now and then, and more objects than train maps.
    outside = sum(1 for m in maps["test"] for o in m["objects"]
                  if not (room_box(m)[0] < o["pose"][0] < room_box(m)[2] and room_box(m)[1] < o["pose"][1] < room_box(m)[3]))
    assert outside > 0
    assert np.mean([len(m["objects"]) for m in maps["test"]]) > np.mean([len(m["objects"]) for m in maps["train"]])
    gaps = [len(m["walls"]) - 4 for m in maps["test"]]
    assert min(gaps) == 0 and max(gaps) >= 3


def test_unknown_split_is_an_error():
    with pytest.raises(ValueError, match="unknown split 'nope'"):
        generate_map("nope", 0, 0)


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "langrrt", *args], capture_output=True, text=True)


def test_cli_maps_writes_valid_identical_files(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    r = run_cli("maps", "--split", "test", "--count", "20", "--seed", "1", "--out", str(a), "--quiet", "--verify-nodes", "0")
    assert r.returncode == 0, r.stderr
    run_cli("maps", "--split", "test", "--count", "20", "--seed", "1", "--out", str(b), "--quiet", "--verify-nodes", "0")
    files = sorted(p.name for p in a.iterdir())
    assert len(files) == 20
    for name in files:
        data = (a / name).read_bytes()
        assert data == (b / name).read_bytes()
        ep = json.loads(data)
        assert ep["command"] and ep["tree"] and ep["split"] == "test" and ep["seed"] == 1
        assert langrrt.World(ep["map"]).map_json() == ep["map"]
    # Rerunning into the same folder keeps what is there.
    r = run_cli("maps", "--split", "test", "--count", "22", "--seed", "1", "--out", str(a), "--quiet", "--verify-nodes", "0")
    assert "wrote 2 episode(s) (not verified), kept 20 existing" in r.stdout
    assert not any(p.name.startswith(".") for p in a.iterdir())  # no temporary files left
