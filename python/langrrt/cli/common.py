"""What every command shares: bad input as one line and exit 2, the argument types, the checks
of model and episode folders that name the bad one first."""

from __future__ import annotations

import argparse
from pathlib import Path


class UsageError(Exception):
    """Bad input detected by the command line itself."""


class Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2, like every other bad input
        raise UsageError(f"{self.prog}: {message}")


def int_at_least(minimum: int, what: str):
    def parse(value: str) -> int:
        try:
            n = int(value)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {value!r}") from None
        if n < minimum:
            raise argparse.ArgumentTypeError(f"expected {what} >= {minimum}, got {n}")
        return n
    return parse


#: A verdict in words (None: the episode has no command).
VERDICTS = {True: "satisfied", False: "not satisfied", None: "no command"}

positive = int_at_least(1, "a count")
seed_number = int_at_least(0, "a seed")


def seconds_budget(value: str) -> float:
    """--seconds: a time budget, by the rule the planner applies (_core.check_seconds)."""
    from .. import _core

    try:
        x = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {value!r}") from None
    try:
        return _core.check_seconds(x)
    except _core.InputError as e:
        raise argparse.ArgumentTypeError(str(e).removeprefix("seconds: ")) from None

#: The repository's docs/ folder (make tables writes there), wherever langrrt runs from.
DOCS = Path(__file__).resolve().parents[3] / "docs"


def model_folder(folder: str | None, flag: str = "model") -> str | None:
    """A model folder named on the command line, checked before anything else is read, so that
    the error names it first ("model: DIR: no model.pt"), not the episode it was to plan."""
    if folder is None:
        return None
    if not Path(folder).is_dir():
        raise UsageError(f"{flag}: {folder}: no model.pt (no such folder)")
    if not (Path(folder) / "model.pt").is_file():
        raise UsageError(f"{flag}: {folder}: no model.pt (a folder written by langrrt train)")
    return folder


def generation_flags(p) -> None:
    """What maps and demos take alike: how many from which seed, where, and how to run them."""
    p.add_argument("--count", required=True, type=positive)
    p.add_argument("--seed", required=True, type=seed_number)
    p.add_argument("--out", required=True)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--workers", type=positive, default=1, help="processes")
    backend_flags(p)


def backend_flags(p) -> None:
    """--backend and --ray-address (langrrt.parallel), for the commands that run a task per episode."""
    from ..parallel import BACKENDS

    p.add_argument("--backend", choices=list(BACKENDS), default="local",
                   help="local: --workers processes on this machine; ray: tasks on Ray (the langrrt[ray] extra), a "
                        "local instance with --workers CPUs unless --ray-address names a cluster")
    p.add_argument("--ray-address", help="with --backend ray: a running cluster to join (e.g. HOST:6379, or auto)")


def episode_files(folder: str, flag: str, limit: int | None) -> list[dict]:
    """The episode files of `folder` (langrrt maps), each with a command."""
    from ..io import load_episode

    if not Path(folder).is_dir():
        raise UsageError(f"{flag}: {folder} is not a folder of episode files")
    files = sorted(Path(folder).glob("*.json"))[:limit]
    if not files:
        raise UsageError(f"{flag}: {folder}: no episode files (*.json)")
    episodes = [load_episode(f) for f in files]
    for f, ep in zip(files, episodes):
        if not ep.get("tree"):
            raise UsageError(f"{flag}: {f}: an episode without a command (tree)")
    return episodes
