"""The folder a command writes into (``--out``): checked before anything is built, never a
place where a file the run did not write gets overwritten.

A run lists what it wrote in ``run.json`` (``written``); a later run into the same folder removes
exactly those files first, so the folder never mixes two runs' results, and leaves everything
else alone. A folder that holds a file of a name a run writes (``results.csv``, ``energy.png``,
..., :data:`WRITTEN`) that no ``run.json`` there lists is refused, whatever wrote it: the user's
own results, a plot added after a ``--no-plots`` run, a symbolic link, a folder of that name.
So is an input (a scene, measured data) that the run would replace, also through a link.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

WRITTEN = ("results.csv", "scene.toml", "run.json", "static.csv", "tip_position.png",
           "energy.png", "configurations.png", "ry_norm.png", "identification.json", "fitted.csv")
"""Every file name a command may write into its folder."""

SHOWN = 60
"""Characters of an ``--out`` value a message shows at most (a 300-character name once filled
the terminal)."""


class OutputError(ValueError):
    """The output folder cannot be used; the message names ``--out`` and the path."""


def shown(out) -> str:
    """``out`` as messages show it: cut to :data:`SHOWN` characters, with its length if cut."""
    text = str(out)
    return text if len(text) <= SHOWN else f"{text[:SHOWN - 3]}... ({len(text)} characters)"


def prepare(out, inputs=()) -> Path:
    """Check and create the output folder ``out`` for a run that reads ``inputs`` (files).

    Raises OutputError when ``out`` is empty, is or lies below a file, cannot be created or
    written (no such user for ``~user``, a name too long, a read-only place), would have one of
    the ``inputs`` overwritten, or holds a file of a name the run writes that no earlier
    ``run.json`` lists as written. Then removes the files an earlier run listed in its
    ``run.json`` (and only those). Returns the folder.
    """
    if out is None or str(out).strip() == "":
        raise OutputError("--out '': give a folder name (the current folder is not used)")
    path = _usable_folder(_expanded(out), out)
    for given in inputs:
        for name in WRITTEN:
            if _same(path / name, given):
                raise OutputError(f"--out {shown(out)}: the run would overwrite its input "
                                  f"{given} (as {name}); choose another folder (the run writes "
                                  f"{', '.join(WRITTEN[:3])}, ...)")
    ours = _earlier_run(path)
    present = [n for n in WRITTEN if os.path.lexists(path / n)]
    foreign = [n for n in present if n not in ours or (path / n).is_dir() and
               not (path / n).is_symlink()]
    if foreign:
        raise OutputError(f"--out {shown(out)}: holds {', '.join(foreign)}, not written by an "
                          f"earlier run (no run.json there lists it) and a run would replace "
                          f"it; move it or choose another folder")
    for name in present:  # every one listed by the earlier run: a link goes, not its target
        (path / name).unlink(missing_ok=True)
    return path


def _expanded(out) -> Path:
    try:
        return Path(out).expanduser()
    except RuntimeError:  # "~nosuchuser/x": pathlib cannot find that home folder
        user = str(out).split("/", 1)[0]
        raise OutputError(f"--out {shown(out)}: no user {user[1:]!r} for {user}; write the "
                          f"folder out in full") from None


def _same(path: Path, given) -> bool:
    """Whether ``path`` is the file ``given`` (through a link or as a hard link too)."""
    try:
        return os.path.exists(path) and os.path.samefile(path, given)
    except OSError:
        return False


def _usable_folder(path: Path, out) -> Path:
    """``path`` as a folder that exists (created) and is writable; OutputError naming ``out``."""
    try:
        for parent in [path, *path.parents]:
            if parent.exists() and not parent.is_dir():
                what = ("is a file" if str(parent) == str(out)
                        else f"needs the folder {shown(parent)}, a file")
                raise OutputError(f"--out {shown(out)}: {what}; give a folder")
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:  # ENAMETOOLONG, EACCES, ENOENT below /proc, a read-only file system
        where = f" in {shown(path.parent)}" if path.parent.is_dir() else ""
        raise OutputError(f"--out {shown(out)}: cannot be created{where} "
                          f"({err.strerror or err})") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise OutputError(f"--out {shown(out)}: not writable")
    return path


def _earlier_run(path: Path) -> set[str]:
    """The file names an earlier run's ``run.json`` in ``path`` lists as written (only names a
    run writes, never a path of the user's choosing); none when there is no readable one."""
    try:
        written = json.loads((path / "run.json").read_text()).get("written", [])
    except (OSError, ValueError, AttributeError):
        return set()  # no earlier run of ours, or not a run.json we can read
    return {n for n in written if isinstance(n, str) and n in WRITTEN} if isinstance(
        written, list) else set()


def prepare_file(out, suffix: str) -> Path:
    """Check a file to write (``--out`` of ``ancf fmu build``) before anything is built: not
    empty, not a folder, its folder creatable and writable, the expected ``suffix``."""
    if out is None or str(out).strip() == "":
        raise OutputError("--out '': give a file name")
    path = _expanded(out)
    try:
        if path.is_dir():
            raise OutputError(f"--out {shown(out)}: is a folder; give a file name ending in "
                              f"{suffix}")
    except OSError as err:  # a name too long for the file system
        raise OutputError(
            f"--out {shown(out)}: cannot be written ({err.strerror or err})") from None
    if path.suffix != suffix:
        raise OutputError(f"--out {shown(out)}: give a file name ending in {suffix}")
    _usable_folder(path.parent, out)
    if path.exists() and not os.access(path, os.W_OK):
        raise OutputError(f"--out {shown(out)}: not writable")
    return path


def prepare_sweep(out) -> Path:
    """Check and create a sweep's folder (``--out`` of ``ancf sweep``): as :func:`prepare`, but
    a folder of an earlier sweep keeps its points, which the sweep reuses."""
    if out is None or str(out).strip() == "":
        raise OutputError("--out '': give a folder name (the current folder is not used)")
    return _usable_folder(_expanded(out), out)
