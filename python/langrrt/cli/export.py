"""langrrt export: the lexicon as TorchScript, for the C++ guide."""

from __future__ import annotations

import json

from .. import _core
from .common import model_folder, UsageError


def add_parser(sub) -> None:
    xe = sub.add_parser("export", help="the lexicon as TorchScript (one file per module) and a manifest.json")
    xe.add_argument("--model", required=True, help="a scene-view model folder (model.pt)")
    xe.add_argument("--out", help="the export folder to write (replaced whole, atomically; default MODEL/torchscript, "
                                  "where langrrt plan and eval find it)")
    xe.add_argument("--json", action="store_true", help="print the manifest as one JSON line")
    xe.set_defaults(func=run)


def run(args) -> int:
    from ..models.export import export_dir, export_model

    model_folder(args.model)
    args.out = args.out or str(export_dir(args.model))
    try:
        manifest = export_model(args.model, args.out)
    except _core.InputError as e:
        raise UsageError(str(e)) from None
    print(json.dumps(manifest) if args.json else format_export(args.out, manifest))
    return 0


def format_export(out: str, manifest: dict) -> str:
    return (f"wrote {out}: {manifest['architecture']}, {len(manifest['lexicon'])} word modules, "
            f"TorchScript (torch {manifest['torch_version']})")
