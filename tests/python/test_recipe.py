"""The shipped recipe in one place: the flags the shipped models ran with and docs/models.md shows."""

import json
import re
import shlex
from pathlib import Path

from langrrt.models.network import SceneNet
from langrrt.models.recipe import SHIPPED_RECIPE, flags_of, recipe_value, shipped_network

ROOT = Path(__file__).resolve().parents[2]


def _holds_the_recipe(command: str) -> bool:
    got = flags_of(shlex.split(command))
    return all(got.get(flag) == value for flag, value in flags_of(SHIPPED_RECIPE).items())


def test_each_shipped_model_was_trained_with_the_recipe_and_the_manual_shows_it():
    for folder in ("default", "default-bow"):
        command = json.loads((ROOT / "export" / folder / "training.json").read_text())["command"]
        assert _holds_the_recipe(command), (folder, command)
    shown = re.findall(r"^langrrt train --data data/demos --arch compositional .*$",
                       (ROOT / "docs" / "models.md").read_text(), re.M)
    assert shown and _holds_the_recipe(shown[0])
    assert not _holds_the_recipe(shown[0].replace("--head peak", "--head centroid"))  # the check can fail


def test_the_recipe_builds_the_shipped_kind_of_network():
    assert recipe_value("--grip-weight") == "5" and flags_of(["--fovea", "--cnn", "x"]) == {"--fovea": True, "--cnn": "x"}
    net = SceneNet(**shipped_network())
    assert (net.cnn_name, net.word_scene, net.uses_fovea, net.readout) == ("sparse", "leaves", True, "peak")
