"""Demonstrations from the model being trained, iterated (issue: grounding; DAgger): train, then
for each round write the expert's demonstrations from the states the *current* model reaches
(`langrrt demos --from-model`, models.dagger) and train on, from the current weights, on the
plain demonstrations and every round's so far. Each round's time budget is the run's scaled by
its share of new data (new demonstrations over the plain ones).

OUT/rounds/0 is the plain training, OUT/rounds/R the R-th round (its demonstrations in
OUT/rounds/R/demos); every round resumes where it stopped and a finished one is kept. The last
round's model is OUT/model.pt, and OUT/training.json records every round.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import replace
from pathlib import Path

from ..io import write_atomic
from .dagger import write_model_demos
from .train import SceneTrainConfig, train_scene

#: The train-split seeds of the rounds' episodes: round R draws (train, ROUND_SEED + R), never
#: the plain demonstrations' seed (1).
ROUND_SEED = 500


def _scaled(epochs: int, share: float) -> int:
    """A stage's epochs in a round: the plain run's scaled by the round's share of new data (at
    least one where the plain run had any)."""
    return 0 if epochs == 0 else max(1, round(epochs * share))


def _count(folder: Path) -> int:
    return sum(1 for p in folder.glob("*.json"))


def train_rounds(data: str | Path, out: str | Path, cfg: SceneTrainConfig, rounds: int, round_episodes: int,
                 workers: int = 1, progress: bool = True, command: str = "", **kw) -> dict:
    """train_scene, then `rounds` rounds of demonstrations from the current model; `kw` goes to
    every train_scene call (val_data, val_episodes, extra_data, ranks). Returns the last round's
    record with a "rounds" summary."""
    out = Path(out)
    folders = [out / "rounds" / str(r) for r in range(rounds + 1)]
    extra = kw.pop("extra_data", None)
    extras = [] if not extra else [extra] if isinstance(extra, (str, Path)) else list(extra)
    record = train_scene(data, folders[0], cfg, resume=True, progress=progress, command=command, extra_data=extras, **kw)
    plain = record["demonstrations"]
    summary = [{"round": 0, "folder": str(folders[0]), "demonstrations": plain, "minutes": cfg.minutes}]
    for r in range(1, rounds + 1):
        demos = folders[r] / "demos"
        written = write_model_demos(str(folders[r - 1]), "train", round_episodes, ROUND_SEED + r, demos,
                                    progress=progress, workers=workers)
        extras.append(demos)
        new = _count(demos)
        share = new / max(plain, 1)
        rcfg = replace(cfg, init_model=str(folders[r - 1]), backbone="", pretrain_minutes=0.0, minutes=cfg.minutes * share,
                       epochs_frames=_scaled(cfg.epochs_frames, share), epochs_recurrent=_scaled(cfg.epochs_recurrent, share),
                       epochs_stop=_scaled(cfg.epochs_stop, share))
        record = train_scene(data, folders[r], rcfg, resume=True, progress=progress, command=command,
                             extra_data=list(extras), **kw)
        summary.append({"round": r, "folder": str(folders[r]), "from_model": str(folders[r - 1]),
                        "episodes": round_episodes, "seed": ROUND_SEED + r, "new_demonstrations": new,
                        "expert_failed": written[2], "demonstrations": record["demonstrations"],
                        "minutes": round(rcfg.minutes, 2)})
    record = dict(record, rounds=summary)
    shutil.copyfile(folders[-1] / "model.pt", out / "model.pt.tmp")
    (out / "model.pt.tmp").replace(out / "model.pt")
    write_atomic(out / "training.json", (json.dumps(record, indent=1) + "\n").encode())
    if (folders[-1] / "curves.png").exists():
        shutil.copyfile(folders[-1] / "curves.png", out / "curves.png")
    return record


__all__ = ["ROUND_SEED", "train_rounds"]
