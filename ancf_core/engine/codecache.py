"""Compiled model code: C generated once per model structure, cached on disk as shared libraries.

A library holds the CasADi Functions of one use of a model (the DAE residual and its Jacobian for
an integrator, or the outputs). The first run of a structure generates its C code and compiles
it; every later run loads the library with ``casadi.external``, which costs a file lookup and a
``dlopen`` (0.3-0.5 ms; building the integrator on it 2.5-4 ms) instead of code generation
(0.03-0.08 s) and compilation (0.6-3 s, gcc -O1).

The cache key is the model's structure: the scene without its solver tolerances, name and
description, the DAE form, the inputs, the source text of ``casadi_models`` and ``ancf_core``,
the CasADi and NumPy versions and the compiler flags. Young's modulus, gravity, the damping time
constant and the loads' values are entries of the model's parameter vector u
(:mod:`ancf_core.model.parameters`), not in the key: a sweep over them compiles once. The
other numbers (Poisson's ratio, density, length, width, height, joint data) are constants of the
generated code, so two scenes that differ in one of them get two libraries.

The cache lives in ``$ANCF_CACHE_DIR`` or ``~/.cache/ancf-beam/lib``. ``ANCF_DISABLE_COMPILE=1``
makes ``solver.compiled = "auto"`` mean interpreted (the test suite sets it).
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Callable, Iterable

import casadi as ca

from ancf_core.engine.trust import digest_path, distrust, folder_problem, sha256, trusted
from ancf_core.model.parameters import structure  # noqa: F401 - studies/sweep.py, until it
# asks ancf_core.engine.stepper.engine_key

log = logging.getLogger(__name__)

FLAGS = ("-O1", "-fPIC", "-shared")
"""-O1: gcc -O0 compiles the default pendulum's DAE 4x faster (0.8 against 3.2 s) but its
residual runs 1.9x slower (0.17 against 0.09 s per 1 s run); -O2/-O3 compile longer still."""
FORMAT = "ancf-lib-1"  # bump when the layout of the libraries changes
PACKAGES = ("casadi_models", "ancf_core")




class CompileError(RuntimeError):
    """Compiled model code is unavailable: the C compiler failed, or a library, the cache folder
    or the SUNDIALS build cannot be used (with ``solver.compiled = "auto"`` a reason to run
    interpreted, with True an error)."""


class CacheFolderError(CompileError):
    """The folder ``$ANCF_CACHE_DIR`` names cannot hold libraries (a file, or not creatable): an
    error even with ``solver.compiled = "auto"``, because the user asked for that folder, and
    running interpreted instead would hide the mistake behind a run 5-10x slower."""


def cache_dir() -> Path:
    """Folder of the cached shared libraries, created private (0700) if needed:
    ``$ANCF_CACHE_DIR`` (made absolute), else ``$XDG_CACHE_HOME/ancf-beam/lib``, else
    ``~/.cache/ancf-beam/lib``. Raises :class:`CacheFolderError` when ``$ANCF_CACHE_DIR`` is
    not usable, :class:`CompileError` when the default folder is not."""
    named = os.environ.get("ANCF_CACHE_DIR")
    root = named
    if not root:
        base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
        root = Path(base) / "ancf-beam" / "lib"
    path = Path(root).expanduser().absolute()
    try:
        path.mkdir(mode=0o700, parents=True, exist_ok=True)
    except OSError as err:
        why = "it is a file, not a folder" if path.exists() and not path.is_dir() else \
            (err.strerror or str(err))
        if named:
            raise CacheFolderError(f"ANCF_CACHE_DIR = {named!r}: {path} cannot hold compiled "
                                   f"model code: {why}; point it at a folder or unset it") \
                from None
        raise CompileError(f"no usable cache folder for compiled model code: {path}: {why}") \
            from None
    return path


def libraries() -> list[Path]:
    """The cached libraries (one per model structure and use)."""
    return sorted(cache_dir().glob("ancf_*.so"))


def _clear_stale(folder: Path) -> None:
    """Remove half-written libraries (``<name>.<pid>.tmp``) whose compiling process is gone."""
    for tmp in folder.glob("ancf_*.tmp"):
        try:
            pid = int(tmp.suffixes[-2].lstrip("."))
            os.kill(pid, 0)  # still compiling: leave it
        except ProcessLookupError:
            tmp.unlink(missing_ok=True)
        except (ValueError, IndexError, PermissionError):
            pass


def compiler() -> str | None:
    """The C compiler to use: ``$CC``, gcc or cc, or None when there is none."""
    return _find_compiler(os.environ.get("CC"), os.environ.get("PATH"))


@functools.lru_cache(maxsize=8)
def _find_compiler(cc: str | None, path: str | None) -> str | None:
    # looked up once per $CC and $PATH: every run asks (0.1 ms per lookup, four per simulate)
    for name in (cc, "gcc", "cc"):
        if name and shutil.which(name, path=path):
            return shutil.which(name, path=path)
    return None


def use_compiled(setting: bool | str) -> bool:
    """Whether a run compiles: ``solver.compiled`` True / False, or "auto" (a compiler exists and
    ``$ANCF_DISABLE_COMPILE`` is unset or 0)."""
    if setting is True or setting is False:
        return setting
    if setting != "auto":
        raise ValueError(f"solver.compiled = {setting!r}: expected true, false or 'auto'")
    return compiler() is not None and os.environ.get("ANCF_DISABLE_COMPILE", "0") in ("", "0")


@functools.lru_cache(maxsize=1)
def sources_digest() -> str:
    """SHA-256 of the model's Python sources (both packages), read once per process."""
    h = hashlib.sha256()
    root = Path(__file__).resolve().parents[2]
    for package in PACKAGES:
        for path in sorted([*(root / package).rglob("*.py"), *(root / package).rglob("*.c")]):
            h.update(str(path.relative_to(root)).encode())
            h.update(path.read_bytes())
    return h.hexdigest()


def model_key(model, role: str, *extra) -> str:
    """Cache key (hex) of ``model`` (a built model: its ``key``,
    :attr:`ancf_core.model.build.SceneModel.key`) for one use ``role`` (e.g.
    "implicit-index1", "outputs"); ``extra``: anything else the generated code depends on."""
    return library_key(model.key, role, *extra)


def library_key(structure_key: str, role: str, *extra) -> str:
    """Cache key (hex) of the library of a model whose structure key is ``structure_key``
    (:func:`ancf_core.model.parameters.structure_key`) for one use ``role``.

    ``extra``: anything else the generated code depends on (Baumgarte rate, SUNDIALS files).
    """
    # the solver's tolerances and output grid do not enter the code (nor the model's key); what
    # of it does (the form, the Baumgarte rate) comes in through role and extra
    h = hashlib.sha256()
    # Not NumPy's version: it computes some constants of the code (the reduced mass matrix's
    # inverse), which another NumPy build changes by round-off at most, and keying on it made
    # an FMU compile its shipped libraries again (14 s at the first exitInitializationMode with
    # NumPy 2.3.5 at the importer, 2.4.6 at the build; issue 31)
    for part in (FORMAT, ca.__version__, " ".join(FLAGS), sources_digest(), role,
                 structure_key, *map(repr, extra)):
        h.update(part.encode())
        h.update(b"\0")
    return h.hexdigest()[:32]


@dataclasses.dataclass(frozen=True)
class Request:
    """One library to load: its key, the Function names it exports, how to build them.

    ``build()`` returns the Functions to generate (only called on a cache miss); a Function
    whose name is in ``with_jacobian`` also gets its ``jac_<name>``, which CasADi's external
    Functions use for their Jacobian.
    """

    key: str
    names: tuple[str, ...]
    build: Callable[[], list[ca.Function]]
    with_jacobian: tuple[str, ...] = ()
    extra_source: Path | tuple[Path, ...] | None = None
    """C files appended, in order, to the generated code (e.g. drivers calling the generated
    Functions), read when the library is compiled: a cached library does not need them."""
    link: tuple[str, ...] = ()
    """Further arguments of the link (shared libraries the extra source calls, rpath)."""


def ensure(*requests: Request, shipped: Iterable[Path] = ()) -> list[Path]:
    """The library file of each request, compiling the missing ones concurrently.

    ``shipped``: read-only folders searched first, in order, e.g. an FMU's resources/lib
    (libraries compiled when the FMU was built, used when their key matches: model, sources,
    CasADi, SUNDIALS build); the cache holds the others. Raises :class:`CompileError`
    (:class:`CacheFolderError` for an unusable ``$ANCF_CACHE_DIR``)."""
    folder = cache_dir()
    problem = folder_problem(folder)
    if problem:  # whoever can write there could swap a library between its check and its load
        raise CompileError(f"refusing the cache folder of compiled model code: {problem}")
    shipped = tuple(map(Path, shipped))
    paths = [_shipped(shipped, f"ancf_{r.key}.so") or folder / f"ancf_{r.key}.so"
             for r in requests]
    for p in paths:
        if p.parent == folder and p.exists() and not trusted(p):
            log.warning("rebuilding %s: %s", p.name, distrust(p))
            p.unlink(missing_ok=True)
    missing = [(r, p) for r, p in zip(requests, paths) if not p.exists()]
    if missing:
        try:
            with _locked([p for _, p in missing]):
                # another process may have built them while this one waited for the locks
                _compile_all([(r, p) for r, p in missing if not trusted(p)])
        except OSError as err:
            raise CompileError(f"compiled model code could not be written to {folder}: {err}") \
                from None
    return paths


def _shipped(folders: tuple[Path, ...], name: str) -> Path | None:
    """The trusted library ``name`` of the first of ``folders`` holding one, or None; a shipped
    one that is there but not trusted is passed over with a warning."""
    for folder in folders:
        path = folder / name
        problem = distrust(path)
        if problem is None:
            return path
        if path.exists():
            log.warning("passing over the shipped library: %s", problem)
    return None


def lock_path(library: Path) -> Path:
    """The lock file held while ``library`` is compiled (``<name>.lock`` beside it)."""
    return library.with_suffix(".lock")


@contextlib.contextmanager
def _locked(libraries: list[Path]):
    """Hold an exclusive lock per library to compile (in sorted order: no deadlock between two
    processes wanting overlapping sets), so that concurrent runs of one structure compile it
    once and the others wait for it. Without fcntl (not POSIX) nothing is locked."""
    try:
        import fcntl
    except ImportError:
        yield
        return
    with contextlib.ExitStack() as stack:
        for library in sorted(libraries):
            f = stack.enter_context(open(lock_path(library), "a"))
            try:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                log.info("waiting for another process compiling %s", library.name)
                fcntl.flock(f, fcntl.LOCK_EX)
        yield


def load(*requests: Request, shipped: Iterable[Path] = ()) -> list[dict[str, ca.Function]]:
    """The Functions of each request, by name (:func:`ensure` with the ``shipped`` folders, then
    ``casadi.external``).

    A library is loaded once per process and file: a cached file is never rewritten in place
    (a missing one is compiled to a new file and renamed), so what was loaded stays valid.
    """
    return [{name: _external(name, str(p)) for name in r.names}
            for r, p in zip(requests, ensure(*requests, shipped=shipped))]


@functools.lru_cache(maxsize=256)
def _external(name: str, path: str) -> ca.Function:
    return ca.external(name, path)


def _compile_all(jobs: list[tuple[Request, Path]]) -> None:
    if not jobs:
        return
    cc = compiler()
    if cc is None:
        raise CompileError("compiled model code needs a C compiler (gcc, cc or $CC); none found")
    work = Path(tempfile.mkdtemp(prefix="ancf_lib_"))
    log.info("compiling the model's C code once for this structure (cached in %s)",
             jobs[0][1].parent)
    _clear_stale(jobs[0][1].parent)
    running = []
    try:
        for request, path in jobs:
            source = _generate(request, work)
            tmp = path.with_name(f"{path.stem}.{os.getpid()}.tmp")
            proc = subprocess.Popen([cc, *FLAGS, str(source), "-o", str(tmp), "-lm",
                                     *request.link],
                                    stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            running.append((proc, tmp, path))
        errors = []
        for proc, tmp, path in running:
            out, _ = proc.communicate()
            if proc.returncode:
                errors.append(f"{cc} exited with {proc.returncode} on {path.stem}.c:\n"
                              f"{out[-2000:]}")
                tmp.unlink(missing_ok=True)
            else:
                digest = digest_path(path).with_suffix(f".{os.getpid()}.sha")
                digest.write_text(sha256(tmp))
                os.chmod(tmp, 0o755)
                os.replace(digest, digest_path(path))
                os.replace(tmp, path)  # atomic: a concurrent run never loads half a library
        if errors:
            raise CompileError("\n".join(errors))
    finally:  # also on Ctrl-C: no compiler left running, no half library left behind
        for proc, tmp, _ in running:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
            tmp.unlink(missing_ok=True)
        shutil.rmtree(work, ignore_errors=True)


def _generate(request: Request, folder: Path) -> Path:
    extra = ""
    sources = request.extra_source
    for path in (sources,) if isinstance(sources, Path) else sources or ():
        try:
            extra += "\n" + path.read_text()
        except OSError as err:
            raise CompileError(f"{path}, C source of library {request.key}, "
                               f"cannot be read: {err.strerror or err}") from None
    functions = request.build()
    names = tuple(f.name() for f in functions)
    if not set(request.names) <= set(names):
        raise ValueError(f"library {request.key}: build() gave {names}, expected {request.names}")
    cg = ca.CodeGenerator(f"ancf_{request.key}.c", {"with_header": False})  # a C identifier
    for f in functions:
        cg.add(f)
        if f.name() in request.with_jacobian:
            cg.add(f.jacobian())  # named jac_<name>
    cg.generate(str(folder) + os.sep)
    source = folder / f"ancf_{request.key}.c"
    if extra:
        with source.open("a") as f:
            f.write("\n" + extra)
    return source
