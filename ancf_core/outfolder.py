"""The folder a command writes into (``--out``): checked before anything is built, never a
place where a file the run did not write gets overwritten.

A run lists what it wrote in ``run.json`` (``written``); a later run into the same folder removes
exactly those files first, so the folder never mixes two runs' results, and leaves everything
else alone. A scene file inside the folder, where the run would write its own ``scene.toml``,
is refused: the user's commented scene is never replaced by the dump.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

WRITTEN = ("results.csv", "scene.toml", "run.json", "static.csv", "tip_position.png",
           "energy.png", "configurations.png", "ry_norm.png", "identification.json", "fitted.csv")
"""Every file name a command may write into its folder."""


class OutputError(ValueError):
    """The output folder cannot be used; the message names ``--out`` and the path."""


def prepare(out, inputs=()) -> Path:
    """Check and create the output folder ``out`` for a run that reads ``inputs`` (files).

    Raises OutputError when ``out`` is empty, is or lies below a file, cannot be created or
    written, or would have one of the ``inputs`` overwritten. Removes the files an earlier run
    listed in its ``run.json`` (and only those). Returns the folder.
    """
    if out is None or str(out).strip() == "":
        raise OutputError("--out '': give a folder name (the current folder is not used)")
    path = _usable_folder(Path(out).expanduser(), out)
    for given in inputs:
        given = Path(given).resolve()
        if given.parent == path.resolve() and given.name in WRITTEN:
            raise OutputError(f"--out {out}: the run would overwrite its input {given}; choose "
                              f"another folder (the run writes {', '.join(WRITTEN[:3])}, ...)")
    _remove_earlier_run(path)
    return path


def _usable_folder(path: Path, out) -> Path:
    """``path`` as a folder that exists (created) and is writable; OutputError naming ``out``."""
    for parent in [path, *path.parents]:
        if parent.exists() and not parent.is_dir():
            what = "is a file" if str(parent) == str(out) else f"needs the folder {parent}, a file"
            raise OutputError(f"--out {out}: {what}; give a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputError(f"--out {out}: cannot be created ({err.strerror})") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise OutputError(f"--out {out}: not writable")
    return path


def _remove_earlier_run(path: Path) -> None:
    info = path / "run.json"
    try:
        written = json.loads(info.read_text()).get("written", [])
    except (OSError, ValueError, AttributeError):
        return  # no earlier run of ours, or not a run.json we can read: touch nothing
    for name in written:
        if name in WRITTEN:  # never a path of the user's choosing
            (path / name).unlink(missing_ok=True)


def prepare_file(out, suffix: str) -> Path:
    """Check a file to write (``--out`` of ``ancf fmu build``) before anything is built: not
    empty, not a folder, its folder creatable and writable, the expected ``suffix``."""
    if out is None or str(out).strip() == "":
        raise OutputError("--out '': give a file name")
    path = Path(out).expanduser()
    if path.is_dir():
        raise OutputError(f"--out {out}: is a folder; give a file name ending in {suffix}")
    if path.suffix != suffix:
        raise OutputError(f"--out {out}: give a file name ending in {suffix}")
    _usable_folder(path.parent, out)
    if path.exists() and not os.access(path, os.W_OK):
        raise OutputError(f"--out {out}: not writable")
    return path


def prepare_sweep(out) -> Path:
    """Check and create a sweep's folder (``--out`` of ``ancf sweep``): as :func:`prepare`, but
    a folder of an earlier sweep keeps its points, which the sweep reuses."""
    if out is None or str(out).strip() == "":
        raise OutputError("--out '': give a folder name (the current folder is not used)")
    return _usable_folder(Path(out).expanduser(), out)
