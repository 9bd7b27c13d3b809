"""What every command shares: bad input as one line and exit 2, the argument types, the checks
of model and episode folders that name the bad one first."""

from __future__ import annotations

import argparse
from pathlib import Path


class UsageError(Exception):
    """Bad input detected by the command line itself."""


class HelpFormatter(argparse.HelpFormatter):
    """--help with each option's default, where it has one and its help does not say it already
    (argparse's ArgumentDefaultsHelpFormatter would also print "default: None" and "False")."""

    def _get_help_string(self, action):
        text = action.help or ""
        if ("%(default)" in text or "default" in text.lower() or not action.option_strings or action.required
                or action.default in (None, False, argparse.SUPPRESS)):
            return text
        return text + " (default: %(default)s)"


class Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)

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


def output_file(path: str | None, flag: str = "--out") -> str | None:
    """An output file named on the command line, checked before anything is done: its folder
    must exist (a mistyped path would otherwise make folders wherever it points, the file system's
    root included) and it must not be a folder itself. Nothing is written when it fails."""
    if path is None:
        return None
    p = Path(path)
    if p.is_dir():
        raise UsageError(f"{flag}: {path} is a folder, expected a file name")
    folder = p.parent
    if not folder.is_dir():
        what = "no such folder" if not folder.exists() else "not a folder"
        raise UsageError(f"{flag}: {path}: {folder}: {what} (make it first)")
    return path


def command_lines(command: str | None, tree: str, substitutions=()) -> list[str]:
    """What a plan carried out, as plan, explain, the demo and langrrt-plan print it: the command
    and the tree planned on one line, then each substitution the parse made (nothing without a
    tree)."""
    if not tree:
        return []
    lines = [f"command: {command} \u2192 {tree}" if command else f"tree: {tree} (the episode's, with no command)"]
    return lines + [format_substitution(sub) for sub in substitutions]


def format_substitution(sub) -> str:
    """A parse's substitution as parse and plan print it: what was typed, the lexicon word, and why."""
    return f"substitution: {sub}" + (f" (WordNet {sub.via}, {sub.score:.2f})" if sub.kind == "wordnet" else "")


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
    p.add_argument("--count", required=True, type=positive, help="how many to write")
    p.add_argument("--seed", required=True, type=seed_number,
                   help="the seed they are drawn from: the same seed and index, the same file on any machine")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="the folder to write them in (made if missing; files already there are kept)")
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
