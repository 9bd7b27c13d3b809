"""The shipped models' training recipe: the `langrrt train` flags both shipped models were trained
with, besides the data, the output, the validation data and the time budget (docs/models.md gives
the whole command; each shipped model's training.json records the one it ran, and a test holds the
three together). Everything that trains or builds a network of the shipped kind reads it here
(benchmarks/few_shot.py, langrrt bench)."""

from __future__ import annotations

#: The flags, in the order docs/models.md writes them.
SHIPPED_RECIPE: tuple[str, ...] = (
    "--cnn", "sparse", "--word-scene", "leaves", "--fovea", "--head", "peak", "--epochs-frames", "12",
    "--epochs-recurrent", "3", "--epochs2", "3", "--grip-weight", "5", "--threads", "1", "--quiet")


def flags_of(args) -> dict[str, str | bool]:
    """Command-line words -> {flag: its value, or True for a flag without one}. (Not `langrrt
    train`'s own parser: the models are below the command line, which imports them; the tests hold
    the recipe to that parser.)"""
    out: dict[str, str | bool] = {}
    words = list(args)
    for i, w in enumerate(words):
        if w.startswith("--"):
            nxt = words[i + 1] if i + 1 < len(words) else None
            out[w] = nxt if nxt is not None and not nxt.startswith("--") else True
    return out


def recipe_value(flag: str) -> str:
    """The value the recipe gives `flag`."""
    value = flags_of(SHIPPED_RECIPE).get(flag)
    if not isinstance(value, str):
        raise KeyError(f"the shipped recipe gives {flag} no value")
    return value


def shipped_network() -> dict:
    """The network the recipe builds, as SceneNet's keyword arguments."""
    f = flags_of(SHIPPED_RECIPE)
    return {"cnn": f["--cnn"], "word_scene": f["--word-scene"], "fovea": bool(f.get("--fovea", False)),
            "readout": f["--head"], "feature_norm": str(f.get("--feature-norm", "none"))}


__all__ = ["SHIPPED_RECIPE", "flags_of", "recipe_value", "shipped_network"]
