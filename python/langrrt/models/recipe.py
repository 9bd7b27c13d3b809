"""The shipped models' training recipe: the `langrrt train` flags both shipped models were trained
with, besides the data, the output, the validation data and the time budget (docs/models.md gives
the whole command; each shipped model's training.json records the one it ran, and a test holds the
three together). Everything that trains or builds a network of the shipped kind reads it here
(benchmarks/few_shot.py, langrrt bench)."""

from __future__ import annotations

import argparse

#: The flags, in the order docs/models.md writes them.
SHIPPED_RECIPE: tuple[str, ...] = (
    "--cnn", "sparse", "--word-scene", "leaves", "--fovea", "--head", "peak", "--epochs-frames", "12",
    "--epochs-recurrent", "3", "--epochs2", "3", "--grip-weight", "5", "--threads", "1", "--quiet")


def train_args(words) -> argparse.Namespace:
    """`langrrt train WORDS` as the command reads it (its own parser: the same names, types and
    choices), with placeholders for the data and output where WORDS give none."""
    from ..cli import build_parser  # (the command line imports the models, not the other way round)

    words = list(words)
    fill = [w for flag in ("--data", "--out") if flag not in words for w in (flag, flag[2:].upper())]
    return build_parser().parse_args(["train", *fill, *words])


def shipped_args() -> argparse.Namespace:
    """The recipe's settings, by the command's names (e.g. `grip_weight`, `epochs_frames`)."""
    return train_args(SHIPPED_RECIPE)


def shipped_network() -> dict:
    """The network the recipe builds, as SceneNet's keyword arguments."""
    a = shipped_args()
    return {"cnn": a.cnn, "word_scene": a.word_scene, "fovea": a.fovea, "readout": a.head}


__all__ = ["SHIPPED_RECIPE", "shipped_args", "shipped_network", "train_args"]
