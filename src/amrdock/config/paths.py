"""Output paths checked before a run starts, so that a long run never fails at its end.

Each ``prepare_*`` creates the missing parent folders, proves the target can be
written (by creating and removing a file there) and raises
:class:`~amrdock.errors.ConfigError` naming the path, the option (``key``) and
the rule otherwise. Nothing is left behind but the created folders.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Collection
from pathlib import Path

from amrdock.errors import ConfigError

__all__ = ["prepare_new_path", "prepare_output_dir", "prepare_output_file"]


def _reason(exc: OSError) -> str:
    return exc.strerror or str(exc)


def _make_dir(folder: Path, target: Path, key: str) -> None:
    existing = next((p for p in (folder, *folder.parents) if p.exists()), None)
    if existing is not None and not existing.is_dir():
        raise ConfigError(str(target), key, f"cannot write: {existing} is a file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(str(target), key, f"cannot create the folder {folder}: {_reason(exc)}") from None


def _probe_dir(folder: Path, target: Path, key: str) -> None:
    try:
        with tempfile.TemporaryFile(dir=folder, prefix=".amrdock-write-test-"):
            pass
    except OSError as exc:
        raise ConfigError(str(target), key, f"cannot write in the folder {folder}: {_reason(exc)}") from None


def prepare_output_file(path: str | Path, *, key: str, suffixes: Collection[str] = ()) -> Path:
    """Check that the file ``path`` can be written (an existing file will be replaced).

    Args:
        key: the option that named it (``--json``), for the message.
        suffixes: if given, the accepted file name endings (``.yaml``), lower case.
    """
    p = Path(path)
    if suffixes and p.suffix.lower() not in suffixes:
        raise ConfigError(str(p), key, f"file name must end in {' or '.join(sorted(suffixes))}")
    if p.is_dir():
        raise ConfigError(str(p), key, "is an existing folder; give a file name")
    _make_dir(p.parent, p, key)
    existed = p.exists()
    try:
        with p.open("ab"):  # "a": an existing file is not truncated by the check
            pass
    except OSError as exc:
        raise ConfigError(str(p), key, f"cannot write: {_reason(exc)}") from None
    if not existed:
        p.unlink(missing_ok=True)
    return p


def prepare_output_dir(path: str | Path, *, key: str) -> Path:
    """Create the folder ``path`` (and its parents) if needed and check that files can be written in it."""
    p = Path(path)
    _make_dir(p, p, key)
    _probe_dir(p, p, key)
    return p


def prepare_new_path(path: str | Path, *, key: str, what: str = "output") -> Path:
    """Check that ``path`` does not exist (a recording is never overwritten) and can be created."""
    p = Path(path)
    if os.path.lexists(p):
        raise ConfigError(str(p), key, f"already exists; refusing to overwrite an existing {what}")
    _make_dir(p.parent, p, key)
    _probe_dir(p.parent, p, key)
    return p
