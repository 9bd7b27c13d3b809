"""Seed corpora for the libFuzzer harnesses: real maps and states from generated episodes."""

import json
import sys
from pathlib import Path

import langrrt
from langrrt.episodes.scenario import generate_episode

out = Path(sys.argv[1])
for name in ("map", "state", "extend"):
    (out / name).mkdir(parents=True, exist_ok=True)
for k, split in enumerate(("test", "obstacles", "cuplid", "door")):
    for i in range(3):
        ep = generate_episode(split, 5, i)
        (out / "map" / f"{split}-{i}.json").write_text(json.dumps(ep["map"]))
room = json.loads((Path(__file__).parent / "room.json").read_text())
world = langrrt.World(room)
s = world.initial_state()
for i, move in enumerate([(0.1, 0.0, 0.0), (0.1, 0.05, 0.3), (0.0, 0.0, 0.0, "close")]):
    s = world.extend(s, move) or s
    (out / "state" / f"room-{i}.json").write_text(json.dumps(world.state_to_json(s)))
(out / "extend" / "zero").write_bytes(bytes(64))
