"""The expert: a goal-directed solver for every verb, used to verify episodes and to demonstrate
them (DESIGN §4). It is a data tool, never a planner under evaluation: it knows the episode's
referents (which object each clause is about, and its destination), which no learner sees.

How it works. Navigation is OMPL's RRTConnect in C++ (`World.navigate`): a path over SE(2) to
any of a set of goal poses, clear of static geometry and, by a clearance, of every movable
object it is not allowed to touch, executed as moves through the physics. Manipulation is
scripted on top, from the world state and the referents:

- approach / touch X: to a pose facing X, then (touch) forward in small steps until contact;
- leave X: to a pose well beyond the leave distance from X;
- grab X: a heading at which X fits between the open fingers (a big block only nearly face-on),
  a pre-grasp pose 0.45 m back along a lane clear of everything else (the candidate nearest the
  palm is what a close takes), straight in, close; a lidded cup first gives up its lid, which
  is carried off and put down;
- open X: grab X's lid (the close lifts it off);
- carry X [towards / away from Y]: grab X, then to a pose that puts X where the distance to Y
  falls (rises) by more than the oracle asks;
- push X [towards / away from Y]: fingers open (X caged between them), to a pose behind X on
  the line to where X should go, then short pushes re-aimed at X's centre every step;
- a closed door on the way: press its button first;
- seq: one clause after the other.

The oracle, advanced after every move, is the stop test: the path ends at the first state that
satisfies the command, and each clause's script ends when the oracle moves on to the next clause.
A script that cannot reach its goal (a referent walled in, no heading that fits) raises
`ExpertFailed`; `langrrt maps` then draws the next attempt of the episode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .. import _core
from ..shapes import object_radius
from ..language.tree import parse_sexpr

_C = _core.constants()
_ORACLE = _core.oracle_constants()

MAX_MOVES = 600  #: move budget of one expert run
NAV_ITERATIONS = 4000  #: RRTConnect iterations per navigation
CLEARANCE = 0.03  #: gap (m) kept from objects the robot is not working on
STEP = _C["max_step"]  #: translation of a navigation move (m)
TURN = 0.5  #: largest turn of a navigation move (rad), inside the world's bound
LANE = 0.45  #: straight run-in (m) before a grasp or a push
GRASP_SLACK = 0.022  #: opening left around an object's width when choosing a grasp heading (m)


class ExpertFailed(Exception):
    """The expert could not carry out the command."""


class _Done(Exception):
    """The command is satisfied: stop."""


@dataclass
class ExpertResult:
    success: bool  #: the oracle is satisfied by `states`
    moves: list  #: (forward, lateral, turn, gripper) from the start
    states: list = field(repr=False)  #: world states, the start first
    reason: str = ""  #: why it failed, if it did


def _unit(a: float) -> tuple[float, float]:
    return math.cos(a), math.sin(a)


def _wrap(a: float) -> float:
    return math.remainder(a, 2 * math.pi)


class Expert:
    """Carries out `episode`'s command using its referents; `solve()` returns the path."""

    def __init__(self, episode: dict, world: _core.World | None = None, seed: int = 0, max_moves: int = MAX_MOVES):
        self.ep = episode
        self.world = world or _core.World(episode["map"])
        self.oracle = _core.Oracle(self.world, episode["tree"])
        self.seed = seed
        self.max_moves = max_moves
        self.nav_calls = 0
        self.specs = self.world.map_json()["objects"]
        refs = episode.get("referents")
        if not refs or "clauses" not in refs:
            raise ExpertFailed("the episode has no referents")
        idx = self.world.index_of
        self.clauses = [(c["verb"], idx(c["patient"]), None if c.get("destination") is None else idx(c["destination"]))
                        for c in refs["clauses"]]
        # A sentence's preposition (towards, away_from) is its second child's word, if it has one.
        self.prepositions = [c.children[1].word if len(c.children) > 1 else None
                             for c in parse_sexpr(episode["tree"]).clauses]
        s0 = self.world.initial_state()
        self.states = [s0]
        self.moves: list = []
        self.progress = self.oracle.start(s0)
        self.clause = 0

    # -- the run -----------------------------------------------------------------------------
    def solve(self) -> ExpertResult:
        try:
            if self.progress.satisfied:
                raise _Done
            for k, (verb, patient, dest) in enumerate(self.clauses):
                self.clause = k
                getattr(self, "_" + verb)(patient, dest, self.prepositions[k])
                if self.progress.clause <= k and not self.progress.satisfied:
                    raise ExpertFailed(f"clause {k + 1} ({verb}) not satisfied when its script ended")
            raise ExpertFailed("the script ended before the command was satisfied")
        except _Done:
            return ExpertResult(True, self.moves, self.states)
        except ExpertFailed as e:
            return ExpertResult(False, self.moves, self.states, str(e))

    # -- state and moves ---------------------------------------------------------------------
    @property
    def state(self):
        return self.states[-1]

    def _clause_done(self) -> bool:
        return self.progress.satisfied or self.progress.clause > self.clause

    def do(self, move) -> bool:
        """Applies a move; False if it is invalid. Raises _Done when the command is satisfied."""
        if len(self.moves) >= self.max_moves:
            raise ExpertFailed(f"move budget ({self.max_moves}) spent")
        nxt = self.world.extend(self.state, move)
        if nxt is None:
            return False
        self.moves.append(tuple(move))
        self.states.append(nxt)
        self.progress = self.oracle.advance(self.progress, nxt)
        if self.progress.satisfied:
            raise _Done
        return True

    def gripper(self, command: str) -> bool:
        return self.do((0.0, 0.0, 0.0, command))

    def straight(self, goal, step: float = STEP) -> bool:
        """Straight to `goal` (x, y, theta) in moves of at most `step`, turning uniformly; False
        at the first invalid move. Stops early (True) when the clause is done."""
        x, y, th = self.state.robot_pose
        dx, dy, dt = goal[0] - x, goal[1] - y, _wrap(goal[2] - th)
        n = max(1, math.ceil(max(math.hypot(dx, dy) / step, abs(dt) / TURN) - 1e-9))
        for _ in range(n):
            cx, cy, cth = self.state.robot_pose
            c, s = math.cos(cth), math.sin(cth)
            # The rest of the way, shared out over the moves left: a straight world-frame line.
            left = max(1, n - _)
            wx, wy, wt = (goal[0] - cx) / left, (goal[1] - cy) / left, _wrap(goal[2] - cth) / left
            if not self.do((c * wx + s * wy, -s * wx + c * wy, wt, "keep")):
                return False
            if self._clause_done():
                return True
        return True

    def goto(self, goals, ignore=(), tries: int = 3) -> None:
        """Navigates to one of `goals`; presses a closed door's button first when that is the way.
        Stops early when the clause is done."""
        goals = [tuple(g) for g in goals]
        if not goals:
            raise ExpertFailed("no goal pose to go to")
        for attempt in range(tries):
            path = []
            for clearance in (CLEARANCE, 0.01):
                self.nav_calls += 1
                path = self.world.navigate(self.state, goals, list(ignore), clearance, NAV_ITERATIONS,
                                           self.seed * 1000003 + self.nav_calls)
                if path:
                    break
            if not path and self._door_closed():
                self.press_button()
                continue
            if not path:
                raise ExpertFailed("no collision-free path to the goal")
            ok = True
            for wp in path[1:]:
                if not self.straight(wp):
                    ok = False
                    break
                if self._clause_done():
                    return
            if ok:
                return
        raise ExpertFailed("the path to the goal kept being blocked")

    def reach(self, options, what: str, first: int = 16):
        """Navigates to the start pose of one of `options` ((pose, payload) pairs, best first) and
        returns the payload of the one reached; None when the clause got done on the way."""
        self.goto([pose for pose, _ in options[:first]], ignore=[])
        if self._clause_done():
            return None
        here = self.state.robot_pose
        for pose, payload in options[:first]:
            if math.dist(pose[:2], here[:2]) < 1e-6:
                return payload
        raise ExpertFailed(f"navigation ended away from every {what} pose")

    # -- geometry ----------------------------------------------------------------------------
    def centre(self, i: int, lid: bool = False) -> tuple[float, float]:
        p = self.state.lid_pose(i) if lid else tuple(self.state.object_poses[i])
        return p[0], p[1]

    def radius(self, i: int) -> float:
        return object_radius(self.specs[i])

    def footprint(self, i: int, lid: bool = False):
        return self.world.footprint(self.state, i, lid)

    def extent_along(self, i: int, a: float, lid: bool = False) -> tuple[float, float, float]:
        """Object i seen along heading a: (how far it reaches back from its centre towards the
        viewer, its width across, the middle of that width as a leftward offset from the centre)."""
        pts = self.footprint(i, lid)
        cx, cy = self.centre(i, lid)
        ux, uy = _unit(a)
        behind = max(-((px - cx) * ux + (py - cy) * uy) for px, py in pts)
        across = [-(px - cx) * uy + (py - cy) * ux for px, py in pts]
        return behind, max(across) - min(across), 0.5 * (max(across) + min(across))

    def facing(self, i: int, gap: float, n: int = 24):
        """Poses facing object i with the finger tips `gap` from its bounding circle."""
        cx, cy = self.centre(i)
        d = self.radius(i) + _C["finger_length"] + gap
        x, y, _ = self.state.robot_pose
        a0 = math.atan2(y - cy, x - cx)
        out = []
        for k in range(n):
            a = a0 + (k + 1) // 2 * (2 * math.pi / n) * (1 if k % 2 else -1)
            out.append((cx + d * math.cos(a), cy + d * math.sin(a), _wrap(a + math.pi)))
        return out

    def _door_closed(self) -> bool:
        return self.ep["map"].get("door") is not None and not self.state.door_open

    # -- skills ------------------------------------------------------------------------------
    def press_button(self) -> None:
        """Presses a closed door's button: straight at it, square to the wall it sits by, so
        that it comes between the fingers (which presses it) before the finger tips reach the wall."""
        door = self.ep["map"]["door"]
        bx, by = door["button"]
        (ax, ay), (qx, qy) = door["a"], door["b"]
        wx, wy = qx - ax, qy - ay
        length = math.hypot(wx, wy)
        nx, ny = -wy / length, wx / length  # normal of the door's wall, towards the button's side
        if (bx - ax) * nx + (by - ay) * ny < 0:
            nx, ny = -nx, -ny
        heading = math.atan2(-ny, -nx)  # facing the wall
        d = _C["finger_length"] + 0.12
        goals = [(bx + d * nx - off * ny, by + d * ny + off * nx, heading) for off in (0.0, 0.04, -0.04, 0.08, -0.08)]
        self.nav_calls += 1
        path = self.world.navigate(self.state, goals, [], 0.01, NAV_ITERATIONS, self.seed * 1000003 + self.nav_calls)
        if not path:
            raise ExpertFailed("the door's button cannot be reached")
        for wp in path[1:]:
            if not self.straight(wp):
                raise ExpertFailed("the way to the door's button is blocked")
        for _ in range(40):
            if self.state.door_open:
                return
            if not self.do((0.01, 0.0, 0.0, "keep")):
                break
        if not self.state.door_open:
            raise ExpertFailed("the door's button did not give")

    def release(self) -> None:
        """Opens the fingers fully; what they held is let go of and backed away from."""
        held = self.state.holding_index is not None
        if held or self.state.opening < _C["max_opening"] - 1e-9:
            if not self.gripper("open"):
                # Against something: back off a little first.
                if not (self.do((-0.05, 0.0, 0.0, "keep")) and self.gripper("open")):
                    raise ExpertFailed("the fingers cannot open here")
        if held:
            self.back_off()

    def _approach(self, x: int, dest, prep) -> None:
        self.let_go()
        self.goto(self.facing(x, 0.1), ignore=[x])

    def _touch(self, x: int, dest, prep) -> None:
        if self.state.inside_index(x) is not None:
            # Inside a cup, it is out of the fingers' reach until taken out; held, it touches them.
            self.take(x)
            return
        self.let_go()
        self.goto(self.facing(x, 0.06), ignore=[])
        if self._clause_done():
            return
        for _ in range(80):
            gap = self.world.robot_distance(self.state, x)
            step = min(0.05, max(0.003, 0.6 * gap))
            cx, cy = self.centre(x)
            rx, ry, th = self.state.robot_pose
            turn = max(-TURN, min(TURN, _wrap(math.atan2(cy - ry, cx - rx) - th)))
            if not self.do((step, 0.0, turn * 0.5, "keep")):
                if not self.do((step / 3, 0.0, 0.0, "keep")):
                    break
            if self._clause_done():
                return
        raise ExpertFailed("could not touch the object")

    def _leave(self, x: int, dest, prep) -> None:
        self.let_go()
        cx, cy = self.centre(x)
        rx, ry, th = self.state.robot_pose
        a0 = math.atan2(ry - cy, rx - cx)
        goals = []
        base = max(1.45, self.world.robot_distance(self.state, x) + 0.5)
        for d in (base, base + 0.4, base + 0.9):
            for k in range(16):
                a = a0 + (k + 1) // 2 * (math.pi / 8) * (1 if k % 2 else -1)
                goals.append((cx + (self.radius(x) + d) * math.cos(a), cy + (self.radius(x) + d) * math.sin(a), _wrap(a)))
        self.goto(goals)

    def let_go(self) -> None:
        """Lets go of whatever is held (and backs away from it)."""
        if self.state.holding_index is not None:
            self.release()

    def back_off(self) -> None:
        """Straight back until what was let go of is clear of the fingers (so navigation, which
        may touch what it starts against, does not drag it along)."""
        for _ in range(2):
            if not self.do((-0.15, 0.0, 0.0, "keep")):
                break

    # -- grasping ----------------------------------------------------------------------------
    def grasp(self, aim: int, expect: int, expect_lid: bool) -> None:
        """Closes the fingers around object `aim`; the close must leave the robot holding
        `expect` (its lid when `expect_lid`; an open cup's close takes out what is inside)."""
        fit = aim if (expect == aim) else expect  # what must fit between the fingers
        for attempt in range(4):
            self.release()
            if self._clause_done():
                return
            cx, cy = self.centre(aim)
            rx, ry, _ = self.state.robot_pose
            a_robot = math.atan2(cy - ry, cx - rx)
            candidates = []
            for lane, k in ((lane, k) for lane in (LANE, 0.25, 0.12) for k in range(72)):
                if candidates and lane != candidates[-1][2]:
                    break  # the longest run-in that has any clear heading
                a = a_robot + (k + 1) // 2 * (math.pi / 36) * (1 if k % 2 else -1)
                _, width, mid = self.extent_along(fit, a)
                if width + GRASP_SLACK > _C["max_opening"]:
                    continue
                behind, _, _ = self.extent_along(aim, a)
                depth = min(_C["finger_length"] - 0.03, max(0.1, behind + 0.02))
                ux, uy = _unit(a)
                # On the line through the middle of the object's width, so that it passes
                # between the fingers without touching them (the centre stays in the grip).
                mid = max(-0.03, min(0.03, mid))
                fx, fy = cx - mid * uy, cy + mid * ux
                final = (fx - depth * ux, fy - depth * uy, _wrap(a))
                pre = (final[0] - lane * ux, final[1] - lane * uy, final[2])
                if self.world.navigation_segment_valid(self.state, pre, final, [aim, expect], 0.015):
                    candidates.append((pre, final, lane))
            if not candidates:
                raise ExpertFailed("no clear heading at which the object fits between the fingers")
            final = self.reach([(c[0], c[1]) for c in candidates], "pre-grasp")
            if final is None:
                return
            self.straight(final, step=0.05)
            if self._clause_done():
                return
            if self.gripper("close") and self.state.holding_index == expect and self.state.holding_lid == expect_lid:
                return
            if self._clause_done():
                return
            # Missed, or took the wrong thing: let go, back off, look again.
            self.release()
            self.do((-0.15, 0.0, 0.0, "keep"))
        raise ExpertFailed("the grasp kept missing")

    def put_down(self) -> None:
        """Carries what is held aside, behind the robot, and lets go there."""
        rx, ry, th = self.state.robot_pose
        goals = []
        for d in (0.5, 0.8):
            for k in range(12):
                a = th + math.pi + (k + 1) // 2 * (math.pi / 6) * (1 if k % 2 else -1)
                goals.append((rx + d * math.cos(a), ry + d * math.sin(a), _wrap(a + math.pi)))
        self.goto(goals, ignore=[])
        self.release()

    def take(self, x: int) -> None:
        """Ends holding object x itself: a lid in the way is taken off and put down first."""
        for _ in range(3):
            if self.state.holding_index == x and not self.state.holding_lid:
                return
            inside = self.state.inside_index(x)
            cup = inside if inside is not None else x
            if self.specs[cup]["shape"] == "cup" and self.state.lid(cup) == "on":
                self.grasp(cup, cup, expect_lid=True)
                if self._clause_done():
                    return
                self.put_down()
                if self._clause_done():
                    return
                continue
            self.grasp(cup, x, expect_lid=False)
            return
        raise ExpertFailed("could not get at the object")

    def _grab(self, x: int, dest, prep) -> None:
        self.take(x)

    def _open(self, x: int, dest, prep) -> None:
        if self.state.lid(x) != "on":
            raise ExpertFailed("open: the cup has no lid on")
        self.grasp(x, x, expect_lid=True)

    # -- moving things -----------------------------------------------------------------------
    def destinations(self, x: int, dest, prep, reach: float):
        """Where object x should go: points that move it by more than the oracle's set distance
        and, towards / away from `dest`, change its distance to it by more than that; best first
        (beside the destination, or straight away from it), then any direction that will do (a
        wall between the object and its destination is pushed along, not through)."""
        cx, cy = self.centre(x)
        need = _ORACLE["move_distance"] + 0.06
        out = []
        if dest is not None:
            yx, yy = self.centre(dest)
            a0 = math.atan2(cy - yy, cx - yx)
            d0 = math.hypot(cx - yx, cy - yy)
            if prep == "towards":
                d = self.radius(dest) + self.radius(x) + 0.12
                for k in range(9):
                    a = a0 + (k + 1) // 2 * (math.pi / 10) * (1 if k % 2 else -1)
                    out.append((yx + d * math.cos(a), yy + d * math.sin(a)))
        else:
            rx, ry, _ = self.state.robot_pose
            a0 = math.atan2(cy - ry, cx - rx)
        ideal = a0 + (math.pi if prep == "towards" else 0.0)
        for r in (reach, 0.7 * reach, 1.4 * reach, 0.5 * reach):
            for k in range(16):
                a = ideal + (k + 1) // 2 * (math.pi / 8) * (1 if k % 2 else -1)
                gx, gy = cx + r * math.cos(a), cy + r * math.sin(a)
                if dest is not None:
                    d1 = math.hypot(gx - yx, gy - yy)
                    if (d0 - d1 if prep == "towards" else d1 - d0) < need:
                        continue
                out.append((gx, gy))
        return out

    def _carry(self, x: int, dest, prep) -> None:
        self.take(x)
        if self._clause_done():
            return
        goals = []
        rx, ry, rth = self.state.robot_pose
        hx, hy = self.centre(x)
        # The held object's centre in the robot frame.
        c, s = math.cos(rth), math.sin(rth)
        lx, ly = c * (hx - rx) + s * (hy - ry), -s * (hx - rx) + c * (hy - ry)
        for gx, gy in self.destinations(x, dest, prep, 0.7):
            for k in range(8):
                th = rth + k * math.pi / 4
                c2, s2 = math.cos(th), math.sin(th)
                goals.append((gx - (c2 * lx - s2 * ly), gy - (s2 * lx + c2 * ly), _wrap(th)))
        self.goto(goals, ignore=[])
        if not self._clause_done():
            raise ExpertFailed("carried the object but the clause is not satisfied")

    def _push(self, x: int, dest, prep) -> None:
        self.let_go()
        for attempt in range(3):
            self.release()
            targets = self.destinations(x, dest, prep, 0.75)
            cx, cy = self.centre(x)
            plans = []
            for gx, gy in targets:
                a = math.atan2(gy - cy, gx - cx)
                behind, width, _ = self.extent_along(x, a)
                # Between the open fingers, pushed by the palm (caged); or wider than the robot
                # itself, pushed by both finger tips; or in between, by the closed finger tips.
                if width + 0.01 <= _C["max_opening"]:
                    back, grip = behind, "open"
                elif width >= _C["palm_width"] + 0.02:
                    back, grip = _C["finger_length"] + behind, "open"
                else:
                    back, grip = _C["finger_length"] + behind, "close"
                ux, uy = _unit(a)
                pre = (cx - (back + 0.25) * ux, cy - (back + 0.25) * uy, _wrap(a))
                end = (gx - back * ux, gy - back * uy, _wrap(a))
                if self.world.navigation_valid(self.state, pre, [], 0.02) and \
                        self.world.navigation_segment_valid(self.state, pre, end, [x], 0.02):
                    plans.append((pre, (gx, gy), grip))
            if not plans:
                raise ExpertFailed("no clear line to push the object along")
            chosen = self.reach([(p[0], p[1:]) for p in plans], "pre-push")
            if chosen is None:
                return
            (gx, gy), grip = chosen
            if grip == "close" and self.state.opening > _C["min_opening"] + 1e-9 and not self.gripper("close"):
                continue
            for _ in range(60):
                # Forward along the line from the object's centre to its goal, the robot's axis
                # kept through that centre, so the push stays straight as the object turns.
                cx, cy = self.centre(x)
                if math.hypot(gx - cx, gy - cy) < 0.05:
                    break
                a = math.atan2(gy - cy, gx - cx)
                ux, uy = _unit(a)
                rx, ry, rth = self.state.robot_pose
                t = (cx - rx) * ux + (cy - ry) * uy
                wx, wy = cx - t * ux - rx + 0.05 * ux, cy - t * uy - ry + 0.05 * uy
                d = math.hypot(wx, wy)
                if d > 0.1:
                    wx, wy = wx * 0.1 / d, wy * 0.1 / d
                turn = max(-0.3, min(0.3, _wrap(a - rth)))
                c, s = math.cos(rth), math.sin(rth)
                if not self.do((c * wx + s * wy, -s * wx + c * wy, turn, "keep")):
                    break
                if self._clause_done():
                    return
            self.do((-0.1, 0.0, 0.0, "keep"))
        raise ExpertFailed("the push did not get the object far enough")


def solve(episode: dict, world: _core.World | None = None, seed: int = 0, max_moves: int = MAX_MOVES) -> ExpertResult:
    """Runs the expert on `episode` (which must carry its `referents`)."""
    return Expert(episode, world, seed, max_moves).solve()
