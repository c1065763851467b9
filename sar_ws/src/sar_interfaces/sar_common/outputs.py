"""Output paths of the `sar` commands, checked before any work: never an input, and in a
folder that can be written (tried, not guessed from permission bits: root passes those even
where the file system refuses)."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable
from pathlib import Path


class OutputPathError(ValueError):
    """The output would overwrite an input or cannot be written; one line."""


def check_output(path: str | os.PathLike, inputs: Iterable[str | os.PathLike] = (),
                 folder: bool = False, option: str = "output") -> Path:
    """Check an output file (or, with `folder`, an output folder) before writing anything.

    Returns:
        The resolved path.
    Raises:
        OutputPathError: it is one of `inputs`, or no file can be created where it goes.
    """
    out = Path(path).resolve()
    for item in inputs:
        if Path(item).resolve() == out:
            raise OutputPathError(f"{option} {path} is also an input: write to a new "
                                  f"{'folder' if folder else 'file'}")
    if out.exists() and (out.is_dir() != folder):
        kind = "a folder" if out.is_dir() else "a file"
        raise OutputPathError(f"{option} {path} is {kind}, expected "
                              f"{'a folder' if folder else 'a file path'}")
    where = out if folder else out.parent
    existing = where
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise OutputPathError(f"{option} {path}: {existing} is not a folder")
    try:
        with tempfile.TemporaryDirectory(dir=existing, prefix=".sar-write-test-"):
            pass
    except OSError as e:
        raise OutputPathError(f"{option} {path}: cannot write in {existing} "
                              f"({e.strerror or e})") from None
    return out
