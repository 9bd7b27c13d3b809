"""The shipped recipe in one place: the flags the shipped models ran with and docs/models.md shows."""

import json
import re
import shlex
from pathlib import Path

from langrrt.cli import build_parser
from langrrt.models.network import SceneNet
from langrrt.models.recipe import SHIPPED_RECIPE, recipe_value, shipped_network

ROOT = Path(__file__).resolve().parents[2]


def _train_args(words):
    """`langrrt train WORDS` as the command reads it, with placeholders for the data and output."""
    words = list(words)
    fill = [w for flag in ("--data", "--out") if flag not in words for w in (flag, flag[2:].upper())]
    return vars(build_parser().parse_args(["train", *fill, *words]))


def _holds_the_recipe(command: str) -> bool:
    """Whether `langrrt train ...` sets everything the recipe sets (by the command's own parser)."""
    words = shlex.split(command)
    assert words[:2] == ["langrrt", "train"], command
    got, want, default = _train_args(words[2:]), _train_args(SHIPPED_RECIPE), _train_args([])
    return all(got[k] == v for k, v in want.items() if v != default[k])


def test_each_shipped_model_was_trained_with_the_recipe_and_the_manual_shows_it():
    for folder in ("default", "default-bow"):
        command = json.loads((ROOT / "export" / folder / "training.json").read_text())["command"]
        assert _holds_the_recipe(command), (folder, command)
    shown = re.findall(r"^langrrt train --data data/demos --arch compositional .*$",
                       (ROOT / "docs" / "models.md").read_text(), re.M)
    assert shown and _holds_the_recipe(shown[0])
    assert not _holds_the_recipe(shown[0].replace("--head peak", "--head centroid"))  # the check can fail


def test_the_recipe_builds_the_shipped_kind_of_network_as_the_command_reads_it():
    args = _train_args(SHIPPED_RECIPE)  # (every flag a name, type and choice of `langrrt train`)
    assert shipped_network() == {"cnn": args["cnn"], "word_scene": args["word_scene"], "fovea": args["fovea"],
                                 "readout": args["head"], "feature_norm": args["feature_norm"]}
    assert float(recipe_value("--grip-weight")) == args["grip_weight"] == 5.0
    net = SceneNet(**shipped_network())
    assert (net.cnn_name, net.word_scene, net.uses_fovea, net.readout) == ("sparse", "leaves", True, "peak")
