"""langrrt render: an episode's map, a state and a path, as PNG."""

from __future__ import annotations

from .. import _core


def add_parser(sub) -> None:
    r = sub.add_parser("render", help="draw an episode's map (and a state, a path) as PNG")
    r.add_argument("--episode", required=True)
    r.add_argument("--out", required=True)
    r.add_argument("--state", help="a state JSON file to draw instead of the initial state")
    r.add_argument("--path", help="a JSON list of [x, y, theta] robot poses to draw")
    r.add_argument("--px-per-m", type=float, default=80.0)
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


def run(args) -> int:
    from ..io import load_world, read_json
    from ..render import render_state, save_png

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
