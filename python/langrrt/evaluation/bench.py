"""`langrrt bench`: the core's speed, each figure beside its baseline measured in the same run.

The workload: one test-split map with eight objects; 200 start states, half with the robot at a
random free pose, half with the robot facing a movable object 0.3-0.45 m away, so that the move
(0.1 m forward, a small random turn) pushes it and Box2D runs. Every loop runs on one core.
"""

from __future__ import annotations

import math
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

from .. import _core
from ..episodes.maps import generate_map

N_CASES = 200


def _machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}"


def bench_workload(seed: int = 0):
    """(map, world, states, moves) of the benchmark, a pure function of `seed`."""
    m = None
    for index in range(1000):
        cand = generate_map("test", seed, index)
        if len(cand["objects"]) == 8 and all(o["inside"] is None for o in cand["objects"]):
            m = cand
            break
    assert m is not None
    world = _core.World(m)
    rng = np.random.default_rng(seed)
    base = world.state_to_json(world.initial_state())
    xmin, ymin, xmax, ymax = world.bounds
    movable = [i for i, o in enumerate(m["objects"]) if o["shape"] not in ("house",)]
    states, moves = [], []
    while len(states) < N_CASES:
        if len(states) % 2 == 0:
            pose = [rng.uniform(xmin, xmax), rng.uniform(ymin, ymax), rng.uniform(-math.pi, math.pi)]
        else:
            o = m["objects"][int(rng.choice(movable))]
            a = rng.uniform(-math.pi, math.pi)
            d = rng.uniform(0.3, 0.45)
            pose = [o["pose"][0] - d * math.cos(a), o["pose"][1] - d * math.sin(a), a]
        st = dict(base, robot=dict(base["robot"], pose=[float(v) for v in pose]))
        try:
            s = world.state_from_json(st)
        except _core.InputError:
            continue  # overlaps something: draw again
        states.append(s)
        moves.append((0.1, 0.0, float(rng.uniform(-0.2, 0.2))))
    return m, world, states, moves


def _python_rate(fn, n: int, seconds: float) -> float:
    done, t0 = 0, time.perf_counter()
    while True:
        for i in range(n):
            fn(i)
        done += n
        elapsed = time.perf_counter() - t0
        if elapsed >= seconds:
            return done / elapsed


def run_bench(seconds: float = 1.0, quick: bool = False) -> dict:
    """Every figure of the benchmark, as a dict (what `langrrt bench --json` prints)."""
    from ..crosscheck.pybox2d_world import PyBox2DWorld

    if quick:
        seconds = min(seconds, 0.05)
    m, world, states, moves = bench_workload()
    push_states, push_moves = [], []
    for s, mv in zip(states, moves):
        n = world.extend(s, mv)
        if n is not None and not np.array_equal(n.object_poses, s.object_poses):
            push_states.append(s)
            push_moves.append(mv)
    pushed = len(push_states)

    ext = _core.bench_extensions(world, states, moves, seconds)
    ext_push = _core.bench_extensions(world, push_states, push_moves, seconds)
    pipe = _core.bench_node_pipeline(world, states, moves, seconds)
    obs = _core.bench_observations(world, states, seconds)

    py = PyBox2DWorld(m)
    py_states = [(s.robot_pose, s.opening, s.object_poses) for s in states]

    def py_ext(i):
        py.extend(py_states[i], moves[i])

    def py_pipe(i):
        nxt = py.extend(py_states[i], moves[i])
        py.observe(nxt if nxt is not None else py_states[i])

    py_ext_rate = _python_rate(py_ext, len(states), seconds)
    py_pipe_rate = _python_rate(py_pipe, len(states), seconds)
    planner = bench_planner(quick)
    scene = bench_scene(seconds, quick)
    cpp = bench_torchscript(quick)
    ranks = bench_ranks(seconds, quick)
    parsing = bench_parse(quick)
    scaling = bench_scaling(quick)
    return {**planner, **scene, **cpp, **ranks, **parsing, **({"scaling": scaling} if scaling else {}),
        "machine": _machine(),
        "workload": {"map_objects": len(m["objects"]), "cases": len(states), "cases_pushing": pushed,
                     "move": "0.1 m forward, turn uniform in [-0.2, 0.2] rad", "observation": "64x64 over 4 m",
                     "seconds_per_figure": seconds},
        "extensions_per_s": round(ext, 1),
        "python_box2d_extensions_per_s": round(py_ext_rate, 1),
        "extensions_ratio": round(ext / py_ext_rate, 2),
        "pushing_extensions_per_s": round(ext_push, 1),
        "node_pipeline_per_s": round(pipe, 1),
        "python_node_pipeline_per_s": round(py_pipe_rate, 1),
        "node_pipeline_ratio": round(pipe / py_pipe_rate, 2),
        "observations_per_s": round(obs, 1),
    }


#: The same command with three words outside the lexicon (shove, crimson, building) and without.
PARSE_UNKNOWN = "shove the crimson cube near the building"
PARSE_LEXICON = "push the red block near the house"


def bench_parse(quick: bool = False) -> dict:
    """`langrrt parse` as a user runs it, a fresh process each time, with three unknown words and
    with lexicon words only, interleaved; the WordNet index is made first, so it is its reading,
    not its one-time build, that is timed."""
    import subprocess
    import sys

    from ..language.index import index

    index()
    runs = 1 if quick else 3
    times = {PARSE_UNKNOWN: [], PARSE_LEXICON: []}
    for _ in range(runs):
        for text in times:
            t = time.perf_counter()
            subprocess.run([sys.executable, "-m", "langrrt", "parse", text], check=True, capture_output=True)
            times[text].append(time.perf_counter() - t)
    # The ratio is that of the two figures as printed, so a reader dividing them gets it too.
    unknown, lexicon = (round(float(np.median(times[k])), 3) for k in (PARSE_UNKNOWN, PARSE_LEXICON))
    return {"parse_unknown_s": unknown, "parse_lexicon_s": lexicon,
            "parse_ratio": round(unknown / lexicon, 2),
            "parse_workload": {"unknown": PARSE_UNKNOWN, "lexicon": PARSE_LEXICON, "runs": runs}}


class _TrivialGuide(_core.Guide):
    """The cheapest Python guide: a constant answer, to measure the trampoline's own cost."""

    ANSWER = (None, 0.0, 1.0, 0.0, None)

    def evaluate(self, queries):
        return [self.ANSWER] * len(queries)


def bench_planner(quick: bool = False) -> dict:
    """Planner figures: overhead against OMPL's RRT, RRT+Oracle nodes/s on test episodes, and the
    per-node cost of a Python guide."""
    from ..episodes.scenario import generate_episode
    from ..planning.plan import plan

    overhead_nodes = 1000 if quick else 5000
    lang, ompl = _core.bench_planner_overhead(overhead_nodes)
    eps = [generate_episode("test", 9, i) for i in range(3 if quick else 20)]
    nodes = total = 0.0
    for ep in eps:
        r = plan(ep, "oracle", nodes=500, seed=0)
        nodes += r.nodes
        total += r.seconds
    ep = eps[0]
    world = _core.World(ep["map"])
    n = 300 if quick else 2000
    # The same tree both ways (q = 1, confidence 0): the difference is the trampoline's cost.
    # Best of three each, since a shared machine adds noise of the same order.
    null_s = min(plan(ep, "rrt", nodes=n, seed=0, world=world).seconds for _ in range(3))
    guided_s = min(plan(ep, guide=_TrivialGuide(), nodes=n, seed=0, world=world).seconds for _ in range(3))
    return {
        "planner_overhead_vs_ompl_rrt": round(ompl / lang, 3),
        "planner_overhead_detail": {"nodes": overhead_nodes, "langrrt_nodes_per_s": round(lang),
                                    "ompl_rrt_nodes_per_s": round(ompl)},
        "oracle_nodes_per_s": round(nodes / total, 1),
        "python_guide_us_per_node": round(1e6 * (guided_s - null_s) / n, 2),
    }


def _shipped_net():
    """The shipped compositional model (its trained weights: what a user trains on from and plans
    with), or where none is installed a fresh network of the shipped recipe."""
    from ..models.loading import load_model
    from ..models.network import SceneNet
    from ..models.recipe import shipped_network
    from ..planning.plan import default_model

    try:
        return load_model(default_model("ours"))
    except (_core.InputError, OSError):
        return SceneNet(**shipped_network())


def bench_scene(seconds: float = 1.0, quick: bool = False) -> dict:
    """The scene-view figures (issue: grounding): the scene render, phase-1 training throughput on
    real demonstrations (two torch threads), and the network's cost per tree node in a 500-node
    plan of a six-word clause (one thread), for the shipped model and, beside it, the same
    network with the patch CNN the models before it had (freshly initialised: its cost is what is
    measured)."""
    import time

    import torch

    from ..episodes.files import write_demos
    from ..episodes.scenario import generate_episode
    from ..models.data import load_scene_demos
    from ..models.guide import SceneModelGuide
    from ..models.network import SceneNet
    from ..models.train import frames_loss, recurrent_loss

    m, world, states, _ = bench_workload()
    scene_obs = _core.bench_scene_views(world, states, seconds)
    count = 16 if quick else 64
    with tempfile.TemporaryDirectory() as tmp:
        write_demos("train", count, 7, tmp, progress=False, workers=1)
        sdemos = load_scene_demos(tmp)
    threads = torch.get_num_threads()
    torch.manual_seed(0)

    def rate(step, batches) -> float:
        # Steady state, as a training run sees it: one pass over the batches first (oneDNN builds
        # its convolution kernels per input shape on first sight).
        for b in batches:
            step(b)[0].backward()
        done, t0, k = 0, time.perf_counter(), 0
        while time.perf_counter() - t0 < (0.3 if quick else 4 * seconds) or done == 0:
            loss, n = step(batches[k % len(batches)])
            loss.backward()
            done, k = done + n, k + 1
        return done / (time.perf_counter() - t0)

    torch.set_num_threads(2)
    try:
        snet = _shipped_net().train()
        patch_net = SceneNet(snet.arch, snet.word_scene, "patch", snet.uses_fovea, snet.readout)
        sb = [sdemos[k:k + 16] for k in range(0, len(sdemos), 16)]
        frames = rate(lambda b: frames_loss(snet, b, 1.0), sb)
        recurrent = rate(lambda b: recurrent_loss(snet, b, 1, 1.0), [sdemos[:48]] if len(sdemos) >= 48 else [sdemos])
        patch_frames = rate(lambda b: frames_loss(patch_net, b, 1.0), sb)  # the same batches
        torch.set_num_threads(1)
        tree = "(grab (below (orange ball) (black triangle)))"
        ep = generate_episode("test-56", 11, 0)
        ep.update(command=None, tree=tree)  # this tree on that map (not its command's)
        w = _core.World(ep["map"])
        nodes = 100 if quick else 500
        with torch.no_grad():
            scene_times = _timed_plan(ep, SceneModelGuide(snet.eval(), tree, w), nodes, w)
            patch_times = _timed_plan(ep, SceneModelGuide(patch_net.eval(), tree, w), nodes, w)
    finally:
        torch.set_num_threads(threads)
    median = lambda ts: round(1000 * float(np.median(ts)), 3)  # noqa: E731
    return {
        "world_observations_per_s": round(scene_obs, 1),
        "train_steps_per_s": round(frames, 1),
        "train_recurrent_steps_per_s": round(recurrent, 1),
        "node_eval_ms": median(scene_times),
        "node_eval_ms_mean": round(1000 * float(np.mean(scene_times)), 3),
        "patch_train_steps_per_s": round(patch_frames, 1),
        "patch_node_eval_ms": median(patch_times),
        "patch_node_eval_ms_mean": round(1000 * float(np.mean(patch_times)), 3),
        "scene_workload": {"demonstrations": count, "clause": tree, "nodes": nodes,
                           "model": f"{snet.arch}, {snet.cnn_name} CNN, fovea {snet.uses_fovea}, {snet.readout} head"},
    }


def _rank_throughput(ranks, folder: str, seconds: float, threads: int = 1) -> float:
    """Frames-stage training steps (demonstrated moves) per second over all ranks, each rank on
    `threads` torch threads with its shard of every 16-demonstration batch (the real train_step)."""
    import torch

    from ..models.data import load_scene_demos
    from ..models.network import SceneNet
    from ..models.train import SceneTrainConfig, _optimiser, train_step

    torch.set_num_threads(threads)
    demos = load_scene_demos(folder)
    torch.manual_seed(0)
    net = SceneNet()
    cfg = SceneTrainConfig()
    opt = _optimiser(net, False, cfg.lr)
    batches = [demos[k:k + 16] for k in range(0, len(demos), 16)]
    for b in batches:  # warm up (oneDNN builds its kernels per input shape on first sight)
        train_step(net, opt, b, "frames", cfg, ranks)
    done, k, t0 = 0, 0, time.perf_counter()
    while not ranks.any(time.perf_counter() - t0 > seconds) or done == 0:
        done += train_step(net, opt, batches[k % len(batches)], "frames", cfg, ranks)[1]
        k += 1
    return done / (time.perf_counter() - t0)


def bench_ranks(seconds: float = 1.0, quick: bool = False) -> dict:
    """Training throughput on one rank and on two (gloo, one thread each: what `torchrun
    --nproc-per-node 2` runs), the same batches, side by side; and one rank on two threads (what
    `langrrt train` does by default on a two-core machine)."""

    from ..episodes.files import write_demos
    from ..models.distributed import spawn

    count = 16 if quick else 64
    with tempfile.TemporaryDirectory() as tmp:
        write_demos("train", count, 7, tmp, progress=False, workers=1)
        span = 0.3 if quick else 4 * seconds
        one = spawn(_rank_throughput, 1, tmp, span)
        two = spawn(_rank_throughput, 2, tmp, span)
        threaded = spawn(_rank_throughput, 1, tmp, span, 2)
    return {"train_steps_per_s_1_rank": round(one, 1), "train_steps_per_s_2_ranks": round(two, 1),
            "train_ranks_speedup": round(two / one, 2), "train_steps_per_s_1_rank_2_threads": round(threaded, 1),
            "ranks_workload": {"demonstrations": count, "batch": 16, "threads_per_rank": 1, "backend": "gloo"}}


#: The plan figures' episodes: the test split's episodes of this seed, the first PLAN_EPISODES of them.
PLAN_SEED, PLAN_EPISODES, PLAN_EPISODES_QUICK = 13, 12, 2


def plan_episodes(count: int) -> list[dict]:
    """The first `count` episodes the plan figures are measured on (test split, PLAN_SEED)."""
    from ..episodes.scenario import generate_episode

    return [generate_episode("test", PLAN_SEED, i) for i in range(count)]


def bench_torchscript(quick: bool = False) -> dict:
    """A 500-node plan with the default model through the C++ TorchScript guide (langrrt._torch,
    what langrrt-plan runs) against the Python guide, on the same episodes and one core: seconds
    per plan (median, mean, most) and the ratio of the medians. Empty if the export or _torch is missing."""
    import torch

    from ..models.export import fresh_export
    from ..planning.plan import default_model, plan, torch_available

    try:
        model = default_model("ours")
    except _core.InputError:
        return {}
    if not torch_available() or fresh_export(model) is None:
        return {}
    eps = plan_episodes(PLAN_EPISODES_QUICK if quick else PLAN_EPISODES)
    nodes = 100 if quick else 500
    threads = torch.get_num_threads()
    times: dict[str, list[float]] = {"torchscript": [], "python": [], "oracle": []}
    try:
        torch.set_num_threads(1)
        for ep in eps:
            world = _core.World(ep["map"])
            for path in ("torchscript", "python"):  # the whole plan, guide construction and scene features included
                t0 = time.perf_counter()
                r = plan(ep, "ours", nodes=nodes, seed=0, world=world, guide_path=path)
                times[path].append(time.perf_counter() - t0)
                assert r.guide == path
            t0 = time.perf_counter()
            plan(ep, "oracle", nodes=nodes, seed=0, world=world)  # the same build's baseline, in the same run
            times["oracle"].append(time.perf_counter() - t0)
    finally:
        torch.set_num_threads(threads)
    med = {k: float(np.median(v)) for k, v in times.items()}
    return {"plan_cpp_s": round(med["torchscript"], 4), "plan_python_s": round(med["python"], 4),
            "plan_cpp_speedup": round(med["python"] / med["torchscript"], 2),
            "plan_cpp_s_mean": round(float(np.mean(times["torchscript"])), 4),
            "plan_cpp_s_max": round(float(np.max(times["torchscript"])), 4),
            "plan_oracle_s": round(med["oracle"], 4), "plan_oracle_s_max": round(float(np.max(times["oracle"])), 4),
            "plan_workload": {"episodes": len(eps), "split": "test", "seed": PLAN_SEED, "nodes": nodes, "threads": 1}}


#: Tree sizes at which `bench_scaling` times a node and weighs the process (quick: the test's).
SCALING_NODES, SCALING_NODES_QUICK = (500, 2000, 8000), (50, 200)
#: One-node runs whose median is the start-up figure (quick: the test's), each after a run of
#: `langrrt-plan --help`, whose median is libtorch's own initialisation in the same minutes.
STARTUP_RUNS, STARTUP_RUNS_QUICK = 9, 3
#: Runs at each tree size whose median time a node is (quick: the test's): one 8,000-node plan on a
#: shared host varied by a third from run to run.
SCALING_RUNS, SCALING_RUNS_QUICK = 3, 1
#: What `bench_scaling` runs langrrt-plan as: the shipped model's guide, and the two baselines.
SCALING_PLANNERS = ("model", "oracle", "rrt")


def plan_executable() -> str | None:
    """The langrrt-plan binary beside this Python (the venv's), or on PATH; None if not built."""
    import shutil
    import sys

    exe = Path(sys.executable).with_name("langrrt-plan")
    return str(exe) if exe.exists() else shutil.which("langrrt-plan")


def plan_process(exe: str, args: list[str]) -> tuple[dict, float, float]:
    """langrrt-plan run once: (its JSON line, wall seconds, its peak resident memory in MB, as it
    reports it: a child's rusage would count the memory of this process it was forked from)."""
    import json
    import subprocess

    t0 = time.perf_counter()
    r = subprocess.run([exe, *args, "--json"], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise RuntimeError(f"langrrt-plan {' '.join(args)}: {r.stderr.strip()}")
    out = json.loads(r.stdout)
    return out, wall, float(out["peak_memory_mb"])


def help_wall(exe: str) -> float:
    """The wall seconds of `langrrt-plan --help`: the binary with nothing loaded, so libtorch's own
    initialisation (its static initialisers, its operator registry) and the process's start and exit."""
    import subprocess

    t0 = time.perf_counter()
    subprocess.run([exe, "--help"], capture_output=True, check=True)
    return time.perf_counter() - t0


def bench_scaling(quick: bool = False) -> dict:
    """langrrt-plan (C++, one thread) on one test episode at growing tree sizes, the shipped
    model's guide beside plain RRT and RRT+Oracle in the same run: milliseconds per node (the
    planner's own clock over the nodes, the median of SCALING_RUNS plans), the process's peak memory, and the start-up to the first
    node (a one-node plan's wall time: loading, the episode, the guide's first scene features),
    beside libtorch's own initialisation (`langrrt-plan --help`, interleaved with them) and what
    the project adds to it (the difference of the two medians).
    Empty if langrrt-plan or the export is missing."""
    import json

    from ..models.export import fresh_export
    from ..planning.plan import default_model

    exe = plan_executable()
    try:
        model = default_model("ours")
    except _core.InputError:
        return {}
    if exe is None or fresh_export(model) is None:
        return {}
    sizes = SCALING_NODES_QUICK if quick else SCALING_NODES
    with tempfile.TemporaryDirectory() as tmp:
        ep = Path(tmp) / "episode.json"
        ep.write_text(json.dumps(plan_episodes(1)[0]))
        out: dict = {"nodes": list(sizes), "episode": {"split": "test", "seed": PLAN_SEED, "index": 0}}
        for planner in SCALING_PLANNERS:
            how = ["--model", model] if planner == "model" else ["--planner", planner]
            per_node, memory = [], []
            for n in sizes:
                plans = [plan_process(exe, ["--episode", str(ep), "--nodes", str(n), "--seed", "1", *how])
                         for _ in range(SCALING_RUNS_QUICK if quick else SCALING_RUNS)]
                times = sorted(1e3 * r["seconds"] / max(r["nodes"], 1) for r, _, _ in plans)
                per_node.append(round(times[len(times) // 2], 4))
                memory.append(round(max(mb for _, _, mb in plans), 1))
            # The median of STARTUP_RUNS one-node runs: a process start on a shared host varies by a
            # tenth of a second from run to run; each beside a --help run, so that the two medians
            # come from the same minutes.
            runs = STARTUP_RUNS_QUICK if quick else STARTUP_RUNS
            helps, starts = [], []
            for _ in range(runs):
                helps.append(help_wall(exe))
                starts.append(plan_process(exe, ["--episode", str(ep), "--nodes", "1", *how])[1])
            start, libtorch = float(np.median(starts)), float(np.median(helps))
            out[planner] = {"ms_per_node": per_node, "peak_mb": memory, "startup_s": round(start, 4),
                            "libtorch_startup_s": round(libtorch, 4), "own_startup_s": round(start - libtorch, 4)}
    return out


def _timed_plan(ep: dict, guide, nodes: int, world) -> list[float]:
    """Plan with `guide`, timing each of its evaluations (one per tree node): seconds per node."""
    from ..planning.plan import plan

    times: list[float] = []

    class Timed(_core.Guide):
        def __init__(self):
            super().__init__()
            self.needs_observation = guide.needs_observation

        def evaluate(self, queries):
            t0 = time.perf_counter()
            out = guide.evaluate(queries)
            times.append(time.perf_counter() - t0)
            return out

    plan(ep, guide=Timed(), nodes=nodes, seed=0, world=world)
    return times


def format_bench(r: dict) -> str:
    w = r["workload"]
    lines = [
        f"machine: {r['machine']}",
        f"workload: {w['cases']} states on a {w['map_objects']}-object test map, {w['cases_pushing']} of them pushing; "
        f"move {w['move']}",
        f"extensions/s       {r['extensions_per_s']:>12,.0f}   python box2d {r['python_box2d_extensions_per_s']:>10,.0f}"
        f"   x{r['extensions_ratio']}",
        f"  of which pushing {r['pushing_extensions_per_s']:>12,.0f}   (only the moves where Box2D runs)",
        f"node pipeline/s    {r['node_pipeline_per_s']:>12,.0f}   python+pillow {r['python_node_pipeline_per_s']:>9,.0f}"
        f"   x{r['node_pipeline_ratio']}",
        f"observations/s     {r['observations_per_s']:>12,.0f}   ({w['observation']})",
        f"planner overhead   {r['planner_overhead_vs_ompl_rrt']:>12.2f}x  LangRRT's time per node over ompl::geometric::RRT's "
        f"({r['planner_overhead_detail']['nodes']} nodes, no physics)",
        f"RRT+Oracle nodes/s {r['oracle_nodes_per_s']:>12,.0f}   (test episodes, 500 nodes, physics and oracle included)",
        f"Python guide       {r['python_guide_us_per_node']:>12.2f} us per node over the null guide",
        f"scene views/s      {r['world_observations_per_s']:>12,.0f}   (256x256, the whole map at 20 px/m)",
        f"scene training     {r['train_steps_per_s']:>12,.0f}   real demonstration steps/s, frames (recurrent: "
        f"{r['train_recurrent_steps_per_s']:,.0f})",
        f"node evaluation    {r['node_eval_ms']:>12.3f} ms per node (median; mean {r['node_eval_ms_mean']:.3f}), scene network "
        f"({r['scene_workload']['nodes']} nodes, six-word clause, one torch thread)",
        f"  the patch CNN    {r['patch_node_eval_ms']:>12.3f} ms per node (mean {r['patch_node_eval_ms_mean']:.3f}); training "
        f"{r['patch_train_steps_per_s']:,.0f} steps/s   (the models before: the shipped model is "
        f"{r['scene_workload']['model']})",
    ]
    if "parse_ratio" in r:
        lines.append(f"langrrt parse      {r['parse_unknown_s']:>12.3f} s with three unknown words, {r['parse_lexicon_s']:.3f} s "
                     f"with lexicon words   x{r['parse_ratio']}   (a fresh process each, median of "
                     f"{r['parse_workload']['runs']}: '{r['parse_workload']['unknown']}')")
    if "train_steps_per_s_2_ranks" in r:
        lines.append(f"training, ranks    {r['train_steps_per_s_2_ranks']:>12,.0f}   steps/s on two gloo ranks (torchrun), "
                     f"one rank {r['train_steps_per_s_1_rank']:,.0f}   x{r['train_ranks_speedup']}   (one thread a rank; "
                     f"one rank on two threads {r['train_steps_per_s_1_rank_2_threads']:,.0f})")
    if "plan_cpp_s" in r:
        w = r["plan_workload"]
        lines.append(f"500-node plan      {r['plan_cpp_s']:>12.3f} s median, C++ TorchScript guide (mean {r['plan_cpp_s_mean']:.3f}, "
                     f"most {r['plan_cpp_s_max']:.3f}); Python guide {r['plan_python_s']:.3f} s   x{r['plan_cpp_speedup']}"
                     f"   ({w['episodes']} {w['split']} episodes, seed {w['seed']}, {w['nodes']} nodes, one thread)")
        lines.append(f"  RRT+Oracle       {r['plan_oracle_s']:>12.3f} s median (most {r['plan_oracle_s_max']:.3f}) on the same "
                     f"episodes   x{r['plan_cpp_s'] / max(r['plan_oracle_s'], 1e-9):.1f} is the model's cost")
    if "scaling" in r:
        sc = r["scaling"]
        sizes = ", ".join(f"{n:,}" for n in sc["nodes"])
        lines.append(f"langrrt-plan at {sizes} nodes (test seed {sc['episode']['seed']} episode {sc['episode']['index']}, "
                     "one thread): ms per node | peak MB | start-up to the first node = libtorch's initialisation "
                     "(langrrt-plan --help) + the project's own")
        for planner, label in (("model", "shipped model"), ("oracle", "RRT+Oracle"), ("rrt", "plain RRT")):
            x = sc[planner]
            growth = x["ms_per_node"][-1] / max(x["ms_per_node"][0], 1e-9)
            lines.append(f"  {label:<16} {' '.join(f'{v:.3f}' for v in x['ms_per_node'])} ms (x{growth:.2f} from the first) | "
                         f"{' '.join(f'{v:.0f}' for v in x['peak_mb'])} MB | {x['startup_s']:.3f} s = "
                         f"{x['libtorch_startup_s']:.3f} + {x['own_startup_s']:.3f} s "
                         f"(x{x['own_startup_s'] / max(x['libtorch_startup_s'], 1e-9):.2f} of libtorch's)")
    return "\n".join(lines)
