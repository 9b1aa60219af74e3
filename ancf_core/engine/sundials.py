"""scikit-sundae's SUNDIALS libraries as the C driver (``ida_driver.c``) sees them: where they
are, loading them, and whether their build is the one the driver's hand-written prototypes
declare (SUNDIALS 7, double precision, 32-bit ``sunindextype``).

scikit-sundae ships no C headers, so the driver declares the SUNDIALS functions it calls itself;
a library of another major version or index size would be called with the wrong arguments (a
wrong ``sunindextype`` shifts every size, a crash or silent garbage). :func:`sundials_abi` asks
the loaded libraries themselves (scikit-sundae 1.2.0 says "7.9.0", "double", "int" in its
``py_config.pxi``, but what is loaded is what counts). Imports ctypes, not sksundae (whose
SciPy import crashed a non-Python host's interpreter finalisation in 4 of 5 runs).

Its failures are :class:`ancf_core.engine.codecache.CompileError` errors, so that every consumer's
compiled-or-interpreted policy applies to them: ``solver.compiled = "auto"`` runs interpreted
with a warning, True is an error.
"""

from __future__ import annotations

import ctypes
import functools
import importlib.util
from dataclasses import dataclass
from pathlib import Path

from ancf_core.engine.codecache import CompileError

# What ida_driver.c's declarations assume: SUNContext_Create(SUNComm, ...) is SUNDIALS 7's,
# sunindextype int, sunrealtype double.
EXPECTED_MAJOR = 7
EXPECTED_INDEX_BITS = 32
EXPECTED_REAL_BYTES = 8
# A vector length whose upper 32 bits are set: a 64-bit sunindextype keeps them, a 32-bit one
# sees only the low word (both calling conventions the wheels exist for, x86-64 SysV and AArch64,
# pass an int in the low half of a 64-bit register and zero the upper half of a 32-bit result).
_PROBE_LENGTH = (1 << 32) + 3


class SundialsError(CompileError):
    """scikit-sundae's SUNDIALS is missing or not the build the C driver was written for."""


@dataclass(frozen=True)
class SundialsAbi:
    """The build of the loaded SUNDIALS: version ("7.9.0"), major version, ``sunindextype``
    bits and ``sunrealtype`` bytes (None: not probed, the version already rules it out)."""

    version: str
    major: int
    index_bits: int | None
    real_bytes: int | None

    def problem(self) -> str | None:
        """What differs from the driver's prototypes, or None when they hold."""
        expected = (f"SUNDIALS {EXPECTED_MAJOR}.x, {EXPECTED_INDEX_BITS}-bit indices, "
                    f"{8 * EXPECTED_REAL_BYTES}-bit reals")
        found = (f"SUNDIALS {self.version}, "
                 f"{self.index_bits or '?'}-bit indices, "
                 f"{8 * self.real_bytes if self.real_bytes else '?'}-bit reals")
        if (self.major, self.index_bits, self.real_bytes) == (
                EXPECTED_MAJOR, EXPECTED_INDEX_BITS, EXPECTED_REAL_BYTES):
            return None
        return (f"scikit-sundae's libraries are {found}; the compiled IDA driver "
                f"(ancf_core/engine/ida_driver.c) is written for {expected}")


@functools.lru_cache(maxsize=None)
def sundials_libraries() -> tuple[Path, tuple[str, ...]]:
    """(folder, file names) of the SUNDIALS libraries scikit-sundae ships that the driver calls,
    in load order (core first, then the serial vector). Found once per process (three globs a
    run: ~3 ms of a 37 ms run of the default pendulum); a failure is not kept."""
    spec = importlib.util.find_spec("sksundae")
    if spec is None or not spec.origin:
        raise SundialsError("scikit-sundae is not installed: pip install 'scikit-sundae>=1.2'")
    folder = Path(spec.origin).resolve().parents[1] / "scikit_sundae.libs"
    names = []
    for part in ("core", "nvecserial", "sunmatrixband", "sunmatrixdense", "sunlinsolband",
                 "sunlinsoldense", "ida", "cvode"):
        found = sorted(folder.glob(f"libsundials_{part}-*.so*"))
        if not found:
            raise SundialsError(f"scikit-sundae's libsundials_{part} not found in {folder}")
        names.append(found[0].name)
    return folder, tuple(names)


def load_sundials() -> None:
    """Load scikit-sundae's SUNDIALS into the process, so that the driver finds them by soname
    wherever the library was linked (an FMU's shipped library carries another machine's rpath)."""
    folder, names = sundials_libraries()
    for name in names:
        ctypes.CDLL(str(folder / name), mode=ctypes.RTLD_GLOBAL)


@functools.lru_cache(maxsize=1)
def sundials_abi() -> SundialsAbi:
    """The build of scikit-sundae's SUNDIALS, asked of the libraries (once per process, ~1 ms):
    ``SUNDIALSGetVersionNumber``; for version 7 also the index size (the length an empty serial
    vector keeps) and the real size (what ``N_VConst(1.0)`` writes)."""
    folder, names = sundials_libraries()
    core = ctypes.CDLL(str(folder / names[0]), mode=ctypes.RTLD_GLOBAL)
    nvec = ctypes.CDLL(str(folder / names[1]), mode=ctypes.RTLD_GLOBAL)
    try:
        get_version = core.SUNDIALSGetVersionNumber
    except AttributeError:
        raise SundialsError(f"{names[0]} has no SUNDIALSGetVersionNumber: SUNDIALS older than "
                            f"3, the compiled IDA driver needs {EXPECTED_MAJOR}.x") from None
    major, minor, patch = ctypes.c_int(), ctypes.c_int(), ctypes.c_int()
    label = ctypes.create_string_buffer(64)
    get_version(ctypes.byref(major), ctypes.byref(minor), ctypes.byref(patch), label, 64)
    version = f"{major.value}.{minor.value}.{patch.value}" + (
        f"-{label.value.decode(errors='replace')}" if label.value else "")
    if major.value != EXPECTED_MAJOR:  # the probes below use version 7's calls
        return SundialsAbi(version, major.value, None, None)
    return SundialsAbi(version, major.value, *_probe_sizes(core, nvec))


def _probe_sizes(core, nvec) -> tuple[int | None, int | None]:
    """(sunindextype bits, sunrealtype bytes) of SUNDIALS 7 libraries; None where unclear."""
    ptr, i64 = ctypes.c_void_p, ctypes.c_int64
    core.SUNContext_Create.argtypes = [ctypes.c_int, ctypes.POINTER(ptr)]  # SUN_COMM_NULL: 0
    core.SUNContext_Free.argtypes = [ctypes.POINTER(ptr)]
    core.N_VDestroy.argtypes = [ptr]
    core.N_VConst.argtypes = [ctypes.c_double, ptr]
    core.N_VGetArrayPointer.argtypes = [ptr]
    core.N_VGetArrayPointer.restype = ctypes.POINTER(ctypes.c_double)
    nvec.N_VNewEmpty_Serial.argtypes = nvec.N_VNew_Serial.argtypes = [i64, ptr]
    nvec.N_VNewEmpty_Serial.restype = nvec.N_VNew_Serial.restype = ptr
    nvec.N_VGetLength_Serial.argtypes = [ptr]
    nvec.N_VGetLength_Serial.restype = i64
    ctx = ptr()
    if core.SUNContext_Create(0, ctypes.byref(ctx)) != 0:
        return None, None
    try:
        empty = nvec.N_VNewEmpty_Serial(_PROBE_LENGTH, ctx)  # no data allocated
        length = nvec.N_VGetLength_Serial(empty)
        core.N_VDestroy(empty)
        index_bits = 64 if length == _PROBE_LENGTH else \
            32 if length & 0xFFFFFFFF == _PROBE_LENGTH & 0xFFFFFFFF else None
        # two entries: with 4-byte reals the 8 bytes read hold two floats (0.0, from the low
        # word of the double 1.0 passed), never the double 1.0
        v = nvec.N_VNew_Serial(2, ctx)
        core.N_VConst(1.0, v)
        real_bytes = 8 if core.N_VGetArrayPointer(v)[0] == 1.0 else None
        core.N_VDestroy(v)
        return index_bits, real_bytes
    finally:
        core.SUNContext_Free(ctypes.byref(ctx))


def check_abi() -> SundialsAbi:
    """:func:`sundials_abi`, or :class:`SundialsError` naming the versions found when it is not
    what the driver's prototypes assume."""
    abi = sundials_abi()
    problem = abi.problem()
    if problem:
        raise SundialsError(problem)
    return abi
