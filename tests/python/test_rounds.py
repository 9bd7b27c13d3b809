"""Training from the model's own states, iterated (models.rounds): each round's demonstrations come
from the model the round before trained, and each round starts from its weights."""

import json
import subprocess
import sys

import pytest
import torch
from conftest import demo_folder

from langrrt.models.rounds import ROUND_SEED, train_rounds
from langrrt.models.train import SceneTrainConfig


@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    return demo_folder(tmp_path_factory.mktemp("demos"), 6, 43)


def test_each_round_trains_from_the_last_rounds_model_on_demonstrations_from_its_states(demos, tmp_path):
    cfg = SceneTrainConfig(epochs_frames=2, epochs_recurrent=1, epochs_stop=1, batch=3, threads=1)
    out = tmp_path / "m"
    rec = train_rounds(demos, out, cfg, rounds=1, round_episodes=2, progress=False)
    first, second = rec["rounds"]
    assert first["demonstrations"] == 6 and second["from_model"] == str(out / "rounds" / "0")
    assert second["seed"] == ROUND_SEED + 1 and second["new_demonstrations"] >= 1
    assert rec["demonstrations"] == 6 + second["new_demonstrations"]
    assert rec["init_model"] == str(out / "rounds" / "0")
    # The round's budget is scaled to its data: at least one epoch a stage, fewer than the plain run's.
    stages = [e["stage"] for e in rec["epochs"]]
    assert stages.count("frames") == 1 and stages.count("recurrent") == 1 and stages.count("stop") == 1
    names = {p.name for p in (out / "rounds" / "1" / "demos").iterdir()}
    assert any(n.startswith(f"train-s{ROUND_SEED + 1}-00000") for n in names)
    assert json.loads((out / "training.json").read_text())["rounds"] == rec["rounds"]
    last = torch.load(out / "rounds" / "1" / "model.pt", weights_only=True)["model"]
    assert all(torch.equal(t, last[k]) for k, t in torch.load(out / "model.pt", weights_only=True)["model"].items())
    again = train_rounds(demos, out, cfg, rounds=1, round_episodes=2, progress=False)  # finished: kept, not redone
    assert again["rounds"][1]["new_demonstrations"] == second["new_demonstrations"]


def test_an_init_model_of_another_kind_is_refused_with_status_2(demos, tmp_path):
    def train(*flags):
        return subprocess.run([sys.executable, "-m", "langrrt", "train", "--data", str(demos), "--epochs-frames", "1",
                               "--epochs-recurrent", "0", "--epochs2", "1", "--threads", "1", "--quiet", *flags],
                              capture_output=True, text=True)

    r = train("--out", str(tmp_path / "a"))
    assert r.returncode == 0, r.stderr
    r = train("--out", str(tmp_path / "b"), "--init", str(tmp_path / "a"), "--fovea")
    assert r.returncode == 2 and "--init" in r.stderr and "without a fovea" in r.stderr
    r = train("--out", str(tmp_path / "c"), "--init", str(tmp_path / "none"))
    assert r.returncode == 2 and "no model.pt" in r.stderr
    r = train("--out", str(tmp_path / "d"), "--init", str(tmp_path / "a"))
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "d" / "training.json").read_text())["init_model"] == str(tmp_path / "a")
