"""Whether a compiled library may be loaded: its SHA-256 recorded when it was built, and who
could have replaced it (its owner and its folder's). A library is machine code run inside the
process; a cached or shipped one that fails these checks is never loaded
(:mod:`ancf_core.engine.codecache` rebuilds a cached one and passes over a shipped one).
"""

from __future__ import annotations

import functools
import hashlib
import os
from pathlib import Path


def digest_path(library: Path) -> Path:
    """The file holding a library's SHA-256, written when it was built."""
    return library.with_suffix(".sha256")


def sha256(path: Path) -> str:
    """SHA-256 (hex) of the file ``path``."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


@functools.lru_cache(maxsize=256)
def _matches(path: str, mtime_ns: int, size: int, digest_mtime_ns: int) -> bool:
    # once per version of the file and of its digest, per process: hashing costs ~0.5 ms
    p = Path(path)
    try:
        return digest_path(p).read_text().strip() == sha256(p)
    except OSError:
        return False


def _owner_problem(what: str, path: Path, st: os.stat_result) -> str | None:
    """Why ``path`` (stat ``st``) could be replaced by someone other than this user: owned by
    another user (root aside, who can replace anything anyway), or writable by group or others."""
    uid = os.getuid() if hasattr(os, "getuid") else None  # no owners to compare off POSIX
    if uid is not None and st.st_uid not in (uid, 0):
        return f"{what} {path} is owned by uid {st.st_uid}, not by this user (uid {uid})"
    if st.st_mode & 0o022:
        return (f"{what} {path} (mode {st.st_mode & 0o777:04o}) is writable by group or others, "
                f"who could replace its libraries: chmod go-w {path}")
    return None


def folder_problem(folder: Path) -> str | None:
    """Why libraries in ``folder`` may not be trusted (:func:`_owner_problem`), or None."""
    try:
        return _owner_problem("folder", folder, folder.stat())
    except OSError as err:
        return f"folder {folder}: {err.strerror or err}"


def distrust(library: Path) -> str | None:
    """Why ``library`` may not be loaded, or None: it must exist, its recorded SHA-256 match
    (not truncated, not replaced), and only its owner, this user, can write it or its folder."""
    try:
        st = library.stat()
    except OSError:
        return f"{library} does not exist"
    problem = folder_problem(library.parent) or _owner_problem("library", library, st)
    if problem:
        return problem
    try:
        recorded = digest_path(library).stat().st_mtime_ns
    except OSError:
        return f"{library} has no recorded SHA-256 ({digest_path(library).name})"
    if not _matches(str(library), st.st_mtime_ns, st.st_size, recorded):
        return f"{library} does not match the SHA-256 recorded when it was built (truncated or " \
               f"replaced)"
    return None


def trusted(library: Path) -> bool:
    """Whether a library may be loaded (:func:`distrust` has nothing against it). A library
    that is not trusted is never loaded: a cached one is rebuilt, a shipped one passed over."""
    return distrust(library) is None
