"""The C of a standalone FMU's binary: the model's CasADi-generated functions, the engine's C
drivers, the tables of :mod:`fmu.standalone_tables` and the FMI layer ``fmu/fmi2_cosim.c``, in
one translation unit compiled into one library linked against the SUNDIALS libraries shipped
beside it (``-Wl,-rpath,'$ORIGIN'``).

The functions generated here are the engine's (:func:`ancf_core.engine.stepper.engine_request`
generates the same residual and Newton matrix under the same names, which the drivers call)
plus those a :class:`ancf_core.engine.stepper.Stepper` evaluates in Python: the exactly
consistent (y, y') of the KKT system (``ancf_consistent``), the coordinates of y
(``ancf_coordinates``) and the outputs (``ancf_outputs``,
:func:`ancf_core.engine.compiled.state_outputs`).
CasADi writes their linear solves (QR) as plain C, so the library needs no CasADi at run time.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import casadi as ca

from ancf_core.engine import codecache
from ancf_core.engine.compiled import state_outputs
from ancf_core.engine.stepper import DRIVER, NEWTON, ONESTEP_DRIVER, RESIDUAL

COSIM = Path(__file__).with_name("fmi2_cosim.c")
CONSISTENT, COORDINATES, OUTPUTS = "ancf_consistent", "ancf_coordinates", "ancf_outputs"
FLAGS = ("-O1", "-fPIC", "-shared", "-fvisibility=hidden", "-Wl,-Bsymbolic")
"""-O1 as the engine's libraries (:data:`ancf_core.engine.codecache.FLAGS`); hidden symbols and
-Bsymbolic: only the fmi2 functions are exported, and two FMUs (or an FMU and the engine's own
library) in one process never bind each other's ``ancf_*`` or CasADi symbols."""


def renamed(f: ca.Function, name: str, dense: bool = False) -> ca.Function:
    """``f`` under another name (the name the C calls it by); ``dense``: its outputs densified
    (the C reads them as plain arrays: the eliminated form's velocities have structural zeros,
    which CasADi's C would leave out)."""
    args = f.mx_in()
    out = f.call(args)
    return ca.Function(name, args, [ca.densify(o) for o in out] if dense else out,
                       f.name_in(), f.name_out())


def model_functions(model, dae) -> list[ca.Function]:
    """The Functions the standalone binary calls, under their C names (the drivers read the
    Newton matrix's pattern, the others are dense)."""
    return [renamed(dae.residual, RESIDUAL, dense=True), renamed(dae.newton_matrix, NEWTON),
            renamed(dae.consistent, CONSISTENT, True), renamed(dae.coordinates, COORDINATES, True),
            renamed(state_outputs(model), OUTPUTS, True)]


def write_source(folder: Path, model, dae, tables: str, headers: Path) -> Path:
    """The complete C source of the binary in ``folder``: generated functions, drivers, tables,
    FMI layer; ``headers``: the FMI 2.0 headers' folder (fmpy ships them)."""
    cg = ca.CodeGenerator("ancf_standalone_model.c", {"with_header": False})
    for f in model_functions(model, dae):
        sparse = [f.name_in(i) for i in range(f.n_in()) if not f.sparsity_in(i).is_dense()]
        if sparse:  # the C passes plain arrays
            raise ValueError(f"{f.name()}: inputs {sparse} are sparse; the C passes them dense")
        cg.add(f)
    cg.generate(str(folder) + "/")
    source = folder / "ancf_standalone_model.c"
    parts = [source.read_text(), DRIVER.read_text(), ONESTEP_DRIVER.read_text(), tables,
             f'#include "{headers / "fmi2Functions.h"}"\n', COSIM.read_text()]
    source.write_text("\n".join(parts))
    return source


def compile_library(source: Path, target: Path, sundials: list[Path]) -> None:
    """Compile ``source`` into ``target`` linked against the ``sundials`` libraries (as copied
    beside it: found at run time through ``$ORIGIN``). Raises
    :class:`ancf_core.engine.codecache.CompileError` with the compiler's output."""
    cc = codecache.compiler()
    if cc is None:
        raise codecache.CompileError("a standalone FMU needs a C compiler (gcc, cc or $CC) at "
                                     "build time; none found")
    args = [cc, *FLAGS, str(source), "-o", str(target), *map(str, sundials), "-lm",
            "-Wl,-rpath,$ORIGIN", "-Wl,--disable-new-dtags"]
    proc = subprocess.run(args, capture_output=True, text=True)
    if proc.returncode:
        raise codecache.CompileError(f"{cc} exited with {proc.returncode} on the standalone "
                                     f"FMU's C:\n{proc.stdout[-2000:]}{proc.stderr[-3000:]}")
