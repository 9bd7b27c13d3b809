"""Episode files: reading with errors that name the file and field, writing atomically."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

from . import _core

EPISODE_VERSION = 1


class EpisodeError(_core.InputError):
    """An episode or state file that cannot be used; the message names the file and field."""


def write_atomic(path: str | os.PathLike, data: bytes) -> None:
    """Writes `data` to `path` via a temporary file in the same folder and a rename, so a reader
    never sees half a file and an interrupted run leaves no partial output."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the file the usual mode
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def dumps(obj) -> bytes:
    """The canonical JSON bytes of an episode: stable key order, so equal episodes are equal files."""
    return (json.dumps(obj, indent=1, sort_keys=True, allow_nan=False) + "\n").encode()


def read_json(path: str | os.PathLike, what: str = "file"):
    try:
        with open(path, "rb") as f:
            return json.loads(f.read())
    except FileNotFoundError:
        raise EpisodeError(f"{path}: no such {what}") from None
    except IsADirectoryError:
        raise EpisodeError(f"{path}: is a directory, expected a {what}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise EpisodeError(f"{path}: not valid JSON ({e})") from None


def load_episode(path: str | os.PathLike) -> dict:
    """Reads an episode file and checks its top level; the map itself is validated by World."""
    ep = read_json(path, "episode file")
    if not isinstance(ep, dict):
        raise EpisodeError(f"{path}: expected a JSON object at the top level")
    if "map" not in ep:
        raise EpisodeError(f"{path}: map: missing field")
    version = ep.get("version", EPISODE_VERSION)
    if version != EPISODE_VERSION:
        raise EpisodeError(f"{path}: version: unsupported episode version {version!r}")
    return ep


def load_world(path: str | os.PathLike) -> tuple[dict, _core.World]:
    """The episode at `path` and its World; any error names the file and the field."""
    ep = load_episode(path)
    try:
        return ep, _core.World(ep["map"])
    except _core.InputError as e:
        raise EpisodeError(f"{path}: {e}") from None
