"""The `langrrt` command line (DESIGN §8). Bad input: one line on stderr, exit status 2."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from . import _core
from ._version import __version__


class UsageError(Exception):
    """Bad input detected by the command line itself."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2, like every other bad input
        raise UsageError(f"{self.prog}: {message}")


def _int_at_least(minimum: int, what: str):
    def parse(value: str) -> int:
        try:
            n = int(value)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {value!r}") from None
        if n < minimum:
            raise argparse.ArgumentTypeError(f"expected {what} >= {minimum}, got {n}")
        return n
    return parse


_positive = _int_at_least(1, "a count")
_seed = _int_at_least(0, "a seed")


#: The repository's docs/ folder (make tables writes there), wherever langrrt runs from.
_DOCS = Path(__file__).resolve().parents[2] / "docs"


def _model_folder(folder: str | None, flag: str = "model") -> str | None:
    """A model folder named on the command line, checked before anything else is read, so that
    the error names it first ("model: DIR: no model.pt"), not the episode it was to plan."""
    if folder is None:
        return None
    if not Path(folder).is_dir():
        raise UsageError(f"{flag}: {folder}: no model.pt (no such folder)")
    if not (Path(folder) / "model.pt").is_file():
        raise UsageError(f"{flag}: {folder}: no model.pt (a folder written by langrrt train)")
    return folder


def _backend_flags(p) -> None:
    """--backend and --ray-address (langrrt.parallel), for the commands that run a task per episode."""
    from .parallel import BACKENDS

    p.add_argument("--backend", choices=list(BACKENDS), default="local",
                   help="local: --workers processes on this machine; ray: tasks on Ray (the langrrt[ray] extra), a "
                        "local instance with --workers CPUs unless --ray-address names a cluster")
    p.add_argument("--ray-address", help="with --backend ray: a running cluster to join (e.g. HOST:6379, or auto)")


def cmd_maps(args) -> int:
    from .episodes.files import write_maps

    written, kept = write_maps(args.split, args.count, args.seed, args.out, progress=not args.quiet,
                               workers=args.workers, verify_nodes=args.verify_nodes, backend=args.backend,
                               ray_address=args.ray_address)
    check = f"verified by the expert within {args.verify_nodes} moves" if args.verify_nodes else "not verified"
    print(f"{args.split}: wrote {written} episode(s) ({check}), kept {kept} existing, in {args.out}")
    return 0


def cmd_demos(args) -> int:
    import time

    from .episodes.files import write_demos

    t0 = time.perf_counter()
    if args.from_model:
        _model_folder(args.from_model, "--from-model")
        from .models.dagger import write_model_demos

        written, zero, failed = write_model_demos(args.from_model, args.split, args.count, args.seed, args.out,
                                                  per_source=args.states_per_source, progress=not args.quiet,
                                                  workers=args.workers, backend=args.backend,
                                                  ray_address=args.ray_address)
        print(f"{args.split}: wrote {written} demonstration(s) from {args.from_model}'s states ({zero} of zero moves; "
              f"{failed} state(s) the expert could not start from or solve) in {args.out} "
              f"({time.perf_counter() - t0:.1f} s)")
        return 0
    written, kept = write_demos(args.split, args.count, args.seed, args.out, progress=not args.quiet,
                                workers=args.workers, verify_nodes=args.verify_nodes, backend=args.backend,
                                ray_address=args.ray_address)
    print(f"{args.split}: wrote {written} demonstration(s), kept {kept} existing, in {args.out} "
          f"({time.perf_counter() - t0:.1f} s, {args.workers} worker(s))")
    return 0


def _state_of(raw, world, path: str):
    """The state to draw from --state: a state, a plan result (langrrt plan --out, langrrt-plan
    --out: its final state), or a list of states ({"states": [...]} too: the last)."""
    what = "state"
    if isinstance(raw, dict) and "final_state" in raw:
        raw, what = raw["final_state"], "final_state"
    elif isinstance(raw, dict) and "states" in raw and "robot" not in raw:
        raw, what = raw["states"], "states"
    if isinstance(raw, list):
        if not raw:
            raise _core.InputError(f"{path}: {what}: expected a non-empty list of states")
        raw, what = raw[-1], f"{what}[{len(raw) - 1}]"
    try:
        return world.state_from_json(raw)
    except _core.InputError as e:
        raise _core.InputError(f"{path}: {what}{str(e).removeprefix('state')}") from None


def _path_of(raw, path: str) -> list:
    """The robot poses to draw from --path: a list of [x, y, ...] points, a plan result (its
    "path"), or states ({"states": [...]}: each robot's pose)."""
    if isinstance(raw, dict) and "path" in raw:
        raw = raw["path"]
    elif isinstance(raw, dict) and "states" in raw:
        states = raw["states"]
        if not isinstance(states, list) or not all(isinstance(st, dict) and isinstance(st.get("robot"), dict)
                                                   for st in states):
            raise _core.InputError(f"{path}: states: expected a list of states with a robot")
        raw = [st["robot"].get("pose") for st in states]
    if not isinstance(raw, list) or not raw or not all(
            isinstance(p, list) and len(p) >= 2 and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                        for v in p[:2]) for p in raw):
        raise _core.InputError(f"{path}: path: expected a list of [x, y, ...] points")
    return raw


def cmd_render(args) -> int:
    from .io import load_world, read_json
    from .render import render_state, save_png

    ep, world = load_world(args.episode)
    state, paths = None, []
    if args.state:
        state = _state_of(read_json(args.state, "state file"), world, args.state)
    if args.path:
        paths.append(_path_of(read_json(args.path, "path file"), args.path))
    image = render_state(world, state, paths, px_per_m=args.px_per_m)
    save_png(args.out, image)
    print(f"wrote {args.out} ({image.shape[1]}x{image.shape[0]})")
    return 0


def cmd_bench(args) -> int:
    from .evaluation.bench import run_bench

    results = run_bench(seconds=args.seconds, quick=args.quick)
    if args.json:
        print(json.dumps(results, indent=1))
    else:
        from .evaluation.bench import format_bench

        print(format_bench(results))
    return 0


def cmd_parse(args) -> int:
    from .language import ParseError, parse

    try:
        result = parse(args.text)
    except ParseError as e:
        raise UsageError(str(e)) from None
    if args.json:
        print(json.dumps(result.to_json(), ensure_ascii=False))
    else:
        print(result.tree)
        print(f"concepts: {result.concepts}")
        for sub in result.substitutions:
            print(f"substitution: {sub}" + (f" (WordNet {sub.via}, {sub.score:.2f})" if sub.kind == "wordnet" else ""))
    return 0


def cmd_judge(args) -> int:
    from .io import load_world, read_json

    ep, world = load_world(args.episode)
    if not ep.get("tree"):
        raise UsageError(f"{args.episode}: tree: the episode has no command to judge")
    raw = read_json(args.states, "states file")
    if isinstance(raw, dict) and "states" in raw:  # {"states": [...]}, or what langrrt plan --out writes
        raw = raw["states"]
    if not isinstance(raw, list) or not raw:
        raise UsageError(f"{args.states}: expected a non-empty list of states, {{\"states\": [...]}}, "
                         "or a plan result (langrrt plan --out)")
    states = []
    for i, st in enumerate(raw):
        try:
            states.append(world.state_from_json(st))
        except _core.InputError as e:
            raise UsageError(f"{args.states}: states[{i}]: {str(e).removeprefix('state')}".replace(": .", ".")) from None
    try:
        oracle = _core.Oracle(world, ep["tree"])
    except _core.InputError as e:
        raise UsageError(f"{args.episode}: {e}") from None
    verdict = oracle.judge(states)
    if args.json:
        print(json.dumps(verdict))
    else:
        print("satisfied" if verdict["satisfied"] else "not satisfied")
        print(f"clauses satisfied: {verdict['clause']} of {verdict['clauses']}")
        if verdict["reason"]:
            print(f"why: {verdict['reason']}")
    return 0


def cmd_plan(args) -> int:
    from .io import load_world, write_atomic
    from .planning.plan import plan

    _model_folder(args.model)
    ep, world = load_world(args.episode)
    if args.planner != "rrt" and not ep.get("tree"):
        raise UsageError(f"{args.episode}: tree: the {args.planner} planner needs an episode with a command")
    try:
        result = plan(ep, args.planner, nodes=args.nodes, seed=args.seed, world=world, model=args.model,
                      guide_path=args.guide)
    except _core.InputError as e:
        raise UsageError(f"{args.episode}: {e}") from None
    out = result.to_json(world)
    out.update({"episode": str(args.episode), "planner": args.planner, "seed": args.seed, "command": ep.get("command")})
    out["states"] = [world.state_to_json(s) for s in result.states]  # the path's states: langrrt judge reads them
    if args.out:
        write_atomic(args.out, (json.dumps(out, indent=1) + "\n").encode())
    if args.render:
        from .render import render_state, save_png

        save_png(args.render, render_state(world, tree=result.tree, paths=[result.path]))
    if args.json:
        print(json.dumps(out))
    else:
        verdict = {True: "satisfied", False: "not satisfied", None: "no command"}[result.success]
        print(f"{args.planner}: {verdict}; {result.nodes} nodes in {result.seconds:.3f} s; "
              f"path of {len(result.moves)} moves; stop probability {result.stop_prob:.2f}")
        if result.reason:
            print(f"why: {result.reason}")
    return 0


def _command_line() -> str:
    """This run's command, as recorded in training.json."""
    import shlex

    return "langrrt " + " ".join(shlex.quote(a) for a in sys.argv[1:])


def cmd_train(args) -> int:
    from .models.distributed import from_environment
    from .models.train import SceneTrainConfig, train_scene

    if not Path(args.data).is_dir():
        raise UsageError(f"--data: {args.data} is not a folder of demonstrations")
    if args.val_data and not Path(args.val_data).is_dir():
        raise UsageError(f"--val-data: {args.val_data} is not a folder of demonstrations")
    if args.extra_data and not Path(args.extra_data).is_dir():
        raise UsageError(f"--extra-data: {args.extra_data} is not a folder of demonstrations")
    val_episodes = _episodes(args.val_episodes, "--val-episodes", args.val_episode_limit) if args.val_episodes else None
    cfg = SceneTrainConfig(arch=args.arch, epochs_frames=args.epochs_frames, epochs_recurrent=args.epochs_recurrent,
                           epochs_stop=args.epochs2, batch=args.batch or 16, lr=args.lr, aux_weight=args.aux_weight,
                           grip_weight=args.grip_weight, cnn_precision=args.cnn_precision, word_scene=args.word_scene,
                           cnn=args.cnn, fovea=args.fovea,
                           seed=args.seed, limit=args.limit, threads=args.threads, minutes=args.minutes)
    command = _command_line()
    ranks = from_environment()  # one, or torchrun's
    try:
        record = train_scene(args.data, args.out, cfg, val_data=args.val_data, resume=args.resume,
                             progress=not args.quiet, command=command, val_episodes=val_episodes,
                             extra_data=args.extra_data, ranks=ranks)
    except FileNotFoundError as e:
        raise UsageError(str(e)) from None
    finally:
        ranks.close()
    if not ranks.main:
        return 0  # rank 0 reports (and wrote everything)
    for e in record["epochs"]:
        d = e.get("diagnostics", {})
        extra = ""
        if "direction_agreement" in d:
            extra += (f", agreement {d['direction_agreement']} (constant ahead {d['direction_agreement_baseline']}),"
                      f" patient phrase on its object {d['object_accuracy'].get('patient_phrase')}"
                      f" (chance {d['object_chance'].get('patient_phrase')})")
        if "start" in d:
            st = d["start"]
            extra += (f"; at episode starts: patient phrase {st['object_accuracy'].get('patient_phrase')},"
                      f" closed-loop reach {st['closed_loop_reach']['all']}")
        print(f"{e['stage']} epoch {e['epoch']}: loss {e['loss']}, {e['steps_per_s']} steps/s{extra}")
    curves = args.val_data or args.val_episodes
    print(f"wrote {args.out}/model.pt and {args.out}/training.json" + (f" and {args.out}/curves.png" if curves else ""))
    return 0


def cmd_eval(args) -> int:
    from .evaluation.tables import bar_plot, budget_plot, format_table, run_all, run_eval

    planners = [p.strip() for p in args.planners.split(",") if p.strip()]
    _model_folder(args.model)
    _model_folder(args.bow_model, "bow-model")
    models = {p: args.model for p in ("ours", "rnn") if args.model} | ({"bow": args.bow_model} if args.bow_model else {})
    if args.all:
        if args.budgets or args.plot or args.budget_plot or args.ompl_log:
            raise UsageError("--all: runs every experiment (or the one --experiment names) with every planner and "
                             "its own budgets and figures (no --budgets, --plot, --budget-plot or --ompl-log)")
        res = run_all(args.count, args.seed, args.workers, models, args.results or "out/eval", args.docs,
                      progress=not args.json, backend=args.backend, ray_address=args.ray_address,
                      experiments=[args.experiment] if args.experiment else None)
        print(json.dumps(res) if args.json else "\n\n".join(format_table(r) for r in res.values()))
        return 0
    if not args.experiment:
        raise UsageError("--experiment: required (or --all)")
    budgets = None
    if args.budgets:
        try:
            budgets = [int(b) for b in args.budgets.split(",") if b.strip()]
        except ValueError:
            raise UsageError(f"--budgets: expected node counts separated by commas, got {args.budgets!r}") from None
    if args.budget_plot and not budgets:
        raise UsageError("--budget-plot: needs --budgets")
    if args.ompl_log:  # found out before the evaluation, not after its first column
        folder = Path(args.ompl_log).resolve().parent
        while not folder.exists():
            folder = folder.parent
        if not os.access(folder, os.W_OK) or Path(args.ompl_log).is_dir():
            raise UsageError(f"--ompl-log: cannot write {args.ompl_log}")
    try:
        res = run_eval(args.experiment, planners, args.nodes, args.count, args.seed, args.workers, models,
                       progress=not args.json, budgets=budgets, results_dir=args.results, backend=args.backend,
                       ray_address=args.ray_address, ompl_log=args.ompl_log)
    except ValueError as e:
        raise UsageError(str(e)) from None
    if args.plot:
        bar_plot(res, args.plot)
    if args.budget_plot:
        budget_plot(res, args.budget_plot)
    print(json.dumps(res) if args.json else format_table(res))
    return 0


def cmd_export(args) -> int:
    from .planning.export import export_dir, export_model

    _model_folder(args.model)
    args.out = args.out or str(export_dir(args.model))
    try:
        manifest = export_model(args.model, args.out)
    except _core.InputError as e:
        raise UsageError(str(e)) from None
    if args.json:
        print(json.dumps(manifest))
    else:
        print(f"wrote {args.out}: {manifest['architecture']}, {len(manifest['lexicon'])} word modules, "
              f"TorchScript (torch {manifest['torch_version']})")
    return 0


def cmd_explain(args) -> int:
    from .evaluation.explain import explain
    from .io import load_world

    _model_folder(args.model)
    ep, _ = load_world(args.episode)

    def progress(line: str) -> None:  # explain takes about 10 s: say what it is doing (stderr)
        print(f"explain: {line}", file=sys.stderr, flush=True)

    try:
        drawn = explain(ep, args.out, model=args.model, nodes=args.nodes, seed=args.seed, progress=progress)
    except _core.InputError as e:
        raise UsageError(f"{args.episode}: {e}") from None
    if args.json:
        print(json.dumps(drawn))
    else:
        verdict = {True: "satisfied", False: "not satisfied", None: "no command"}[drawn["success"]]
        print(f"ours: {verdict}; {drawn['nodes']} nodes, path of {drawn['steps']} moves; wrote {args.out} "
              f"({drawn['width']}x{drawn['height']}, {drawn['panels']} panels)")
    return 0


def cmd_diagnose(args) -> int:
    from .models.data import load_scene_demos
    from .models.diagnostics import diagnose
    from .planning.plan import load_cached

    if not args.data and not args.episodes:
        raise UsageError("diagnose: give --data (demonstrations), --episodes (episode files), or both")
    _model_folder(args.model)
    if args.data and not Path(args.data).is_dir():
        raise UsageError(f"--data: {args.data} is not a folder of demonstrations")
    net = load_cached(args.model)
    episodes = None
    try:
        demos = load_scene_demos(args.data, args.limit) if args.data else []
        if args.episodes:
            episodes = _episodes(args.episodes, "--episodes", args.episode_limit)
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
        sr = st["stop_at_reach"]
        print(f"stop probability where the command is reached: {fmt(sr['mean'])} (above 0.5: {fmt(sr['above_half'])}; "
              f"{sr['n']} states)")
    return 0


def _episodes(folder: str, flag: str, limit: int | None) -> list[dict]:
    """The episode files of `folder` (langrrt maps), each with a command."""
    from .io import load_episode

    if not Path(folder).is_dir():
        raise UsageError(f"{flag}: {folder} is not a folder of episode files")
    files = sorted(Path(folder).glob("*.json"))[:limit]
    if not files:
        raise UsageError(f"{flag}: {folder}: no episode files (*.json)")
    episodes = [load_episode(f) for f in files]
    for f, ep in zip(files, episodes):
        if not ep.get("tree"):
            raise UsageError(f"{flag}: {f}: an episode without a command (tree)")
    return episodes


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


def cmd_demo(args) -> int:
    from .evaluation.demo import run_demo

    return run_demo(args.out, seed=args.seed)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="langrrt", description="A robot planner that follows natural-language commands.")
    p.add_argument("--version", action="version", version=f"langrrt {__version__}")
    sub = p.add_subparsers(dest="command", parser_class=_Parser, required=True)

    from .episodes.scenario import EPISODE_SPLITS
    from .episodes.verify import VERIFY_NODES

    m = sub.add_parser("maps", help="generate episodes, one JSON file each")
    m.add_argument("--split", required=True, choices=list(EPISODE_SPLITS))
    m.add_argument("--count", required=True, type=_positive)
    m.add_argument("--seed", required=True, type=_seed)
    m.add_argument("--out", required=True)
    m.add_argument("--quiet", action="store_true", help="no progress bar")
    m.add_argument("--workers", type=_positive, default=1, help="processes")
    _backend_flags(m)
    m.add_argument("--verify-nodes", type=_seed, default=VERIFY_NODES,
                   help=f"keep only episodes the expert carries out in this many moves (default {VERIFY_NODES}; 0: no check)")
    m.set_defaults(func=cmd_maps)

    de = sub.add_parser("demos", help="demonstrations: verified, shortened expert paths")
    de.add_argument("--split", default="train", choices=list(EPISODE_SPLITS))
    de.add_argument("--count", required=True, type=_positive)
    de.add_argument("--seed", required=True, type=_seed)
    de.add_argument("--out", required=True)
    de.add_argument("--quiet", action="store_true", help="no progress bar")
    de.add_argument("--workers", type=_positive, default=1, help="processes")
    _backend_flags(de)
    de.add_argument("--verify-nodes", type=_positive, default=VERIFY_NODES)
    de.add_argument("--from-model", help="a model folder: the expert from states this model reaches (its greedy rollout "
                                         "and its search tree), the same commands (DAgger-style)")
    de.add_argument("--states-per-source", type=_positive, default=1,
                    help="with --from-model: states drawn per episode from the rollout and from the tree, each")
    de.set_defaults(func=cmd_demos)

    r = sub.add_parser("render", help="draw an episode's map (and a state, a path) as PNG")
    r.add_argument("--episode", required=True)
    r.add_argument("--out", required=True)
    r.add_argument("--state", help="a state JSON file to draw instead of the initial state")
    r.add_argument("--path", help="a JSON list of [x, y, theta] robot poses to draw")
    r.add_argument("--px-per-m", type=float, default=80.0)
    r.set_defaults(func=cmd_render)

    pa = sub.add_parser("parse", help="parse a command: tree, concepts, substitutions")
    pa.add_argument("text")
    pa.add_argument("--json", action="store_true")
    pa.set_defaults(func=cmd_parse)

    j = sub.add_parser("judge", help="the oracle's verdict on a state sequence")
    j.add_argument("--episode", required=True)
    j.add_argument("--states", required=True, help="a JSON list of states (or {\"states\": [...]})")
    j.add_argument("--json", action="store_true")
    j.set_defaults(func=cmd_judge)

    pl = sub.add_parser("plan", help="plan an episode with the language RRT")
    pl.add_argument("--episode", required=True)
    pl.add_argument("--planner", choices=["rrt", "oracle", "ours", "bow", "rnn"], default="oracle")
    pl.add_argument("--model", help="a folder written by langrrt train (default: the shipped model)")
    pl.add_argument("--nodes", type=_positive, default=500)
    pl.add_argument("--seed", type=_seed, default=0)
    pl.add_argument("--guide", choices=["auto", "torchscript", "python"], default="auto",
                    help="ours, bow: the C++ TorchScript guide (needs an export: langrrt export --model M), the Python "
                         "guide, or auto (torchscript when the model has a fresh export, the default)")
    pl.add_argument("--json", action="store_true")
    pl.add_argument("--out", help="write the result JSON here")
    pl.add_argument("--render", help="write a PNG of the map, the search tree and the path")
    pl.set_defaults(func=cmd_plan)

    t = sub.add_parser("train", help="train a network from demonstrations (two phases)")
    t.add_argument("--data", required=True, help="a folder written by langrrt demos")
    t.add_argument("--arch", choices=["compositional", "bow"], default="compositional")
    t.add_argument("--out", required=True)
    t.add_argument("--epochs2", type=_positive, default=1, help="phase 2 epochs (stop probability)")
    t.add_argument("--batch", type=_positive, help="demonstrations per batch (default 16)")
    t.add_argument("--lr", type=float, default=1e-3)
    t.add_argument("--seed", type=_seed, default=0)
    t.add_argument("--limit", type=_positive, help="use only the first N demonstrations")
    t.add_argument("--threads", type=_positive, default=2,
                   help="torch threads (training is bound by many small operations: 1 thread does nearly as well)")
    t.add_argument("--view", choices=["scene"], default="scene",
                   help="the whole map, cached per arrangement (the only view: the egocentric networks were retired)")
    t.add_argument("--epochs-frames", type=_seed, default=3, help="phase 1 epochs on frames, hidden states zero")
    t.add_argument("--epochs-recurrent", type=_seed, default=1, help="phase 1 epochs with the recurrence")
    t.add_argument("--aux-weight", type=float, default=1.0,
                   help="weight of the auxiliary loss (root map on where the clause ends; 0: off)")
    t.add_argument("--grip-weight", type=float, default=1.0,
                   help="weight of the gripper term where the demonstration opens or closes (1: the plain likelihood)")
    t.add_argument("--cnn-precision", choices=["auto", "bf16", "fp32"], default="auto",
                   help="the CNN's precision in training (auto: bfloat16 where the CPU runs it natively; "
                        "inference is always float32)")
    t.add_argument("--cnn", choices=["patch", "overlap", "strided", "dense"], default="patch",
                   help="the scene CNN: patch (4x4 patches, the shipped one), overlap (8x8 windows of stride 4 and a "
                        "max per cell), strided or dense (3x3 detectors from full resolution; slow)")
    t.add_argument("--word-scene", choices=["all", "leaves"], default="all",
                   help="which words read the scene features themselves: all (default), or leaves (the paper's: a word "
                        "with children sees the scene only through its children's maps)")
    t.add_argument("--fovea", action="store_true",
                   help="give the proposal heads a fovea: the egocentric view 1.6 m across at 40 px/m around the "
                        "fingers, through a small CNN of its own (what a grasp needs; the map's cells are 0.4 m)")
    t.add_argument("--extra-data", help="more demonstrations, trained on with --data's (e.g. langrrt demos --from-model)")
    t.add_argument("--val-episodes", help="held-out episodes (langrrt maps): object accuracy at their starts and "
                                         "closed-loop reach after every epoch")
    t.add_argument("--val-episode-limit", type=_positive, default=70, help="only the first N of --val-episodes")
    t.add_argument("--val-data", help="held-out demonstrations: diagnostics after every epoch, and curves.png")
    t.add_argument("--minutes", type=float, default=0.0, help="time budget of the whole run (0: none)")
    t.add_argument("--resume", action="store_true", help="continue from OUT/checkpoint.pt")
    t.add_argument("--quiet", action="store_true")
    t.set_defaults(func=cmd_train)

    ev = sub.add_parser("eval", help="the paper's experiments: every planner on the same fresh episodes")
    ev.add_argument("--experiment", choices=["concepts", "generalisation", "sentences", "paraphrases"])
    ev.add_argument("--all", action="store_true",
                    help="every experiment and planner: JSON under --results; the figures, and the tables between their "
                         "markers in experiments.md, under --docs (what make tables runs)")
    ev.add_argument("--results", help="keep each episode's outcome in this folder as it finishes, and resume from it "
                                      "(default with --all: out/eval)")
    ev.add_argument("--docs", default=str(_DOCS), help="with --all: where the figures and experiments.md's tables go "
                                                    "(default: the repository's docs/, from any working directory)")
    ev.add_argument("--planners", default="rnn,bow,ours,oracle")
    ev.add_argument("--nodes", type=_positive, help="planner budget (default: the experiment's, 500 or 600)")
    ev.add_argument("--count", type=_positive, default=200, help="episodes per column")
    ev.add_argument("--seed", type=_seed, default=3000)
    ev.add_argument("--workers", type=_positive, default=1)
    _backend_flags(ev)
    ev.add_argument("--model", help="model folder for ours and rnn (default: export/default)")
    ev.add_argument("--bow-model", help="model folder for bow (default: export/default-bow)")
    ev.add_argument("--plot", help="write a bar chart PNG here")
    ev.add_argument("--budgets", help="node budgets, e.g. 50,100,200,500,1000,2000: one run at the largest, the success "
                                      "at each recorded (the table's budget among them)")
    ev.add_argument("--budget-plot", help="write the success-against-budget PNG here (needs --budgets)")
    ev.add_argument("--ompl-log", help="also write the runs in OMPL's benchmark log format: one file per column "
                    "(FILE with the column's name before its suffix where there are several), for "
                    "ompl_benchmark_statistics.py and Planner Arena")
    ev.add_argument("--json", action="store_true")
    ev.set_defaults(func=cmd_eval)

    xe = sub.add_parser("export", help="the lexicon as TorchScript (one file per module) and a manifest.json")
    xe.add_argument("--model", required=True, help="a scene-view model folder (model.pt)")
    xe.add_argument("--out", help="the export folder to write (replaced whole, atomically; default MODEL/torchscript, "
                                  "where langrrt plan and eval find it)")
    xe.add_argument("--json", action="store_true")
    xe.set_defaults(func=cmd_export)

    xp = sub.add_parser("explain", help="the attention-map figure: each word's map at the start and the returned node, "
                                         "the tree and the path")
    xp.add_argument("--episode", required=True)
    xp.add_argument("--model", help="a scene-view model folder (default: the shipped compositional model)")
    xp.add_argument("--out", required=True, help="the PNG to write")
    xp.add_argument("--nodes", type=_positive, default=500)
    xp.add_argument("--seed", type=_seed, default=1)
    xp.add_argument("--json", action="store_true")
    xp.set_defaults(func=cmd_explain)

    dg = sub.add_parser("diagnose", help="a model's direction agreement, object accuracy, closed-loop reach, gripper, stop AUC")
    dg.add_argument("--model", required=True, help="a folder written by langrrt train (model.pt)")
    dg.add_argument("--data", help="held-out demonstrations (langrrt demos, another seed)")
    dg.add_argument("--limit", type=_positive, help="only the first N demonstrations")
    dg.add_argument("--episodes", help="held-out episodes (langrrt maps): maps at their start states, closed-loop reach")
    dg.add_argument("--episode-limit", type=_positive, help="only the first N episodes")
    dg.add_argument("--json", action="store_true")
    dg.set_defaults(func=cmd_diagnose)

    b = sub.add_parser("bench", help="speed of the core against its Python baselines")
    b.add_argument("--json", action="store_true")
    b.add_argument("--seconds", type=float, default=1.0, help="time per measurement")
    b.add_argument("--quick", action="store_true", help="short measurements (for smoke tests)")
    b.set_defaults(func=cmd_bench)

    d = sub.add_parser("demo", help="the main job on bundled defaults")
    d.add_argument("--out", default="out/demo.png")
    d.add_argument("--seed", type=_seed, default=0)
    d.set_defaults(func=cmd_demo)
    return p


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        return args.func(args)
    except (UsageError, _core.InputError) as e:
        print(f"error: {e}".splitlines()[0], file=sys.stderr)
        return 2
    except OSError as e:
        print(f"error: {e}".splitlines()[0], file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
