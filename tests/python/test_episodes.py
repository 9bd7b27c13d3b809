"""Command-first episodes: referents unique, distractors present, splits as specified, seeded."""

import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import replay

import langrrt
from langrrt import _core
from langrrt.episodes.expert import MAX_MOVES, solve
from langrrt.episodes.maps import SPLITS
from langrrt.episodes.scenario import EPISODE_SPLITS, generate_episode
from langrrt.language import parse_sexpr


@pytest.mark.parametrize("split", list(EPISODE_SPLITS))
def test_referents_are_unique_under_the_command(split):
    for i in range(15):
        ep = generate_episode(split, 3, i)
        world = langrrt.World(ep["map"])
        tree = parse_sexpr(ep["tree"])
        oracle = _core.Oracle(world, ep["tree"])
        assert ep["concepts"] == tree.concepts and ep["sentences"] == len(tree.clauses)
        for clause, ref in zip(tree.clauses, ep["referents"]["clauses"]):
            assert oracle.resolve(str(clause.children[0])) == [ref["patient"]]
            if len(clause.children) > 1:
                assert oracle.resolve(str(clause.children[1].children[0])) == [ref["destination"]]
        assert not oracle.start(world.initial_state()).satisfied  # nothing is done before it starts


@pytest.mark.parametrize("split, lo, hi, sentences", [
    ("train", 2, 4, 1), ("test-2", 2, 2, 1), ("test-56", 5, 6, 1),
    ("seq-1", 2, 4, 1), ("seq-2", 4, 8, 2), ("seq-3", 6, 9, 3),
])
def test_splits_have_their_concepts_and_sentences(split, lo, hi, sentences):
    eps = [generate_episode(split, 4, i) for i in range(30)]
    assert all(lo <= e["concepts"] <= hi and e["sentences"] == sentences for e in eps)


def test_splits_have_their_maps():
    def eps(split):
        return [generate_episode(split, 5, i) for i in range(30)]
    for e in eps("train"):
        m = e["map"]
        assert m["obstacles"] == [] and m["door"] is None and len(m["objects"]) <= 5
        # No lids, but on the cup an "open" clause targets (else open could never be learnt).
        opened = {r["patient"] for r in e["referents"]["clauses"] if r["verb"] == "open"}
        assert all(o["lid"] is None or o["id"] in opened for o in m["objects"])
        assert all(o["inside"] is None for o in m["objects"])
    assert all(1 <= len(e["map"]["obstacles"]) <= 4 for e in eps("obstacles"))
    margin = SPLITS["door"].margin
    for e in eps("door"):  # the first patient lies outside the room, beyond the door's wall
        patient = e["map"]["objects"][e["referents"]["clauses"][0]["patient"]]
        assert e["map"]["door"] is not None and patient["pose"][0] > e["map"]["bounds"][2] - margin
    cuplid = eps("cuplid")
    inside = sum(1 for e in cuplid for r in e["referents"]["clauses"]
                 if e["map"]["objects"][r["patient"]]["inside"] is not None)
    assert inside >= 3  # targets hidden in lidded cups
    for e in eps("test"):
        for r in e["referents"]["clauses"]:
            if r["verb"] == "open":
                assert e["map"]["objects"][r["patient"]]["lid"] == "on"


def test_distractors_share_attributes_with_referents():
    shared = total = 0
    for i in range(40):
        ep = generate_episode("test", 6, i)
        objs = ep["map"]["objects"]
        for d in ep["distractors"]:
            total += 1
            if any(objs[d]["shape"] == objs[r]["shape"] or objs[d]["color"] == objs[r]["color"]
                   or objs[d]["size"] == objs[r]["size"] for r in ep["referents"]["noun_phrases"]):
                shared += 1
    assert total >= 30 and shared == total


def test_same_seed_same_episode_and_splits_differ():
    assert generate_episode("test-56", 1, 2) == generate_episode("test-56", 1, 2)
    assert generate_episode("test-56", 1, 2) != generate_episode("test-56", 1, 3)
    assert generate_episode("train", 1, 2)["tree"] != generate_episode("test-2", 1, 2)["tree"] or \
        generate_episode("train", 1, 2)["map"] != generate_episode("test-2", 1, 2)["map"]


def test_cli_test_56_episodes(tmp_path):
    out = tmp_path / "eps"
    r = subprocess.run([sys.executable, "-m", "langrrt", "maps", "--split", "test-56", "--count", "20", "--seed", "1",
                        "--out", str(out), "--quiet", "--verify-nodes", "0"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    files = sorted(out.iterdir())
    assert len(files) == 20
    for f in files:
        ep = json.loads(f.read_text())
        assert ep["concepts"] in (5, 6)
        oracle = _core.Oracle(langrrt.World(ep["map"]), ep["tree"])
        tree = parse_sexpr(ep["tree"])
        assert len(oracle.resolve(str(tree.children[0]))) == 1
        assert ep["command"] and isinstance(ep["referents"]["ids"], list)


def test_env_passes_the_gymnasium_checker():
    import gymnasium as gym
    from gymnasium.utils.env_checker import check_env

    import langrrt.env  # noqa: F401  (registers langrrt/Command-v0)

    env = gym.make("langrrt/Command-v0", split="test-2", render_mode="rgb_array")
    check_env(env.unwrapped)
    obs, info = env.reset(seed=11)
    assert obs["image"].shape == (64, 64, 3) and obs["image"].dtype == np.uint8
    assert isinstance(obs["mission"], str) and info["tree"]
    assert env.render().ndim == 3
    obs2, _ = env.reset(seed=11)
    assert obs2["mission"] == obs["mission"] and np.array_equal(obs2["image"], obs["image"])
    _, reward, terminated, truncated, step_info = env.step(np.zeros(4, np.float32))
    assert reward == 0.0 and not terminated and "valid_move" in step_info


def test_env_rewards_the_oracle():
    from conftest import obj, room

    from langrrt.env import CommandEnv

    ep = {"command": "touch the ball", "tree": "(touch ball)", "map": room(obj(0, "ball", 1.6, 2.0))}
    env = CommandEnv()
    env.reset(seed=0, options={"episode": ep})
    rewards = []
    for _ in range(10):  # straight ahead: the palm meets the ball after 0.51 m
        _, r, terminated, truncated, info = env.step(np.array([2 / 3, 0.0, 0.0, 0.0], np.float32))  # 0.1 m
        rewards.append(r)
        if terminated:
            break
    assert terminated and rewards[-1] == 1.0 and sum(rewards) == 1.0
    assert 5 <= len(rewards) <= 7


def test_verified_episodes_record_their_check_and_replay(tmp_path):
    """maps keeps an episode only if the expert carries it out; the check is in the file, and the
    expert's path, replayed through the physics, satisfies the oracle; in parallel."""
    out = tmp_path / "v"
    r = subprocess.run([sys.executable, "-m", "langrrt", "maps", "--split", "test-2", "--count", "4", "--seed", "3",
                        "--out", str(out), "--quiet", "--workers", "2"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    for f in sorted(out.iterdir()):
        ep = json.loads(f.read_text())
        v = ep["verified"]
        assert v["planner"] == "expert" and v["nodes"] == MAX_MOVES and 1 <= v["nodes_used"] <= MAX_MOVES
        world = langrrt.World(ep["map"])
        result = solve(ep, world, seed=v["seed"], max_moves=v["nodes"])
        assert result.success and len(result.moves) == v["nodes_used"]
        states = replay(world, result.moves)
        assert states == result.states
        assert _core.Oracle(world, ep["tree"]).judge(states)["satisfied"]


def test_demonstrations_are_shortened_and_reverified(tmp_path):
    out = tmp_path / "d"
    r = subprocess.run([sys.executable, "-m", "langrrt", "demos", "--split", "train", "--count", "3", "--seed", "4",
                        "--out", str(out), "--quiet"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    files = sorted(out.iterdir())
    assert len(files) == 3
    for f in files:
        demo = json.loads(f.read_text())
        ep = demo["episode"]
        world = langrrt.World(ep["map"])
        assert len(demo["moves"]) <= demo["planned_moves"] and len(demo["states"]) == len(demo["moves"]) + 1
        states = replay(world, demo["moves"])  # every move valid, and the states are what the physics gives
        assert [world.state_to_json(s) for s in states] == demo["states"]
        assert _core.Oracle(world, ep["tree"]).judge(states)["satisfied"]


def test_maps_and_eval_give_the_same_results_with_one_worker_or_two_and_in_fresh_processes(tmp_path):
    outs = {}
    for w in ("1", "2"):
        out = tmp_path / f"maps{w}"
        r = subprocess.run([sys.executable, "-m", "langrrt", "maps", "--split", "test-2", "--count", "3", "--seed", "8",
                            "--out", str(out), "--quiet", "--workers", w], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        outs[w] = {f.name: f.read_bytes() for f in out.iterdir()}
    assert outs["1"] == outs["2"] and len(outs["1"]) == 3
    evals = []
    for w in ("1", "2", "2"):  # the last: a second fresh process with two workers
        r = subprocess.run([sys.executable, "-m", "langrrt", "eval", "--experiment", "concepts", "--planners",
                            "ours,oracle", "--count", "2", "--seed", "8", "--workers", w, "--json"],
                           capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        evals.append(json.loads(r.stdout))
    assert evals[0] == evals[1] == evals[2]
