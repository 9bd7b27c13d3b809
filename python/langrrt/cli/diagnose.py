"""langrrt diagnose: a model's diagnostics on demonstrations and episode starts."""

from __future__ import annotations

import json
from pathlib import Path

from .common import episode_files, model_folder, positive, UsageError


def add_parser(sub) -> None:
    dg = sub.add_parser("diagnose", help="a model's direction agreement, object accuracy, closed-loop reach, gripper, stop AUC")
    dg.add_argument("--model", required=True, help="a folder written by langrrt train (model.pt)")
    dg.add_argument("--data", help="held-out demonstrations (langrrt demos, another seed)")
    dg.add_argument("--limit", type=positive, help="only the first N demonstrations")
    dg.add_argument("--episodes", help="held-out episodes (langrrt maps): maps at their start states, closed-loop reach")
    dg.add_argument("--episode-limit", type=positive, help="only the first N episodes")
    dg.add_argument("--json", action="store_true", help="print every figure as one JSON line")
    dg.set_defaults(func=run)


def run(args) -> int:
    from ..models.data import load_scene_demos
    from ..models.diagnostics import diagnose
    from ..planning.plan import load_cached

    if not args.data and not args.episodes:
        raise UsageError("diagnose: give --data (demonstrations), --episodes (episode files), or both")
    model_folder(args.model)
    if args.data and not Path(args.data).is_dir():
        raise UsageError(f"--data: {args.data} is not a folder of demonstrations")
    net = load_cached(args.model)
    episodes = None
    try:
        demos = load_scene_demos(args.data, args.limit) if args.data else []
        if args.episodes:
            episodes = episode_files(args.episodes, "--episodes", args.episode_limit)
    except FileNotFoundError as e:
        raise UsageError(str(e)) from None
    r = diagnose(net, demos, episodes)
    r["model"], r["data"], r["episodes"] = args.model, args.data, args.episodes
    if args.json:
        print(json.dumps(r))
        return 0
    fmt = lambda v: "n/a" if v is None else f"{v:.3f}"  # noqa: E731
    if demos:
        _print_demo_diagnostics(r, fmt)
    if "start" in r:
        st = r["start"]
        print(f"at the start of {st['episodes']} episodes:")
        _print_objects(st, fmt)
        cl = st["closed_loop_reach"]
        print(f"closed-loop reach (greedy, the oracle as stop, {cl['steps']} moves): {fmt(cl['all'])}  (" +
              ", ".join(f"{v} {fmt(a)}" for v, a in cl["per_verb"].items()) + ")")
        on = st["closed_loop_reach_on_target"]
        print(f"  where the root's map is on the patient at the start: {fmt(on['all'])} of {on['episodes']}; "
              f"elsewhere: {fmt(on['elsewhere']['all'])} of {on['elsewhere']['episodes']}")
        for verb, d in st["distance_trace"].items():
            print(f"  {verb}: distance to the patient, medians: start {d['start']} m, closest {d['closest']} m, "
                  f"end {d['end']} m ({d['episodes']} episodes)")
        sr = st["stop_at_reach"]
        print(f"stop probability where the command is reached: {fmt(sr['mean'])} (above 0.5: {fmt(sr['above_half'])}; "
              f"{sr['n']} states)")
    return 0


def _print_objects(r: dict, fmt) -> None:
    """Object accuracy and share per word class, beside chance."""
    for kind, acc in r["object_accuracy"].items():
        print(f"  {kind:15s} object accuracy {fmt(acc)}  share {fmt(r['object_share'][kind])}  "
              f"(chance {fmt(r['object_chance'][kind])}; {r['object_frames'][kind]} maps)")


def _print_demo_diagnostics(r: dict, fmt) -> None:
    print(f"{r['demonstrations']} demonstrations, {r['n']} translating steps")
    print(f"direction agreement: {fmt(r['direction_agreement'])}, a constant full step ahead "
          f"{fmt(r['direction_agreement_baseline'])}  (" +
          ", ".join(f"{v} {fmt(a)}" for v, a in r["direction_agreement_per_verb"].items()) + ")")
    print(f"referent attention: patient's phrase {fmt(r['referent_attention'])}, root {fmt(r['referent_attention_root'])}"
          f" (chance {fmt(r['referent_attention_chance'])}; {r['referent_frames']} frames with the patient in view)")
    print(f"gripper accuracy: {fmt(r['gripper_accuracy'])} on {r['gripper_steps']} open/close steps; probability of"
          f" close {fmt(r['close_probability_at_closes'])} where the demonstration closes,"
          f" {fmt(r['close_probability_elsewhere'])} elsewhere")
    print(f"stop AUC: {fmt(r['stop_auc'])}")
    for kind, v in r.get("leaf_attention", {}).items():
        print(f"{kind} leaves on their own objects: {fmt(v['share'])} (chance {fmt(v['chance'])}, {v['ratio']}x; "
              f"{v['frames']} frames)")
    print(f"grip close precision {fmt(r['grip_close_precision'])}, recall {fmt(r['grip_close_recall'])} "
          f"(against the states where closing grasps: {r['grip_close_states']})")
    print("at demonstration states:")
    _print_objects(r, fmt)
