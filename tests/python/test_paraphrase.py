"""The paraphrase experiment's rewordings: not the generator's text, mostly parsed back by the parser,
and a run of `langrrt eval` that resumes without planning finished episodes again."""

import json
import subprocess
import sys

import numpy as np

from langrrt.episodes.scenario import generate_episode
from langrrt.evaluation.tables import reworded
from langrrt.language.grammar import command_text
from langrrt.language.paraphrase import paraphrase
from langrrt.language.tree import parse_sexpr


def test_rewordings_differ_from_the_generators_text_and_mostly_parse_back():
    trees = [generate_episode("test", 41, i)["tree"] for i in range(120)]
    rng = np.random.default_rng(3)
    texts = [paraphrase(parse_sexpr(t), rng) for t in trees]
    assert sum(x != command_text(parse_sexpr(t)) for x, t in zip(texts, trees)) >= 110
    assert len(set(texts)) == len(texts)
    got = [reworded(t, 41, i) for i, t in enumerate(trees)]
    exact = np.mean([g["exact"] for g in got])
    alike = np.mean([g["equivalent"] for g in got])
    assert 0.6 <= exact <= alike and alike >= 0.95  # most parse back to the true tree, nearly all to one alike
    assert got == [reworded(t, 41, i) for i, t in enumerate(trees)]  # seeded: the same rewording every run
    seq = paraphrase(parse_sexpr("(seq (grab ball) (leave cart))"), np.random.default_rng(0))
    assert len(seq.split()) >= 4


def _eval(tmp_path, count):
    return subprocess.run([sys.executable, "-m", "langrrt", "eval", "--experiment", "paraphrases", "--planners",
                           "oracle", "--count", str(count), "--seed", "5", "--json",
                           "--results", str(tmp_path)], capture_output=True, text=True)


def test_an_interrupted_evaluation_resumes_without_planning_finished_episodes_again(tmp_path):
    r = _eval(tmp_path, 2)
    assert r.returncode == 0, r.stderr
    first = json.loads(r.stdout)
    folder = tmp_path / first["results_dir"].split("/")[-1]
    done = folder / "reworded-0.json"
    outcome = json.loads(done.read_text())
    outcome["oracle"]["success"] = not outcome["oracle"]["success"]  # a mark: read back, not planned again
    done.write_text(json.dumps(outcome))
    (folder / "reworded-1.json").unlink()  # as if the run had been killed before episode 1 finished
    r = _eval(tmp_path, 3)
    assert r.returncode == 0, r.stderr
    again = json.loads(r.stdout)
    wins = first["results"]["oracle"]["reworded"]["successes"]
    flipped = wins + (1 if outcome["oracle"]["success"] else -1)
    third = json.loads((folder / "reworded-2.json").read_text())["oracle"]["success"]
    assert again["results"]["oracle"]["reworded"]["successes"] == flipped + third
    assert (folder / "reworded-1.json").exists() and again["parse"]["reworded"]["n"] == 3
