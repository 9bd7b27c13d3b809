"""Why the stop probability ranks a tree's nodes as it does, per verb: over every node of 500-node
trees of the shipped default (the C++ guide, planner seed 1), the rank correlation of the stop
probability with the robot's distance to where the clause's patient stands at the start (push
and carry move it; the other verbs do not), among the completing nodes and among the rest, beside
the within-tree AUC. A stop that judges the state would rise with the
distance on leave (done = far from the patient) and fall with it on approach and touch. Over the
trees that hold a completing node but return another ("missed"): how often the object nearest the
returned node is the patient, and the returned node's distance to the patient beside the completing
nodes' (medians; push and carry move the patient, so theirs are distances to where it started),
and how often the root's map at the returned node peaks on the patient, beside the same at the
returned nodes that complete (the network's own maps, through the Python modules, along the path).

    python benchmarks/stop_ranking.py --split test-2 --seed 7000 --count 60 [--model DIR]

Referents are read for this diagnosis only (as the diagnostics do); nothing here trains.
"""

from __future__ import annotations

import argparse
import json

import numpy as np


def _spearman(a, b) -> float | None:
    if len(a) < 5:
        return None
    ra, rb = np.argsort(np.argsort(a)), np.argsort(np.argsort(b))
    c = np.corrcoef(ra, rb)[0, 1]
    return None if np.isnan(c) else float(c)


def main(argv=None) -> int:
    import torch

    from langrrt import _core, _torch
    from langrrt.episodes.verify import verified_episode
    from langrrt.evaluation.tables import tree_stop_auc
    from langrrt.models.diagnostics import root_map_on_patient
    from langrrt.models.export import fresh_export
    from langrrt.models.loading import load_model
    from langrrt.planning.plan import default_model

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--split", default="test-2")
    p.add_argument("--seed", type=int, default=7000)
    p.add_argument("--count", type=int, default=60)
    p.add_argument("--nodes", type=int, default=500)
    p.add_argument("--model", default=None)
    a = p.parse_args(argv)
    torch.set_num_threads(1)
    model = a.model or default_model("ours")
    export = fresh_export(model)
    if export is None:
        raise SystemExit(f"error: no fresh export of {model} (run: langrrt export --model {model})")
    lexicon = _torch.Lexicon(str(export))
    net = load_model(model).eval()
    per_verb: dict[str, dict[str, list]] = {}
    for i in range(a.count):
        ep, _ = verified_episode(a.split, a.seed, i)
        world = _core.World(ep["map"])
        verb = ep["tree"].split()[0].strip("()")
        patient = world.index_of(ep["referents"]["clauses"][0]["patient"])
        r = _core.plan(world, ep["tree"], _torch.TorchGuide(lexicon, world, ep["tree"]), a.nodes, 1,
                       selection_draws=1, record_nodes=True)
        px, py = world.initial_state().object_poses[patient][:2]
        poses = np.array(r["node_poses"])
        dist = np.hypot(poses[:, 0] - px, poses[:, 1] - py)
        stop = np.array([n[1] for n in r["node_outputs"]])
        done = np.array([bool(n[8]) for n in r["node_outputs"]])
        v = per_verb.setdefault(verb, {"auc": [], "rho_done": [], "rho_rest": [], "returned_done": [],
                                       "missed_nearest_is_patient": [], "missed_dist": [], "done_dist": [],
                                       "missed_map_on_patient": [], "returned_done_map_on_patient": []})
        auc = tree_stop_auc(stop.tolist(), done.tolist())
        if auc is not None:
            v["auc"].append(auc)
            v["returned_done"].append(bool(r["success"]))
        if done.any() and not r["success"]:
            # The tree held a completing node and returned another: where the returned node stands
            # (its robot's distance to the patient at the start, and whether the patient is the
            # object nearest it), beside the completing nodes' median distance.
            at = np.array(r["path"][-1][:2])
            centres = np.asarray(world.initial_state().object_poses)[:, :2]
            near = np.hypot(*(centres - at).T)
            v["missed_nearest_is_patient"].append(bool(int(np.argmin(near)) == patient))
            v["missed_dist"].append(float(near[patient]))
            v["done_dist"].append(float(np.median(dist[done])))
            v["missed_map_on_patient"].append(root_map_on_patient(net, ep, world, r["states"])[-1])
        elif r["success"] and len(r["states"]) > 1:  # beside it: the returned nodes that complete
            v["returned_done_map_on_patient"].append(root_map_on_patient(net, ep, world, r["states"])[-1])
        for key, mask in (("rho_done", done), ("rho_rest", ~done)):
            rho = _spearman(stop[mask], dist[mask])
            if rho is not None:
                v[key].append(rho)
    def summary(k, x):
        if not x:
            return None
        return round(float(np.median(x) if k.endswith("dist") else np.mean(x)), 3)  # distances: medians (m)

    out = {verb: {k: summary(k, x) for k, x in v.items()} | {"trees": len(v["auc"]), "missed": len(v["missed_dist"])}
           for verb, v in sorted(per_verb.items())}
    print(json.dumps({"model": model, "split": a.split, "seed": a.seed, "count": a.count, "per_verb": out}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
