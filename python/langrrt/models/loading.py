"""Reading a trained model back: `model.pt` as `langrrt train` writes it, with weights_only=True."""

from __future__ import annotations

from pathlib import Path

import torch

from .. import _core
from .network import DEFAULT_CNN, SceneNet


def load_model(folder: str | Path) -> SceneNet:
    """The network saved by `langrrt train` in `folder` (model.pt)."""
    path = Path(folder) / "model.pt"
    if not path.exists():
        raise FileNotFoundError(f"{folder}: no model.pt")
    ck = torch.load(path, map_location="cpu", weights_only=True)
    if ck.get("view") != "scene":
        raise _core.InputError(f"model: {path}: an egocentric-view model (that family was retired; retrain with langrrt train)")
    net = from_checkpoint(ck)
    geometry = ck.get("cnn_geometry")  # (absent from models saved before it was recorded)
    if geometry is not None and geometry != type(net.cnn).GEOMETRY:
        raise _core.InputError(f"model: {path}: its '{net.cnn_name}' CNN's geometry {geometry} is not this "
                               f"version's {type(net.cnn).GEOMETRY} (retrain, or use the version that trained it)")
    return net


_LOADED: dict = {}


def load_cached(folder: str) -> SceneNet:
    """load_model(folder), once per process (a planner, a pool's worker, a Ray worker); a missing
    model.pt is an InputError."""
    if folder not in _LOADED:
        try:
            _LOADED[folder] = load_model(folder)
        except FileNotFoundError as e:
            raise _core.InputError(f"model: {e}") from None
    return _LOADED[folder]


def from_checkpoint(ck: dict) -> SceneNet:
    """A network from a checkpoint's architecture and weights, in eval mode."""
    args = (ck["arch"], ck.get("word_scene", "all"), ck.get("cnn", DEFAULT_CNN), bool(ck.get("fovea", False)),
            ck.get("readout", "centroid"))
    kw = {"feature_norm": ck.get("feature_norm", "none"), "relation": ck.get("relation", "none"),  # (older: none)
          "stop": ck.get("stop", "linear")}
    if ck.get("ceiling"):
        from .ceiling import CeilingNet

        net: SceneNet = CeilingNet(*args, **kw)
    elif ck.get("features_ceiling"):
        from .features_ceiling import FeaturesCeilingNet

        net = FeaturesCeilingNet(*args, **kw, feature_scale=float(ck.get("feature_scale", 1.0)))
    else:
        net = SceneNet(*args, **kw)
    net.load_state_dict(ck["model"])
    return net.eval()


__all__ = ["from_checkpoint", "load_cached", "load_model"]
