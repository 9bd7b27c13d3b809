"""Does the root's map stay on the patient as the network drives?

    python benchmarks/map_tracking.py MODEL EPISODES

Each approach and touch episode of EPISODES (langrrt maps) whose clause root's map peaks on the
patient at the start is driven greedily (guarded moves, the oracle as its stop, as langrrt
diagnose's closed-loop reach); the root's map is scored at every state of the rollout with the
carried hidden state. Prints each miss (moves, the oracle's reason, the share of its states with
the map on the patient) and, for the episodes that reach and those that miss, the mean share.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import torch

from langrrt import _core
from langrrt.language.tree import parse_sexpr
from langrrt.models.cache import SceneCache
from langrrt.models.diagnostics import root_map_on_patient
from langrrt.models.loading import load_model
from langrrt.models.rollout import greedy_rollout

VERBS = ("approach", "touch")  #: the verbs whose patient the robot must end at


@torch.no_grad()
def map_on_patient(net, episode: dict) -> tuple[bool, list[bool], dict] | None:
    """(reached, whether the root's map peaks on the patient at each rollout state, the rollout),
    or None for an episode of another verb."""
    clause = parse_sexpr(episode["tree"]).clauses[0]
    if clause.word not in VERBS:
        return None
    world = _core.World(episode["map"])
    cache = SceneCache(net, world)
    rollout = greedy_rollout(net, episode, world, oracle_stop=True, cache=cache, guarded=True)
    return bool(rollout["reached"]), root_map_on_patient(net, episode, world, rollout["states"], cache), rollout


def main(model: str, folder: str) -> None:
    torch.set_num_threads(1)
    net = load_model(model).eval()
    shares: dict[bool, list[float]] = {True: [], False: []}
    for path in sorted(Path(folder).glob("*.json")):
        result = map_on_patient(net, json.loads(path.read_text()))
        if result is None or not result[1][0]:  # another verb, or the map is off the patient at the start
            continue
        reached, on, rollout = result
        shares[reached].append(float(np.mean(on)))
        if not reached:
            print(f"miss {path.name}: {len(rollout['moves'])} moves; {rollout['reason']}; map on the patient at "
                  f"{np.mean(on):.2f} of its states")
    for reached, label in ((True, "reached"), (False, "missed")):
        v = shares[reached]
        print(f"{label}: {len(v)} episodes, the root's map on the patient at {np.mean(v) if v else float('nan'):.2f} "
              "of their states (mean)")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        raise SystemExit("usage: python benchmarks/map_tracking.py MODEL EPISODES")
    main(sys.argv[1], sys.argv[2])
