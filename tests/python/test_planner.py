"""LangRRT: determinism, termination, RRT's selection, RRT+Oracle, Python guides, seq, errors."""

import json
import math
import subprocess
import sys
import time

import numpy as np
import pytest
from conftest import obj, room

import langrrt
from langrrt import _core

OPEN = room(bounds=[0, 0, 6, 6], walls=[], robot={"pose": [3.0, 3.0, 0.0], "opening": 0.34, "holding": None})


def episode(*objects, tree, **fields):
    return {"command": None, "tree": tree, "map": room(*objects, **fields)}


def voronoi_shares(poses, n=200_000, seed=0):
    """Each node's Voronoi share, by Monte Carlo under the planner's metric (0.2 m per radian)."""
    rng = np.random.default_rng(seed)
    xs, ys, ts = rng.uniform(0, 6, n), rng.uniform(0, 6, n), rng.uniform(-math.pi, math.pi, n)
    d = (np.hypot(xs[:, None] - poses[None, :, 0], ys[:, None] - poses[None, :, 1])
         + 0.2 * np.abs(np.angle(np.exp(1j * (ts[:, None] - poses[None, :, 2])))))
    return np.bincount(d.argmin(1), minlength=len(poses)) / n


EASY = episode(obj(0, "ball", 2.2, 2.0, color="red"), obj(1, "block", 3.0, 3.0, color="blue"), tree="(approach (red ball))")


def test_same_seed_same_tree_and_path_other_seed_other_tree():
    a = langrrt.plan(EASY, "oracle", nodes=300, seed=4)
    b = langrrt.plan(EASY, "oracle", nodes=300, seed=4)
    c = langrrt.plan(EASY, "oracle", nodes=300, seed=5)
    assert a.tree == b.tree and a.path == b.path and a.moves == b.moves
    assert a.tree != c.tree


def test_node_budget_and_time_limit_are_honoured():
    r = langrrt.plan(EASY, "rrt", nodes=250, seed=0)
    assert r.nodes == 250 and r.success is False and r.stopped_by == "nodes"
    r = langrrt.plan(EASY, "rrt", nodes=1_000_000, seed=0, seconds=0.2)
    assert r.nodes < 1_000_000 and r.stopped_by == "seconds"


def test_rrt_oracle_solves_an_easy_episode_and_the_verdict_agrees_with_judge():
    r = langrrt.plan(EASY, "oracle", nodes=500, seed=0)
    assert r.success and r.stop_prob == 1.0 and r.reason == ""
    world = langrrt.World(EASY["map"])
    assert _core.Oracle(world, EASY["tree"]).judge(r.states)["satisfied"]
    # The path replays move by move from the start to the same states.
    s = world.initial_state()
    for move, expected in zip(r.moves, r.states[1:]):
        s = world.extend(s, tuple(move))
        assert s == expected


def test_the_tree_reports_when_it_first_held_a_completing_node():
    # Plain RRT never stops, but its tree reaches the red ball: the first node that completes the
    # command is the first whose root path the oracle accepts.
    r = langrrt.plan(EASY, "rrt", nodes=400, seed=0)
    assert r.success is False and r.first_success_nodes is not None and 1 < r.first_success_nodes <= 400
    # RRT+Oracle grows the same tree until that node: it returns at the same count.
    o = langrrt.plan(EASY, "oracle", nodes=400, seed=0)
    assert o.success and o.first_success_nodes == r.first_success_nodes
    # Nothing completes an impossible command; a command the start already completes is node 1.
    assert langrrt.plan(episode(obj(0, "house", 2.0, 2.0, color="red"), tree="(grab (red house))"), "rrt",
                        nodes=100, seed=0).first_success_nodes is None
    near = episode(obj(0, "ball", 1.5, 2.0, color="red"), tree="(approach (red ball))")
    assert langrrt.plan(near, "rrt", nodes=20, seed=0).first_success_nodes == 1
    assert langrrt.plan({"tree": "", "map": OPEN}, "rrt", nodes=20, seed=0).first_success_nodes is None


def test_success_at_smaller_budgets_is_what_smaller_runs_return():
    # One run at the largest budget tells what each smaller run would have returned: the tree grows
    # the same way up to there. A guide with an uneven stop probability makes the returned node
    # move as the tree grows.
    class Uneven(langrrt.Guide):
        def evaluate(self, queries):
            out = []
            for parent, _, move, _, state in queries:
                x, y, _ = state.robot_pose
                out.append((None, 0.5 + 0.5 * math.sin(3 * x) * math.cos(2 * y), 1.0, 0.0, None))
            return out

    budgets = [1, 20, 60, 150, 300]
    for how in ("oracle", Uneven()):
        kw = {"guide": how} if not isinstance(how, str) else {"planner": how}
        big = langrrt.plan(EASY, nodes=300, seed=3, budgets=budgets, **kw)
        alone = [langrrt.plan(EASY, nodes=b, seed=3, **kw).success for b in budgets]
        assert big.success_at == alone and big.success_at[-1] == big.success
    o = langrrt.plan(EASY, "oracle", nodes=300, seed=3, budgets=budgets)
    assert o.success_at == [o.first_success_nodes is not None and o.first_success_nodes <= b for b in budgets]


def test_rrt_oracle_is_honest_on_an_impossible_episode():
    # A house cannot be grabbed: no plan satisfies the command.
    ep = episode(obj(0, "house", 2.0, 2.0, color="red"), tree="(grab (red house))")
    r = langrrt.plan(ep, "oracle", nodes=300, seed=0)
    assert r.success is False and r.stop_prob == 0.0 and "not held" in r.reason


def test_with_q_one_selection_follows_the_voronoi_shares():
    ep = {"tree": "", "map": OPEN}
    r = _core.plan(langrrt.World(OPEN), "", "rrt", 12, 3, None, {}, 20_000)
    poses = np.array(r["node_poses"])
    counts = np.array(r["selection_counts"])
    shares = voronoi_shares(poses)
    freq = counts / counts.sum()
    assert np.abs(freq - shares).max() < 0.02, (freq, shares)
    del ep


class Eastward(langrrt.Guide):
    """Proposes 0.15 m east in the robot frame with full confidence; counts its calls."""

    def __init__(self, confidence=1.0):
        super().__init__()
        self.calls = 0
        self.confidence = confidence

    def evaluate(self, queries):
        self.calls += len(queries)
        out = []
        for parent, obs, move, clause, state in queries:
            th = state.robot_pose[2]
            mean = (0.15 * math.cos(th), -0.15 * math.sin(th), -max(-0.6, min(0.6, th)))
            out.append((None, 0.0, 1.0, self.confidence, (mean, (0.01, 0.01, 0.01), (1, 0, 0))))
        return out


def test_a_python_guide_visibly_biases_the_tree():
    ep = {"tree": "", "map": OPEN}
    guided = langrrt.plan(ep, guide=Eastward(), nodes=200, seed=1)
    plain = langrrt.plan(ep, "rrt", nodes=200, seed=1)
    mean_dx = lambda r: np.mean([e[2] - e[0] for e in r.tree])
    assert mean_dx(guided) > 0.1 and abs(mean_dx(plain)) < 0.05


def test_python_guide_states_are_passed_down_the_branch():
    class Depth(langrrt.Guide):
        def evaluate(self, queries):
            return [((0 if parent is None else parent + 1), 0.0, 1.0, 0.0, None) for parent, *_ in queries]

    class Recorder(langrrt.Guide):
        def __init__(self):
            super().__init__()
            self.depths = []

        def evaluate(self, queries):
            out = []
            for parent, *_ in queries:
                depth = 0 if parent is None else parent + 1
                self.depths.append(depth)
                out.append((depth, 1.0 if depth == 5 else 0.0, 1.0, 0.0, None))
            return out

    rec = Recorder()
    r = langrrt.plan({"tree": "", "map": OPEN}, guide=rec, nodes=100, seed=0)
    assert max(rec.depths) >= 5 and r.stop_prob == 1.0 and len(r.moves) == 5  # the path to a depth-5 node
    assert Depth  # a guide may also be defined without __init__


def test_the_start_is_returned_only_when_it_completes_the_command():
    class RatesTheStart(langrrt.Guide):
        """Stop probability `root` at the start, 0.2 at depth 3, 0.1 elsewhere."""

        def __init__(self, root):
            super().__init__()
            self.root = root

        def evaluate(self, queries):
            out = []
            for parent, *_ in queries:
                depth = 0 if parent is None else parent + 1
                out.append((depth, self.root if depth == 0 else (0.2 if depth == 3 else 0.1), 1.0, 0.0, None))
            return out

    low = langrrt.plan({"tree": "", "map": OPEN}, guide=RatesTheStart(0.4), nodes=60, seed=0)
    assert low.stop_prob == 0.2 and len(low.moves) == 3  # not the empty path to the start
    done = langrrt.plan({"tree": "", "map": OPEN}, guide=RatesTheStart(0.9), nodes=60, seed=0)
    assert done.stop_prob == 0.9 and done.moves == []  # the start already completes it


def test_observations_reach_a_guide_that_asks_for_them():
    class Looks(langrrt.Guide):
        def __init__(self):
            super().__init__()
            self.needs_observation = True
            self.shapes = set()

        def evaluate(self, queries):
            for _, obs, *_ in queries:
                self.shapes.add(None if obs is None else (obs.shape, str(obs.dtype)))
            return [(None, 0.0, 1.0, 0.0, None)] * len(queries)

    g = Looks()
    langrrt.plan({"tree": "", "map": OPEN}, guide=g, nodes=20, seed=0)
    assert g.shapes == {((64, 64, 3), "uint8")}


def test_seq_clauses_advance_along_the_branch():
    ep = episode(obj(0, "ball", 2.0, 2.0, color="red"), obj(1, "cup", 3.2, 3.2, color="blue"),
                 tree="(seq (approach (red ball)) (approach (blue cup)))")
    r = _core.plan(langrrt.World(ep["map"]), ep["tree"], "oracle", 800, 0)
    assert r["success"] and r["clause"] == 1
    world = langrrt.World(ep["map"])
    v = _core.Oracle(world, ep["tree"]).judge(list(r["states"]))
    assert v["satisfied"] and v["clause"] == 2


@pytest.mark.parametrize("kwargs, message", [
    ({"planner": "astar"}, "unknown planner 'astar'"),
    ({"nodes": 0}, "nodes: expected 1 to 1000000"),
    ({"wobble": 3}, "unknown parameter 'wobble'"),
    # One budget: the OMPL parameter would silently replace `nodes` (it built 40 nodes of 500).
    ({"nodes": 500, "max_nodes": 40}, "planner: max_nodes: the node budget is nodes"),
])
def test_bad_planner_arguments_are_input_errors(kwargs, message):
    with pytest.raises(langrrt.InputError) as err:
        langrrt.plan(EASY, **kwargs)
    assert message in str(err.value)


def test_a_guide_that_answers_badly_is_an_input_error():
    class Bad(langrrt.Guide):
        def evaluate(self, queries):
            return [("state only",)] * len(queries)

    with pytest.raises(langrrt.InputError, match="each answer must be"):
        langrrt.plan({"tree": "", "map": OPEN}, guide=Bad(), nodes=10)


_GOOD = (0.1, 1.0, 0.5, ((0.1, 0.0, 0.0), (0.05, 0.05, 0.1), (0.8, 0.1, 0.1)))


def _answer(**change):
    stop, q, conf, (mean, std, grip) = _GOOD
    parts = {"stop": stop, "q": q, "conf": conf, "mean": mean, "std": std, "grip": grip} | change
    return (None, parts["stop"], parts["q"], parts["conf"], (parts["mean"], parts["std"], parts["grip"]))


@pytest.mark.parametrize("answer, message", [
    (_answer(stop=float("nan")), "stop must be a probability in [0, 1], got nan"),
    (_answer(stop=1.5), "stop must be a probability in [0, 1], got 1.5"),
    (_answer(conf=-0.1), "confidence must be a probability in [0, 1]"),
    (_answer(q=-1.0), "likelihood must be a finite number >= 0, got -1"),
    (_answer(q=float("inf")), "likelihood must be a finite number >= 0, got inf"),
    (_answer(mean=(0.1, float("nan"), 0.0)), "proposal mean[lateral] must be finite"),
    (_answer(std=(0.1, 0.1, -1.0)), "proposal stddev[turn] must be a finite number >= 0"),
    (_answer(grip=(0.0, 0.0, 0.0)), "proposal gripper must be chances with a positive sum"),
    (_answer(grip=(float("inf"), 0.0, 0.0)), "proposal gripper[keep] must be a finite chance >= 0"),
    (_answer(mean=(0.1, 0.2)), "proposal must be (mean[3], stddev[3], gripper[3])"),
    (_answer(stop="high"), "stop must be a number, got str"),
])
def test_a_guide_with_an_answer_out_of_range_is_an_error_naming_the_field(answer, message):
    class Bad(langrrt.Guide):
        def __init__(self):
            super().__init__()
            self.calls = 0

        def evaluate(self, queries):
            self.calls += 1  # the root is fine: the bad answer comes later, mid-tree
            return [answer if self.calls > 3 else _answer() for _ in queries]

    with pytest.raises(langrrt.InputError) as err:
        langrrt.plan({"tree": "", "map": OPEN}, guide=Bad(), nodes=50)
    assert message in str(err.value)


def test_a_guide_that_raises_or_miscounts_stops_the_plan_with_its_own_error():
    class Raises(langrrt.Guide):
        def evaluate(self, queries):
            raise RuntimeError("the guide's own failure")

    class Miscounts(langrrt.Guide):
        def evaluate(self, queries):
            return [_answer()] * (len(queries) + 1)

    with pytest.raises(RuntimeError, match="the guide's own failure"):
        langrrt.plan({"tree": "", "map": OPEN}, guide=Raises(), nodes=20)
    with pytest.raises(langrrt.InputError, match="evaluate returned 2 answers for 1 queries"):
        langrrt.plan({"tree": "", "map": OPEN}, guide=Miscounts(), nodes=20)
    r = langrrt.plan({"tree": "", "map": OPEN}, guide=None, planner="rrt", nodes=20)  # the planner is fine after
    assert r.nodes == 20


def test_the_time_limit_is_honoured_within_one_guide_call():
    class Slow(langrrt.Guide):
        calls = 0

        def evaluate(self, queries):
            Slow.calls += 1
            time.sleep(0.02)
            return [_answer(conf=0.0)] * len(queries)

    r = langrrt.plan({"tree": "", "map": OPEN}, guide=Slow(), nodes=100000, seconds=0.2)
    # Each call sleeps at least 0.02 s, so a planner that checks the limit between calls makes at most
    # 0.2 / 0.02 of them and one more (counted, not timed: a busy machine only makes it fewer).
    assert r.nodes < 100 and 1 <= Slow.calls <= 11 and r.stopped_by == "seconds"


def test_cli_plan_json_agrees_with_judge(tmp_path):
    ep_path = tmp_path / "ep.json"
    ep_path.write_text(json.dumps(EASY))
    out, png = tmp_path / "r.json", tmp_path / "r.png"
    r = subprocess.run([sys.executable, "-m", "langrrt", "plan", "--episode", str(ep_path), "--planner", "oracle",
                        "--nodes", "500", "--seed", "0", "--json", "--out", str(out), "--render", str(png)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout)
    assert res == json.loads(out.read_text()) and png.exists()
    world = langrrt.World(EASY["map"])
    states = [world.initial_state()]
    for m in res["moves"]:
        states.append(world.extend(states[-1], tuple(m)))
    assert _core.Oracle(world, EASY["tree"]).judge(states)["satisfied"] == res["success"] is True
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"map": EASY["map"]}))
    r = subprocess.run([sys.executable, "-m", "langrrt", "plan", "--episode", str(bad)], capture_output=True, text=True)
    assert r.returncode == 2 and "needs an episode with a command" in r.stderr


def test_selection_weights_nodes_by_their_likelihood():
    """With q = 3 east of x = 3 and 1 west of it, the east nodes are picked about three times as
    often as their Voronoi share says (importance resampling of K = 8 samples: approximately)."""

    class EastHeavy(langrrt.Guide):
        def evaluate(self, queries):
            return [(None, 0.0, 3.0 if state.robot_pose[0] > 3.0 else 1.0, 0.0, None) for *_, state in queries]

    world = langrrt.World(OPEN)
    r = _core.plan(world, "", EastHeavy(), 40, 2, None, {"voronoi_samples": 32}, 40_000)
    poses = np.array(r["node_poses"])
    counts = np.array(r["selection_counts"], float)
    v = voronoi_shares(poses, 100_000, 1)
    q = np.where(poses[:, 0] > 3.0, 3.0, 1.0)
    expected = v * q / (v * q).sum()
    east = poses[:, 0] > 3.0
    assert 0.05 < expected[east].sum() < 0.95  # both groups matter
    assert abs(counts[east].sum() / counts.sum() - expected[east].sum()) < 0.05


@pytest.mark.parametrize("split", ["train", "test-2", "test-56", "obstacles", "cuplid", "door", "seq-1", "seq-2", "seq-3"])
def test_plan_works_on_every_split_and_agrees_with_judge(split):
    from langrrt.episodes.scenario import generate_episode

    ep = generate_episode(split, 8, 0)
    world = langrrt.World(ep["map"])
    r = langrrt.plan(ep, "oracle", nodes=500, seed=0, world=world)
    states = [world.initial_state()]
    for m in r.moves:
        states.append(world.extend(states[-1], tuple(m)))
    assert states == list(r.states)
    assert _core.Oracle(world, ep["tree"]).judge(states)["satisfied"] == r.success


def test_a_plan_of_100000_nodes_with_the_null_guide_stays_within_2_kb_a_node():
    code = """
import resource
import langrrt
from langrrt.episodes.scenario import generate_episode
ep = generate_episode("test", 9, 3)
w = langrrt.World(ep["map"])
langrrt.plan(ep, "rrt", nodes=100, world=w)
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
r = langrrt.plan(ep, "rrt", nodes=100000, world=w)
print(r.nodes, (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - base) * 1024 / r.nodes)
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    nodes, per_node = r.stdout.split()
    assert int(nodes) == 100000 and float(per_node) < 2048  # measured: about 990 bytes (docs/design.md §5)
