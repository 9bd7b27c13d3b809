"""Diagnostics cheaper than a success rate (DESIGN §6), for any model on held-out
demonstrations and episodes: what `langrrt diagnose` prints and training records per epoch.

- *direction agreement*: the cosine between the proposal's mean translation (forward, lateral)
  and the demonstrated one, over the steps that translate; overall and per verb; beside it the
  trivial baseline, a constant full step straight ahead on the same steps;
- *object accuracy, share* (models/objects.py): which of the map's objects each word's map picks
  out, per word class, beside chance; at demonstration states and (`at_start`) at held-out
  episodes' start states;
- *closed-loop reach* (`at_start`): the network driving greedily from each episode's start, the
  oracle as its stop, per verb of the first clause; the stop probability where it reaches;
- *grip close precision, recall*: the head's "close" against the states where closing grasps;
- *referent attention*: the share of an attention map's mass on the cells within 0.3 m of the
  clause's patient (beyond its radius), over the frames where the patient is in view, for the
  patient's noun phrase and for the root; beside it the chance level, the share a uniform map
  would give. The patient comes from the episode's `referents`: evaluation reads them, training
  never does;
- *gripper accuracy*: the most likely gripper command against the demonstrated one, on the steps
  that open or close; beside it the mean probability of close where the demonstration closes and
  elsewhere;
- *stop AUC*: how often the stop probability ranks a state that completes its clause above one
  that does not (ties count a half);
- *leaf attention* (scene networks): a noun's map on the objects of its shape, a colour's on the
  objects of its colour (within 0.3 m + 0.15 m of their centres), against chance.

The network runs along each demonstration as the planner runs it: one state at a time, each
word's hidden state carried forward, fresh hidden states when a clause starts.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import torch

from ..language.tree import parse_sexpr
from .frames import recurrent_steps
from .objects import NEAR, ObjectScores, radii_of, score_map, visible, word_referents

if TYPE_CHECKING:
    from .network import SceneNet


def referent_share(attention: np.ndarray, cells_world: np.ndarray, patient_xy, radius: float) -> tuple[float, float]:
    """(share of the map's mass near the patient, the share a uniform map would give)."""
    near = np.hypot(cells_world[:, 0] - patient_xy[0], cells_world[:, 1] - patient_xy[1]) <= NEAR + radius
    total = float(attention.sum())
    share = float(attention[near].sum()) / total if total > 0 else 0.0
    return share, float(near.mean())


def cosine(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cosine of (N, 2) arrays (0 where either is zero)."""
    na, nb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
    ok = (na > 1e-9) & (nb > 1e-9)
    out = np.zeros(len(a))
    out[ok] = (a[ok] * b[ok]).sum(1) / (na[ok] * nb[ok])
    return out


def stop_auc(scores, labels) -> float | None:
    """Probability that a positive outranks a negative (Mann-Whitney, ties a half); None without both."""
    s, y = np.asarray(scores, float), np.asarray(labels, bool)
    pos, neg = s[y], s[~y]
    if len(pos) == 0 or len(neg) == 0:
        return None
    order = np.argsort(np.concatenate([pos, neg]), kind="mergesort")
    ranks = np.empty(len(order))
    allv = np.concatenate([pos, neg])[order]
    # average ranks over ties
    i = 0
    while i < len(allv):
        j = i
        while j + 1 < len(allv) and allv[j + 1] == allv[i]:
            j += 1
        ranks[order[i:j + 1]] = (i + j) / 2.0 + 1.0
        i = j + 1
    return float((ranks[:len(pos)].sum() - len(pos) * (len(pos) + 1) / 2.0) / (len(pos) * len(neg)))


def _rows() -> dict:
    return {"pred": [], "move": [], "verb": [], "grip_pred": [], "grip": [], "stop_score": [], "stop_label": [],
            "att_np": [], "att_root": [], "chance": [], "leaf": {"noun": [], "color": []},
            "close_at_close": [], "close_elsewhere": [], "close_pred": [], "close_grasps": []}


def _record(rows: dict, d, t: int, plan, out, cells: np.ndarray | None) -> None:
    """What one state of demonstration d tells: the proposal against the demonstrated move, the
    gripper, the stop, and (with the view's cells in world coordinates, when the patient is in
    view) the patient's phrase's and the root's attention."""
    c = int(d.clause[t])
    rows["stop_score"].append(float(torch.sigmoid(out.stop_logit[0])))
    rows["stop_label"].append(bool(d.stop[t] > 0.5))
    if t < d.steps:
        rows["pred"].append(out.mean[0, :2].numpy())
        rows["move"].append(d.moves[t, :2].numpy())
        rows["verb"].append(d.verbs[c] if c < len(d.verbs) else "")
        g = int(d.grips[t])
        if g != 0:
            rows["grip_pred"].append(int(out.grip_logits[0].argmax()))
            rows["grip"].append(g)
        p_close = float(torch.softmax(out.grip_logits[0], 0)[2])
        rows["close_at_close" if g == 2 else "close_elsewhere"].append(p_close)
    if cells is not None:
        p = d.patient[t].tolist()
        np_node = plan.children[-1][0] if plan.children[-1] else plan.words - 1
        share, chance = referent_share(out.attention[np_node][0].numpy(), cells, p, p[2])
        root, _ = referent_share(out.attention[-1][0].numpy(), cells, p, p[2])
        rows["att_np"].append(share)
        rows["att_root"].append(root)
        rows["chance"].append(chance)


def _record_leaves(rows: dict, specs: list, poses, cells: np.ndarray, plan, out) -> None:
    """A noun's map on the objects of its shape, a colour's on the objects of its colour."""
    from ..language.lexicon import COLORS, NOUNS

    for j, key in enumerate(plan.keys):
        word = key.split("/")[0]
        kind = "noun" if word in NOUNS else "color" if word in COLORS else None
        if kind is None:
            continue
        field = "shape" if kind == "noun" else "color"
        mine = [i for i, sp in enumerate(specs) if sp[field] == word and sp["inside"] is None]
        if not mine:
            continue
        near = np.zeros(len(cells), bool)
        for i in mine:
            near |= np.hypot(cells[:, 0] - poses[i][0], cells[:, 1] - poses[i][1]) <= NEAR + 0.15
        a = out.attention[j][0].numpy()
        rows["leaf"][kind].append((float(a[near].sum() / a.sum()), float(near.mean())))


@torch.no_grad()
def collect_scene(net: torch.nn.Module, demos, batch: int = 32) -> dict:
    """`collect` for the scene-view networks: demonstrations run recurrently, several at a time
    (the whole map is in view, so every frame counts for referent attention), leaves included."""
    net.eval()
    rows = _rows()
    objects = ObjectScores()
    for k0 in range(0, len(demos), batch):
        ds = demos[k0:k0 + batch]
        specs = [d.world.map_json()["objects"] for d in ds]
        clauses = [parse_sexpr(d.tree).clauses for d in ds]
        refs = [[word_referents(d.world, c, sp) for c in cs] for d, cs, sp in zip(ds, clauses, specs)]
        radii = [radii_of(sp) for sp in specs]
        for frames, plans, outs in recurrent_steps(net, ds):
            for (b, t), plan, o in zip(frames, plans, outs):
                d = ds[b]
                cells = d.cells.numpy()
                state = d.states[t]
                _record_leaves(rows, specs[b], state.object_poses, cells, plan, o)
                _record(rows, d, t, plan, o, None if math.isnan(float(d.patient[t, 0])) else cells)
                c = min(int(d.clause[t]), len(refs[b]) - 1)
                objects.add(refs[b][c], [a[0].numpy() for a in o.attention], cells, np.asarray(state.object_poses),
                            radii[b], visible(specs[b]))
                if state.holding_index is None:  # would closing here grasp? the world's own test
                    closed = d.world.extend(state, (0.0, 0.0, 0.0, "close"))
                    rows["close_grasps"].append(closed is not None and closed.holding_index is not None)
                    rows["close_pred"].append(int(o.grip_logits[0].argmax()) == 2)
    rows["objects"] = objects.summary()
    return rows


def summarise(rows: dict) -> dict:
    pred = np.array(rows["pred"]).reshape(-1, 2)
    move = np.array(rows["move"]).reshape(-1, 2)
    translating = np.linalg.norm(move, axis=1) > 1e-6
    cos = cosine(pred[translating], move[translating])
    verbs = np.array(rows["verb"])[translating]
    per_verb = {v: round(float(cos[verbs == v].mean()), 4) for v in sorted(set(verbs.tolist())) if v}
    mean = lambda xs: round(float(np.mean(xs)), 4) if len(xs) else None  # noqa: E731
    auc = stop_auc(rows["stop_score"], rows["stop_label"])
    out = {
        "direction_agreement": mean(cos),
        # The trivial baseline on the same steps: a full step straight ahead, always.
        "direction_agreement_baseline": mean(cosine(np.tile([1.0, 0.0], (int(translating.sum()), 1)), move[translating])),
        "direction_agreement_per_verb": per_verb,
        "referent_attention": mean(rows["att_np"]),
        "referent_attention_root": mean(rows["att_root"]),
        "referent_attention_chance": mean(rows["chance"]),
        "referent_frames": len(rows["chance"]),
        "gripper_accuracy": mean(np.array(rows["grip_pred"]) == np.array(rows["grip"])) if rows["grip"] else None,
        "gripper_steps": len(rows["grip"]),
        "close_probability_at_closes": mean(rows.get("close_at_close", [])),
        "close_probability_elsewhere": mean(rows.get("close_elsewhere", [])),
        "stop_auc": None if auc is None else round(auc, 4),
        "n": int(translating.sum()),
    }
    out.update(rows.get("objects", {}))
    pred, grasps = np.array(rows.get("close_pred", []), bool), np.array(rows.get("close_grasps", []), bool)
    hits = int((pred & grasps).sum())
    out["grip_close_precision"] = round(hits / int(pred.sum()), 4) if pred.any() else None
    out["grip_close_recall"] = round(hits / int(grasps.sum()), 4) if grasps.any() else None
    out["grip_close_states"] = {"predicted": int(pred.sum()), "grasping": int(grasps.sum()), "of": len(pred)}
    if rows.get("leaf"):
        out["leaf_attention"] = {}
        for kind, vals in rows["leaf"].items():
            if vals:
                share, chance = (float(np.mean(v)) for v in zip(*vals))
                out["leaf_attention"][kind] = {"share": round(share, 4), "chance": round(chance, 4),
                                               "ratio": round(share / chance, 2) if chance > 0 else None,
                                               "frames": len(vals)}
    return out


@torch.no_grad()
def at_start(net: torch.nn.Module, episodes: list[dict], reach_steps: int = 100) -> dict:
    """On held-out episodes: every clause's word maps at the episode's start state (hidden states
    zero) scored against the map's objects, and the closed-loop reach: the network driving
    greedily from the start, the oracle as its stop, at most `reach_steps` moves; `stop_at_reach`,
    the network's stop probability at the states that completed a clause."""
    from .. import _core
    from .basics import Plan
    from .cache import SceneCache
    from .rollout import greedy_rollout
    from .view import GRID, SCENE_PPM, SCENE_SIZE, cell_world

    net.eval()
    objects = ObjectScores()
    reach: dict[str, list[bool]] = {}
    on_target: dict[bool, dict[str, list[bool]]] = {True: {}, False: {}}  # by whether the root's map is on the patient
    traces: dict[str, list[tuple[float, float, float]]] = {}
    stops: list[float] = []
    for ep in episodes:
        world = _core.World(ep["map"])
        specs = ep["map"]["objects"]
        s0 = world.initial_state()
        cells = cell_world(world.scene_centre(SCENE_SIZE, SCENE_PPM), GRID)
        cache = SceneCache(net, world)
        first: tuple | None = None  # (the first clause's referents, its root's map)
        for clause in parse_sexpr(ep["tree"]).clauses:
            out = cache.step([Plan.of(clause)], [s0], None)[0]
            refs, maps = word_referents(world, clause, specs), [a[0].numpy() for a in out.attention]
            objects.add(refs, maps, cells, np.asarray(s0.object_poses), radii_of(specs), visible(specs))
            first = first or (refs[-1].get("clause_root", set()), maps[-1])
        r = greedy_rollout(net, ep, world, max_steps=reach_steps, oracle_stop=True, cache=cache, guarded=True)
        verb = parse_sexpr(ep["tree"]).clauses[0].word
        reach.setdefault(verb, []).append(bool(r["reached"]))
        stops.extend(r["stop_at_reach"])
        assert first is not None  # a tree has at least one clause
        patient, root_map = first
        scored = score_map(root_map, cells, np.asarray(s0.object_poses), radii_of(specs), visible(specs), patient)
        if scored is not None:
            on_target[bool(scored[0])].setdefault(verb, []).append(bool(r["reached"]))
            traces.setdefault(verb, []).append(distance_trace(r["states"], patient))
    every = [v for vs in reach.values() for v in vs]
    mean = lambda xs: round(float(np.mean(xs)), 4) if len(xs) else None  # noqa: E731

    def reach_of(rows: dict) -> dict:
        return {"all": mean([v for vs in rows.values() for v in vs]),
                "per_verb": {v: mean(x) for v, x in sorted(rows.items())},
                "episodes": sum(len(x) for x in rows.values()),
                "episodes_per_verb": {v: len(x) for v, x in sorted(rows.items())}}

    median = lambda xs: round(float(np.median(xs)), 3)  # noqa: E731
    return {"episodes": len(episodes), **objects.summary(),
            "closed_loop_reach": {"all": mean(every), "per_verb": {v: mean(x) for v, x in sorted(reach.items())},
                                  "episodes_per_verb": {v: len(x) for v, x in sorted(reach.items())},
                                  "steps": reach_steps},
            "closed_loop_reach_on_target": {**reach_of(on_target[True]), "elsewhere": reach_of(on_target[False])},
            "distance_trace": {v: {"start": median([t[0] for t in ts]), "closest": median([t[1] for t in ts]),
                                   "end": median([t[2] for t in ts]), "episodes": len(ts)}
                               for v, ts in sorted(traces.items())},
            "stop_at_reach": {"mean": mean(stops), "above_half": mean([p > 0.5 for p in stops]), "n": len(stops)}}


def distance_trace(states: list, patient: set) -> tuple[float, float, float]:
    """(start, closest, end) distance in metres from the robot's pose to the nearest of the patient's
    objects (their centres, where each is at that state) along a rollout's states."""
    d = [min(float(np.hypot(s.robot_pose[0] - s.object_poses[i][0], s.robot_pose[1] - s.object_poses[i][1]))
             for i in patient) for s in states]
    return d[0], min(d), d[-1]


@torch.no_grad()
def root_map_on_patient(net: SceneNet, episode: dict, world, states: list, cache=None) -> list[bool]:
    """Whether the first clause root's map peaks on the patient at each of `states` (a path from
    the start), the hidden state carried along it as the guide carries it. `cache`: a SceneCache of
    `world` to reuse."""
    from .basics import Plan
    from .cache import SceneCache
    from .view import GRID, SCENE_PPM, SCENE_SIZE, cell_world

    clause = parse_sexpr(episode["tree"]).clauses[0]
    specs = episode["map"]["objects"]
    cells = cell_world(world.scene_centre(SCENE_SIZE, SCENE_PPM), GRID)
    patient = word_referents(world, clause, specs)[-1].get("clause_root", set())
    cache, plan = cache or SceneCache(net, world), Plan.of(clause)
    hidden = net.initial_hidden(plan, 1)
    on = []
    for state in states:
        out = cache.step([plan], [state], [hidden[:, 0]])[0]
        hidden = out.hidden
        scored = score_map(out.attention[-1][0].numpy(), cells, np.asarray(state.object_poses), radii_of(specs),
                           visible(specs), patient)
        on.append(bool(scored and scored[0]))
    return on


def diagnose(net: torch.nn.Module, demos: list, episodes: list[dict] | None = None) -> dict:
    """The diagnostics of `net` on `demos` (n: the translating steps the agreement averages), and
    with `episodes`, at their start states and driving from them (`start`)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        out = summarise(collect_scene(net, demos)) if demos else {}
        if episodes:
            out["start"] = at_start(net, episodes)
    finally:
        torch.set_num_threads(threads)
    out["demonstrations"] = len(demos)
    return out


__all__ = ["at_start", "collect_scene", "cosine", "diagnose", "distance_trace", "referent_share", "root_map_on_patient",
           "stop_auc", "summarise"]
