"""How the ancf-beam FMU runs its own copy of the project beside the host's: shipped next to the
slave (``resources/ancf_beam_bundle.py``) and imported by it.

:func:`load` imports the bundled ``ancf_core`` and ``casadi_models`` from ``resources/`` even when
other versions are installed or imported by the host; :func:`bundle_in_use` puts them into
``sys.modules`` while a callback runs them, so imports inside their functions get the bundled
modules too and the host's own ``import ancf_core`` is not disturbed. Also here: the workaround
for pythonfmu 0.7's crash at exit, the message for a package the host lacks, and the slave's scene
and load parameters (:func:`scene_parameters`, :func:`load_parameters`).

The slave imports this file once per FMU folder, as a module of its own
(``ancf_beam_fmu.bundle_of``): the state below (:data:`_MODS` and the rest) belongs to one
extraction of one FMU, so two runs of an FMU, or two FMUs, in one process never share modules.
The slave's instances :func:`attach` to it and :func:`release` it in ``fmi2Terminate``; the last
one out empties the bundled modules' caches (:func:`release`).
"""

from __future__ import annotations

import atexit
import contextlib
import importlib
import logging
from dataclasses import dataclass, replace
import sys
import weakref
from pathlib import Path

PACKAGES = ("casadi_models", "ancf_core")
MODULES = ("ancf_core.scene", "ancf_core.model.outputs", "ancf_core.model.build",
           "ancf_core.engine.stepper", "ancf_core.engine.compiled", "ancf_core.engine.codecache",
           "ancf_core.engine.options", "ancf_core.model.parameters", "casadi_models.spectrum")
"""What the slave runs; their imports come along (casadi, numpy, scipy, tqdm; no matplotlib)."""


def _bundled(folder: Path) -> tuple[dict, bool]:
    """Import :data:`MODULES` from the packages bundled in ``folder``, whatever else is loaded.

    Modules of the same names already in ``sys.modules`` are set aside during the import and
    put back afterwards, so this FMU and the host (or another FMU) each keep their own version.
    Returns the bundled modules by name and whether they are a bundle (False: the slave was
    imported from a source checkout, as the builder does, and uses the ordinary imports).
    """
    if not all((folder / p / "__init__.py").exists() for p in PACKAGES):
        return {m: importlib.import_module(m) for m in MODULES}, False
    saved = {k: sys.modules.pop(k) for k in list(sys.modules) if k.split(".")[0] in PACKAGES}
    sys.path.insert(0, str(folder))
    try:
        for m in MODULES:
            importlib.import_module(m)
        return {k: v for k, v in sys.modules.items() if k.split(".")[0] in PACKAGES}, True
    finally:
        sys.path.remove(str(folder))
        for k in [k for k in sys.modules if k.split(".")[0] in PACKAGES]:
            del sys.modules[k]
        sys.modules.update(saved)


def _ours(names) -> list[str]:
    return [k for k in names if k.split(".")[0] in PACKAGES]


@contextlib.contextmanager
def bundle_in_use():
    """The bundled packages in ``sys.modules`` for the duration of a callback.

    An ``import`` inside a bundled function looks in ``sys.modules``, not in the module's
    globals: without this it would get the host's version, or load the package a second time
    and leave it in the host's ``sys.modules``. Modules first imported during the callback are
    kept with the bundle. (Not thread-safe against other Python code importing the same
    packages at the same moment; pythonfmu holds the GIL per call, not per callback.)

    Scanning all of ``sys.modules`` cost 0.25 ms a call, twice a step: 1 ms steps then cost 8x
    the stepping in a fresh host. The host's modules of our packages are looked up again only
    when the host imported something since the last callback, and the modules a callback
    imported are looked for only when ``sys.modules`` grew during it. Even so the swap of ~50
    modules cost 33 of the 70 us of a held 1 ms step in fmpy, so the stepping callbacks
    (``do_step``, the outputs' refresh), which import nothing, go without it
    (tests/fmu/test_stepping_imports.py holds them to that).
    """
    if not _ISOLATED or _SCAN["depth"]:  # not a bundle, or already in use (nested callbacks)
        yield
        return
    _SCAN["depth"] += 1
    if len(sys.modules) != _SCAN["size"]:  # the host imported something since: look again
        _SCAN["host"] = [k for k in _ours(sys.modules) if sys.modules[k] is not _MODS.get(k)]
    saved = {k: sys.modules.pop(k) for k in _SCAN["host"] if k in sys.modules}
    sys.modules.update(_MODS)
    size = len(sys.modules)
    try:
        yield
    finally:
        if len(sys.modules) != size:  # imported during the callback: keep with the bundle
            for k in _ours(sys.modules):
                _MODS.setdefault(k, sys.modules[k])
        for k in _MODS:
            sys.modules.pop(k, None)
        sys.modules.update(saved)
        _SCAN["size"] = len(sys.modules)
        _SCAN["depth"] -= 1


def guard_exit_crash(resources: str | None, model_identifier: str) -> None:
    """Work around a crash at exit in pythonfmu 0.7's Linux wrapper, in Python hosts.

    The wrapper keeps its interpreter guard in a static ``shared_ptr`` and resets it again in a
    library destructor. When the library is still loaded at process exit (it is, after this
    FMU ran: fmpy's and libcosim's unloading leave it mapped), the static destructor runs
    first and the reset then releases the freed object a second time: a double free that
    aborts the process now and then ("corrupted double-linked list", SIGABRT, seen in ~1 of
    12 fmpy runs; valgrind shows the invalid access in ``finalizePythonInterpreter``). Calling
    the exported ``finalizePythonInterpreter`` from a Python ``atexit`` handler resets it while
    it is still valid; the later calls then find it empty. In a host that is Python
    (``sys.orig_argv`` non-empty) the wrapper never initialised the interpreter, so this only
    drops an idle object; in a non-Python host the wrapper finalises Python itself and nothing
    is registered.
    """
    if not (resources and sys.platform.startswith("linux") and getattr(sys, "orig_argv", None)):
        return
    folder = Path(resources).parent / "binaries" / "linux64"
    wrapped = folder / f"{model_identifier}_pythonfmu.so"  # behind fmu/status_shim.c
    library = str(wrapped if wrapped.exists() else folder / f"{model_identifier}.so")
    if library in _EXIT_GUARDS:
        return
    _EXIT_GUARDS.add(library)

    def reset_interpreter_guard() -> None:
        import ctypes
        import os

        try:  # RTLD_NOLOAD: only if it is still loaded; never load it again
            ctypes.CDLL(library, mode=os.RTLD_NOLOAD | os.RTLD_LAZY).finalizePythonInterpreter()
        except (OSError, AttributeError):
            pass

    atexit.register(reset_interpreter_guard)


# --- the slave's scene parameters (pure: the builder and the tests import them too) -----------

PARAMETERS = ("material.E", "material.nu", "material.rho", "material.damping", "gravity.g",
              "beam.length", "beam.width", "beam.height",
              "solver.accuracy", "solver.rtol", "solver.atol")
"""The scene numbers an importer may set before initialisation, as FMU parameters named by
their key (:func:`scene_parameters` adds unit and description from the project's tables)."""

DESCRIPTIONS = {
    "material.nu": "Poisson's ratio",
    "material.rho": "mass density",
    "beam.length": "beam length",
    "beam.width": "cross-section width (out of plane)",
    "beam.height": "cross-section height (in plane)",
    "solver.accuracy": "largest node-position error accepted over the run: chooses the BDF "
                       "order and the tolerances rtol, atol left at their start values",
    "solver.rtol": "relative tolerance of the integrator",
    "solver.atol": "absolute tolerance of the integrator (m, m/s)",
}
"""Descriptions of the :data:`PARAMETERS` that the parameter table
(:mod:`ancf_core.model.parameters`) has no entry for; the scene schema gives their units, no
descriptions."""


@dataclass(frozen=True)
class SceneParameter:
    """An FMU parameter of the slave: it sets the scene number ``table.key``; ``unit`` in FMI
    notation."""

    table: str
    key: str
    unit: str
    description: str


def fmi_unit(unit: str) -> str:
    """A unit as the scene schema writes it (``"-"``, ``"kg/m^3"``) in the FMI notation of
    ``fmu.build.BASE_UNITS`` (``"1"``, ``"kg/m3"``)."""
    return "1" if unit == "-" else unit.replace("^", "")


def scene_parameters(scene, parameters=None, schema=None) -> tuple[SceneParameter, ...]:
    """The :data:`PARAMETERS` of ``scene``: unit from the scene schema, description from the
    parameter table's entry of that key (Young's modulus, gravity, damping), else
    :data:`DESCRIPTIONS`.

    ``parameters``, ``schema``: the bundle's ``ancf_core.model.parameters`` and
    ``ancf_core.scene.schema``; None (the builder, the tests) imports the ordinary ones. It
    builds a scene, whose checks import: the slave calls it inside :func:`bundle_in_use`.
    """
    parameters = parameters or importlib.import_module("ancf_core.model.parameters")
    schema = schema or importlib.import_module("ancf_core.scene.schema")
    # damping on: the table lists damping only when it is > 0 (its presence shapes the code)
    damped = replace(scene, material=replace(scene.material, damping=1.0))
    described = {p.key: p.description for p in parameters.parameter_table(damped, ())}
    out = []
    for name in PARAMETERS:
        table, _, key = name.partition(".")
        out.append(SceneParameter(table, key, fmi_unit(schema.SCHEMA[table][key].unit),
                                  described.get(name) or DESCRIPTIONS[name]))
    return tuple(out)


def load_parameters(scene, parameters=None):
    """The parameter table's entries (:mod:`ancf_core.model.parameters`) that set the scene's
    constant loads: ``load<k>_fx``, ``load<k>_fy`` (N) for a force, ``load<k>_m`` (N m) for a
    moment. They are runtime numbers of the compiled code: a new value compiles nothing.

    ``parameters`` is the bundle's ``ancf_core.model.parameters`` module; None (the builder, the
    tests) imports the ordinary one.
    """
    if parameters is None:
        parameters = importlib.import_module("ancf_core.model.parameters")
    return [p for p in parameters.parameter_table(scene, ()) if p.load is not None]


def refused_alone(schema, table: str, key: str, value) -> bool:
    """Whether the scene schema refuses ``value`` for ``table.key`` on its own (its type or
    its range), whatever the other keys hold."""
    check = schema.SCHEMA[table][key]
    try:
        return bool(check.rule and check.rule(check.convert(value)))
    except Exception:  # noqa: BLE001 - a value the key cannot convert is refused
        return True


def _requirements_error(err: ModuleNotFoundError) -> ModuleNotFoundError:
    """The import failure as the importer needs it: which package, which Python, which pip."""
    here = Path(__file__).resolve().parent
    return ModuleNotFoundError(
        f"the ancf-beam FMU runs in the host's Python ({sys.version.split()[0]} at "
        f"{sys.executable}) and needs the package {err.name!r} there: "
        f"{sys.executable} -m pip install -r {here / 'requirements.txt'}")


_MODS: dict = {}
_ISOLATED = False
_USERS: weakref.WeakSet = weakref.WeakSet()  # this folder's slave instances not yet terminated
_EXIT_GUARDS: set[str] = set()
_SCAN = {"size": -1, "host": [], "depth": 0}  # bundle_in_use's view of the host's modules


def load(folder: Path) -> dict:
    """The bundled modules by name (:data:`MODULES` and what they import), imported once from
    ``folder`` (the FMU's ``resources/``, or a source checkout's ``fmu/``), the folder of this
    file: one loader per folder (module docstring).

    Raises RuntimeError for a Python older than 3.11 and ModuleNotFoundError naming a missing
    package and the pip command.
    """
    global _ISOLATED
    if _MODS:
        return _MODS
    if sys.version_info < (3, 11):
        raise RuntimeError(f"the ancf-beam FMU needs Python >= 3.11 in its host; this host runs "
                           f"Python {sys.version.split()[0]} ({sys.executable})")
    try:
        mods, _ISOLATED = _bundled(folder)
    except ModuleNotFoundError as err:
        raise _requirements_error(err) from None
    _MODS.update(mods)
    return _MODS


def attach(user, folder: Path) -> dict:
    """The bundled modules (:func:`load` from ``folder``) for ``user``, a slave instance,
    counted as one of their users until it calls :func:`release`."""
    mods = load(folder)
    _USERS.add(user)
    return mods


def release(user) -> None:
    """``user`` is done (``fmi2Terminate``); when it was the last, empty every ``functools``
    cache at the top level of the bundled modules.

    Those caches hold CasADi objects (``casadi_models.elements.base._shape_functions``' SX
    Functions, ``codecache._external``'s loaded libraries). Kept, they would be destroyed when
    the interpreter is finalised, and in a non-Python host the FMU's wrapper does that after the
    host's ``main`` returned, when CasADi's static objects are gone already: a segmentation
    fault at exit (tests/fmu/test_c_host.py). Emptied here, they go while CasADi is whole; a
    later instance fills them again. Not done for the host's own modules (not a bundle): those
    caches are the host's.
    """
    _USERS.discard(user)
    if _USERS or not _ISOLATED:
        return
    for module in list(_MODS.values()):
        for value in list(vars(module).values()):
            if getattr(value, "__module__", None) == module.__name__ \
                    and callable(getattr(value, "cache_clear", None)):
                value.cache_clear()


class _ToMaster(logging.Handler):
    """A log record of the engine as an FMI warning to the master (``slave.log``)."""

    def __init__(self, slave):
        from pythonfmu.enums import Fmi2Status  # the slave's own dependency, not the host's

        super().__init__(logging.INFO)
        self._slave, self._status = slave, Fmi2Status.warning

    def emit(self, record: logging.LogRecord) -> None:
        self._slave.log(f"{record.name}: {record.getMessage()}", self._status)


@contextlib.contextmanager
def engine_messages_to(slave):
    """The engine's log records (``ancf_core``'s loggers, INFO up: a compile of the model's C
    code, a library passed over, an interpreted fallback) to the master at the FMI warning
    status while the model is built: the master otherwise never hears why a first
    instantiation took seconds or why the steps cost 5x (issue 31). Bundled modules log under
    the same names as the host's, so one handler on ``ancf_core`` hears both."""
    logger = logging.getLogger("ancf_core")
    handler, level = _ToMaster(slave), logger.level
    logger.addHandler(handler)
    if logger.getEffectiveLevel() > logging.INFO:
        logger.setLevel(logging.INFO)  # the compile's message is at INFO
    try:
        yield
    finally:
        logger.removeHandler(handler)
        logger.setLevel(level)

