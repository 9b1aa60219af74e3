"""The integrator backends of the stepping engine (:mod:`ancf_core.engine.stepper`): SUNDIALS IDA,
or CVODE for an explicit ODE, in C through ``ida_driver.c`` on the compiled model, or through
scikit-sundae with Python callbacks on CasADi Functions. Both take the same :class:`Settings`
and answer the same calls: ``set_p``, ``init``, ``solve``, ``stats``, as do the one-step
integrators of :mod:`ancf_core.engine.onestep` (``solver.integrator`` "bathe",
"generalized_alpha").
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from casadi_models.implicit import CORRECTION, MULTIPLIER, VELOCITY, ImplicitDae
from ancf_core.engine import codecache
from ancf_core.engine.sundials import check_abi, load_sundials

# Absolute tolerance of the multipliers lambda (N, N m). scikit-sundae does not expose
# IDASetSuppressAlg; an absolute tolerance this large gives the multipliers a weight of ~1e-12
# in IDA's error test and Newton norm, which is what suppressing them does to the error test:
# they are linear in the accelerations and follow the differential unknowns (the accuracy is
# carried by e and v, as in the direct run's suppress_algebraic).
MULTIPLIER_ATOL = 1e12
# Absolute tolerance of GGL's mu over the positions' atol. mu is zero on the exact solution and
# carries the position constraint. At the positions' atol its noise failed IDA's error test on
# 98 % of the slider-crank's steps (8 cable elements, 0.01 s: 40268 steps, 30 s interpreted);
# at 10 atol 802 steps (0.12 s), the g = 50 pendulum's residual unchanged (6e-12 m); at 100 atol
# that residual grew to 9e-11 m, out of the test (MULTIPLIER_ATOL) to 1.4e-8 m (measured).
CORRECTION_ATOL_FACTOR = 10.0
# A band wider than this share of the unknowns is factored as a dense matrix instead.
DENSE_SHARE = 0.3


class Call:
    """A CasADi Function called through its buffer: inputs and outputs are fixed NumPy arrays,
    filled in place (a call costs ~1 us over the function's own work, against ~10-150 us
    through ``Function.__call__`` with NumPy arguments)."""

    def __init__(self, f: ca.Function):
        self.args = [np.zeros(f.nnz_in(i)) for i in range(f.n_in())]
        self.out = np.zeros(f.nnz_out(0))
        self._buffer, self._eval = f.buffer()
        for i, a in enumerate(self.args):
            self._buffer.set_arg(i, memoryview(a))
        self._buffer.set_res(0, memoryview(self.out))

    def __call__(self) -> np.ndarray:
        self._eval()
        return self.out


IDA_FLAGS = {-1: "IDA_TOO_MUCH_WORK", -2: "IDA_TOO_MUCH_ACC", -3: "IDA_ERR_FAIL",
             -4: "IDA_CONV_FAIL", -5: "IDA_LINIT_FAIL", -6: "IDA_LSETUP_FAIL",
             -7: "IDA_LSOLVE_FAIL", -8: "IDA_RES_FAIL", -9: "IDA_REP_RES_ERR",
             -12: "IDA_FIRST_RES_FAIL", -14: "IDA_NO_RECOVERY", -22: "IDA_ILL_INPUT",
             -24: "IDA_BAD_EWT", -26: "IDA_BAD_T"}
STAT_NAMES = ("nsteps", "nfevals", "nlinsetups", "netfails", "nncfails")
"""IDA's counters, as every IDA backend's ``stats`` names them."""
# What each flag asks the user to change in the scene is the run room's (ancf_core.run.advice,
# keyed by these names): the engine reports what failed, the run says what to do about it.


@dataclass
class Settings:
    """What the integrator is told: tolerances per unknown, which are algebraic, BDF order, step
    limit; for a one-step integrator (``integrator`` not "ida") also its spectral radius
    ``rho_inf``, fixed ``step`` (s, None: adaptive) and where the positions its error test
    measures and their velocities are in y (``ImplicitDae.rows``)."""

    rtol: float
    atol: np.ndarray
    algebraic: np.ndarray
    max_order: int
    max_steps: int
    band: tuple[int, int] | None
    explicit: bool = False
    integrator: str = "ida"
    rho_inf: float = 0.6
    step: float | None = None
    positions: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    velocities: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    damping_slot: int = -1  # the damping time's entry of p (adaptive Bathe's weights), -1: none
    horizon: float = 1.0  # s, the run's duration those weights assume
    z_exact: bool = False  # ImplicitDae.z_exact: the consistency solve takes one Newton step

    @classmethod
    def of(cls, solver, dae: ImplicitDae) -> "Settings":
        """From :class:`ancf_core.engine.options.SolverOptions` (docs/scenes.md, ``[solver]``)."""
        atol_v = solver.atol_v if solver.atol_v > 0 else solver.atol
        atol = np.where(dae.kinds == VELOCITY, atol_v, solver.atol)
        atol[dae.kinds == MULTIPLIER] = MULTIPLIER_ATOL
        atol[dae.kinds == CORRECTION] = CORRECTION_ATOL_FACTOR * solver.atol
        lower, upper = dae.band
        banded = lower + upper + 1 <= DENSE_SHARE * dae.size
        return cls(solver.rtol, atol, dae.algebraic, int(solver.max_order),
                   int(solver.max_steps), (lower, upper) if banded else None, dae.explicit,
                   solver.integrator, float(solver.rho_inf), solver.step,
                   *(dae.rows or (np.zeros(0, int),) * 2), z_exact=dae.z_exact)


class CompiledDriver:
    """What the C drivers' wrappers share (:class:`CompiledIda`,
    :class:`ancf_core.engine.onestep_compiled.CompiledOneStep`): loading and checking the
    library, the calls every driver has (``PREFIX_create``, ``_init``, ``_solve``, ``_set_p``,
    ``_stats``, ``_free``), the state buffers, the handle's check at creation and its release,
    and the size checks of what is passed in."""

    _h = None
    PREFIX = ""
    """The driver's C functions are ``PREFIX_create``, ``PREFIX_init``, ..."""
    STAT_NAMES: tuple[str, ...] = ()
    """Names of the counters ``PREFIX_stats`` writes, in its order."""

    def _open(self, library: str, n: int, n_p: int) -> ctypes.CDLL:
        """Load ``library`` for ``n`` unknowns and ``n_p`` parameters and declare the calls
        every driver has; CompileError when the library's model has another size."""
        load_sundials()
        check_abi()  # the driver's prototypes hold for this SUNDIALS only
        self._lib = lib = ctypes.CDLL(library)
        if lib.ancf_ida_size() != n:  # a foreign library under this key: never integrate it
            raise codecache.CompileError(f"library {library} does not match the model: "
                                         f"{lib.ancf_ida_size()} unknowns against {n}")
        dbl, ptr, i32 = ctypes.c_double, ctypes.c_void_p, ctypes.c_int
        self._create = self._call("create", None, ptr)
        self._init = self._call("init", [ptr, dbl, ptr, ptr])
        self._solve = self._call("solve", [ptr, dbl, i32, ptr, ptr, ptr])
        self._set_p = self._call("set_p", [ptr, ptr, i32], i32)
        self._stats = self._call("stats", [ptr, ptr], None)
        self._free = self._call("free", [ptr], None)
        self._n, self._np = n, n_p
        self._y, self._yp, self._t = np.zeros(n), np.zeros(n), ctypes.c_double()
        # addresses taken once: numpy's .ctypes costs ~5 us a call, a step at 1 ms ~75 us
        self._y_ptr, self._yp_ptr = self._y.ctypes.data, self._yp.ctypes.data
        self._t_ref = ctypes.byref(self._t)
        self._counts = np.zeros(len(self.STAT_NAMES), dtype=np.int_)
        self._u = np.zeros(n_p)  # set_p's, its address taken once too (an input change a step)
        self._u_ptr = self._u.ctypes.data
        return lib

    def _call(self, name: str, argtypes, restype=ctypes.c_int):
        """The library's ``PREFIX_name`` with these ctypes argument and result types (a C int,
        ctypes' default, unless given; None: void)."""
        f = getattr(self._lib, f"{self.PREFIX}_{name}")
        if argtypes is not None:
            f.argtypes = argtypes
        f.restype = restype
        return f

    def _atol(self, settings) -> np.ndarray:
        """``settings.atol`` as the contiguous vector of n tolerances the C side reads."""
        atol = np.ascontiguousarray(settings.atol, float)
        if atol.shape != (self._n,):
            raise ValueError(f"settings.atol: {atol.size} tolerances for {self._n} unknowns")
        return atol

    def _created(self, handle, why, what: str, library: str) -> None:
        """Keep ``handle``, or raise RuntimeError with the driver's reason (``why``, a buffer
        the C side wrote which call failed into)."""
        if not handle:
            raise RuntimeError(f"the {what} driver of {library} could not be created: "
                               f"{why.value.decode(errors='replace') or 'no reason given'}")
        self._h = handle

    def __del__(self):
        if getattr(self, "_h", None):
            self._free(self._h)
            self._h = None

    def set_p(self, u: np.ndarray) -> None:
        """The model's parameter vector u (units of ``model.u_names``) from now on."""
        u = np.asarray(u, float).ravel()
        if u.size != self._np:  # the C side would read or write past the vector
            raise ValueError(f"parameter vector u: {u.size} values, the compiled model expects "
                             f"{self._np}")
        self._u[:] = u
        self._set_p(self._h, self._u_ptr, self._np)

    def init(self, t: float, y: np.ndarray, yp: np.ndarray) -> int:
        """(Re)start at t (s) from consistent (y, y')."""
        y, yp = np.ascontiguousarray(y, float).ravel(), np.ascontiguousarray(yp, float).ravel()
        if y.size != self._n or yp.size != self._n:
            raise ValueError(f"initial state: y has {y.size} and yp {yp.size} values, the "
                             f"compiled model expects {self._n}")
        return self._init(self._h, t, y.ctypes.data, yp.ctypes.data)

    def solve(self, tout: float, land: bool = True):
        """(flag, t, y, yp) at ``tout`` (s); landed on exactly when ``land``."""
        flag = self._solve(self._h, tout, int(land), self._t_ref, self._y_ptr, self._yp_ptr)
        return flag, self._t.value, self._y.copy(), self._yp.copy()

    def stats(self) -> dict:
        """The driver's counters by name (:attr:`STAT_NAMES`)."""
        self._stats(self._h, self._counts.ctypes.data)
        return dict(zip(self.STAT_NAMES, map(int, self._counts)))


class CompiledIda(CompiledDriver):
    """IDA in C on the compiled residual (ancf_core/engine/ida_driver.c): no Python inside a
    step."""

    PREFIX = "ancf_ida"
    STAT_NAMES = STAT_NAMES

    def __init__(self, library: str, settings: Settings, n: int, n_p: int):
        self._open(library, n, n_p)
        dbl, ptr, i32 = ctypes.c_double, ctypes.c_void_p, ctypes.c_int
        self._create.argtypes = [i32, i32, i32, dbl, ptr, ptr, i32, ctypes.c_long, i32, i32,
                                 ctypes.c_char_p, i32]
        ident = np.ones(n)
        ident[settings.algebraic] = 0.0
        atol = self._atol(settings)
        lower, upper = settings.band or (-1, -1)
        why = ctypes.create_string_buffer(512)
        self._created(self._create(n, lower, upper, settings.rtol, atol.ctypes.data,
                                   ident.ctypes.data, settings.max_order, settings.max_steps,
                                   n_p, int(settings.explicit), why, len(why)),
                      why, "IDA", library)


class PythonIda:
    """The same IDA through scikit-sundae with the residual and Newton matrix as Python
    callbacks on CasADi Functions: the fallback when there is no compiled library (the
    callbacks cost ~40 % more time per step than the C driver, more when interpreted)."""

    def __init__(self, residual: ca.Function, newton: ca.Function, settings: Settings):
        from sksundae.ida import IDA

        self._res, self._jac = Call(residual), Call(newton)
        rows, cols = newton.sparsity_out(0).get_triplet()
        self._rows, self._cols = np.array(rows), np.array(cols)
        options = dict(rtol=settings.rtol, atol=settings.atol, jacfn=self._newton,
                       algebraic_idx=settings.algebraic.tolist() or None,
                       max_order=settings.max_order, max_num_steps=settings.max_steps)
        if settings.band:
            options.update(linsolver="band", lband=settings.band[0], uband=settings.band[1])
        self._ida = IDA(self._residual, **options)
        self._nfev = self._njev = self._nsteps = 0
        self._max_steps = settings.max_steps

    def _residual(self, t, y, yp, res) -> None:
        r = self._res.args
        r[0][0] = t
        r[1][:] = y
        r[2][:] = yp
        res[:] = self._res()

    def _newton(self, t, y, yp, res, cj, JJ) -> None:
        a = self._jac.args
        a[0][0] = t
        a[1][:] = y
        a[2][:] = yp
        a[4][0] = cj
        JJ[self._rows, self._cols] = self._jac()

    def set_p(self, u: np.ndarray) -> None:
        self._res.args[3][:] = u
        self._jac.args[3][:] = u

    def init(self, t: float, y: np.ndarray, yp: np.ndarray) -> int:
        out = self._ida.init_step(t, y, yp)
        self._tn = t
        return 0 if out.success else out.status

    def solve(self, tout: float, land: bool):
        out, self._nsteps, self._tn = _one_step_at_a_time(self._ida, tout, land, self._nsteps,
                                                          self._max_steps, self._tn)
        self._nfev, self._njev = out.nfev, out.njev
        return (0 if out.success else out.status), out.t, out.y, out.yp

    def stats(self) -> dict:
        return {"nsteps": self._nsteps, "nfevals": int(self._nfev), "nlinsetups": int(self._njev)}


class PythonCvode:
    """CVODE through scikit-sundae on the explicit ODE (the eliminated form), Python callbacks."""

    def __init__(self, rhs: ca.Function, jacobian: ca.Function, settings: Settings):
        from sksundae.cvode import CVODE

        self._rhs, self._jac = Call(rhs), Call(jacobian)
        rows, cols = jacobian.sparsity_out(0).get_triplet()
        self._rows, self._cols = np.array(rows), np.array(cols)
        self._cvode = CVODE(self._f, method="BDF", jacfn=self._jacobian, rtol=settings.rtol,
                            atol=settings.atol, max_order=settings.max_order,
                            max_num_steps=settings.max_steps, linsolver="dense")
        self._nfev = self._njev = self._nsteps = 0
        self._max_steps = settings.max_steps

    def _f(self, t, x, xdot) -> None:
        r = self._rhs.args
        r[0][0] = t
        r[1][:] = x
        xdot[:] = self._rhs()

    def _jacobian(self, t, x, fx, JJ) -> None:
        a = self._jac.args
        a[0][0] = t
        a[1][:] = x
        JJ[self._rows, self._cols] = self._jac()

    def set_p(self, u: np.ndarray) -> None:
        self._rhs.args[2][:] = u
        self._jac.args[2][:] = u

    def init(self, t: float, y: np.ndarray, yp: np.ndarray) -> int:
        out = self._cvode.init_step(t, y)
        self._tn = t
        return 0 if out.success else out.status

    def solve(self, tout: float, land: bool):
        out, self._nsteps, self._tn = _one_step_at_a_time(self._cvode, tout, land, self._nsteps,
                                                          self._max_steps, self._tn)
        self._nfev, self._njev = out.nfev, out.njev
        xdot = np.zeros_like(out.y)
        self._f(out.t, out.y, xdot)
        return (0 if out.success else out.status), out.t, out.y, xdot

    def stats(self) -> dict:
        return {"nsteps": self._nsteps, "nfevals": int(self._nfev), "nlinsetups": int(self._njev)}


def _one_step_at_a_time(solver, tout: float, land: bool, nsteps: int, max_steps: int,
                        tn: float):
    """scikit-sundae's step to ``tout`` as IDA/CVODE's normal mode does it, one internal step at
    a time to count them (its results carry no step count): steps while the integrator's time
    ``tn`` is short of ``tout``, then interpolates. Returns (result at tout, steps so far, tn).
    More than ``max_steps`` steps fail as IDA_TOO_MUCH_WORK, as the normal mode's limit does."""
    tstop = tout if land else None
    taken = 0
    while tn < tout:
        if taken == max_steps:
            return _TooMuchWork(out), nsteps, tn
        out = solver.step(tout, method="onestep", tstop=tstop)
        if not out.success:
            return out, nsteps, tn
        if out.t > tn:  # a call can return at tn itself, without a step (after interpolating)
            nsteps += 1
        taken, tn = taken + 1, out.t
    out = solver.step(tout)  # at or inside the last step: interpolates
    return out, nsteps, tn


class _TooMuchWork:
    """A failed result: more than max_steps steps to the output (IDA_TOO_MUCH_WORK)."""

    success, status = False, -1

    def __init__(self, last):
        self.t, self.y, self.yp = last.t, last.y, last.yp
        self.nfev, self.njev = last.nfev, last.njev


def flag_text(flag: int) -> str:
    """A SUNDIALS flag's name (``IDA_CONV_FAIL``), or ``IDA flag <n>`` for one not in
    :data:`IDA_FLAGS`; :func:`ancf_core.run.advice.with_flag_advice` adds what to change."""
    return IDA_FLAGS.get(flag, f"IDA flag {flag}")
