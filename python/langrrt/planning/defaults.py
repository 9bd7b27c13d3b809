"""The planners by name, the guide paths, the planner's default tunables, and where the shipped
models live: what planning, export and evaluation all read, in a module that imports none of them."""

from __future__ import annotations

from .. import _core

#: The planners by name, wherever planners are named (plan, eval, the CLI): plain RRT, RRT+Oracle
#: (the oracle's verdict as stop probability), the compositional network, BoW, RNN-Only.
PLANNERS = ("rrt", "oracle", "ours", "bow", "rnn")
#: The planners a trained network guides (they read a model folder).
LEARNED = ("ours", "bow", "rnn")
#: How tables and figures name them.
NAMES = {"rrt": "RRT", "oracle": "RRT+Oracle", "ours": "Ours", "bow": "BoW", "rnn": "RNN-Only"}
#: The node budget's default (cpp/planner/planner.h: kDefaultNodes).
DEFAULT_NODES: int = _core.DEFAULT_NODES
#: How a network guides: "torchscript" (the exported lexicon in C++, langrrt._torch: no Python per
#: node), "python" (the PyTorch modules through a Python guide: development, the parity tests),
#: "auto" (torchscript when the model has a fresh export, MODEL/torchscript, else python).
GUIDE_PATHS = ("auto", "torchscript", "python")
#: Where the shipped default models live (export/default: compositional; export/default-bow: BoW).
DEFAULT_MODELS = {"ours": "default", "rnn": "default", "bow": "default-bow"}
#: Defaults of the planner's tunables (declared as OMPL parameters on LangRRT).
DEFAULTS = _core.planner_defaults()


def default_model(planner: str) -> str:
    """The shipped default model's folder (under export/ in the source tree), or
    $LANGRRT_MODEL_DIR/<name>."""
    import os
    from pathlib import Path

    name = DEFAULT_MODELS[planner]
    root = Path(os.environ.get("LANGRRT_MODEL_DIR", Path(__file__).resolve().parents[3] / "export"))
    path = root / name
    if not (path / "model.pt").exists():
        raise _core.InputError(f"model: no default model at {path} (train one with langrrt train, or pass --model)")
    return str(path)
