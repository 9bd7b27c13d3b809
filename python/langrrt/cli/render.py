"""langrrt render: an episode's map, a state and a path, as a PNG that explains itself (the command
and its verdict above, the objects it refers to outlined, the robot's start and end marked, a
legend), or with --plain the bare map as the world's renderer draws it."""

from __future__ import annotations

from .. import _core
from .common import UsageError


def add_parser(sub) -> None:
    r = sub.add_parser("render", help="draw an episode's map (and a state, a path) as PNG")
    r.add_argument("--episode", required=True, help="an episode file: its map, and the command the title names")
    r.add_argument("--out", required=True, metavar="PNG", help="the PNG to write; its folder must exist")
    r.add_argument("--state", help="a state to draw at the end (faint, over the start): a state JSON file, a plan "
                                   "result (langrrt plan --out: its final state) or a list of states (the last)")
    r.add_argument("--path", help="the robot's path to draw: a JSON list of [x, y, ...] poses, a plan result or a list "
                                  "of states; where the file holds states, the oracle judges them for the title")
    r.add_argument("--px-per-m", type=float, default=80.0, help="pixels a metre of the map")
    r.add_argument("--plain", action="store_true",
                   help="the bare map at --px-per-m, as the world's renderer draws it: no title, legend, outlines "
                        "or markers (the state at --state, the path over it)")
    r.set_defaults(func=run)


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


def _states_of(raw, world, path: str) -> list | None:
    """The states a --path file holds (a plan result, {"states": [...]}), for the oracle to judge;
    None for a file of poses alone."""
    raw = raw.get("states") if isinstance(raw, dict) else None
    if not isinstance(raw, list) or not raw:
        return None
    try:
        return [world.state_from_json(st) for st in raw]
    except _core.InputError as e:
        raise _core.InputError(f"{path}: states: {str(e).removeprefix('state')}".replace(": .", ".")) from None


def run(args) -> int:
    from ..io import load_world, read_json
    from ..render import FIGURE_DPI, map_figure, render_state, save_figure, save_png, verdict_text
    from .common import output_file

    if not args.px_per_m > 0 or args.px_per_m > 1000:
        raise UsageError(f"--px-per-m: expected a number above 0 and at most 1000, got {args.px_per_m}")
    output_file(args.out, "--out")
    ep, world = load_world(args.episode)
    state, paths, judged = None, [], None
    if args.state:
        state = _state_of(read_json(args.state, "state file"), world, args.state)
    if args.path:
        raw = read_json(args.path, "path file")
        paths.append(_path_of(raw, args.path))
        judged = _states_of(raw, world, args.path)
    if args.plain:
        image = render_state(world, state, paths, px_per_m=args.px_per_m)
        save_png(args.out, image)
        print(f"wrote {args.out} ({image.shape[1]}x{image.shape[0]})")
        return 0
    from ..planning.plan import resolve_command

    try:
        cmd = resolve_command(ep)
    except _core.InputError as e:
        raise UsageError(f"{args.episode}: {e}") from None
    if not cmd.tree:
        verdict = ""
    elif judged is None:
        verdict = "not judged: no states to judge (--path: a plan result)"
    else:
        v = _core.Oracle(world, cmd.tree).judge(judged)
        verdict = f"the path: {verdict_text(v['satisfied'], v['reason'])}"
    end = state if state is not None else judged[-1] if judged else None
    fig = map_figure(world, world.initial_state(), end, paths[0] if paths else (), (), cmd.text, cmd.tree, verdict,
                     px_per_m=args.px_per_m)
    width, height = (fig.get_size_inches() * FIGURE_DPI).round().astype(int)
    save_figure(fig, args.out, FIGURE_DPI)
    print(f"wrote {args.out} ({width}x{height})")
    return 0
