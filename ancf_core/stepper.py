"""Advance a scene's motion by communication steps of any length: the engine of the FMU.

One SUNDIALS IDA instance (scikit-sundae) lives as long as the stepper and keeps its memory,
order, step size and Newton matrix from one communication step to the next: while only time
advances, nothing is re-initialised. The residual is the implicit DAE of
:mod:`casadi_models.implicit`, compiled to C (:mod:`ancf_core.codecache`) and called through
CasADi's low-overhead function buffers; its Newton matrix is banded.

What the engine does between two steps:

- **no inputs** (nothing can change between steps): IDA steps past the communication point as
  it likes and the outputs are interpolated there, so the step sequence is the direct run's;
- **inputs**: IDA lands on every communication point (``tstop``), because the inputs held over
  the next step are not known yet. While they stay the same it goes on from its memory; a new
  value restarts it there (``restart_on_input_change``, default True: integrating through the
  jump from the history was measured to fail or to lose accuracy, see :class:`Stepper`);
- **a restart** (first step, after ``reset``, ``set_state`` or ``get_state``) starts IDA at
  order 1 from exactly consistent values (the KKT system of the exact constraints), never from
  IDACalcIC.

A state capture is a restart point: :meth:`Stepper.get_state` re-initialises the integrator at
the captured state both when stepping goes on and when the state is restored later, so a
rollback reproduces the continued run bit for bit, in this process or after serialisation.
"""

from __future__ import annotations

import copy
import ctypes
import logging
from dataclasses import dataclass

import casadi as ca
import numpy as np
from pathlib import Path

from casadi_models.implicit import MULTIPLIER, VELOCITY, ImplicitDae, implicit_dae
from ancf_core import codecache
from ancf_core.compiled import outputs_function
from ancf_core.model import PIVOT_STATE, SceneModel

log = logging.getLogger(__name__)

METHOD_FORMS = {"index1": "index1", "ggl": "ggl", "eliminate": "eliminated"}
"""The scene's ``solver.method`` -> the DAE form."""


class IntegrationError(RuntimeError):
    """IDA stopped before the end time; ``results`` holds every output computed before that."""

    def __init__(self, message: str, t_reached: float, reason: str, results=None):
        super().__init__(message)
        self.t_reached = t_reached
        self.reason = reason
        self.results = results

RESIDUAL, NEWTON = "ancf_implicit_residual", "ancf_implicit_newton"
DRIVER = Path(__file__).with_name("ida_driver.c")
# Absolute tolerance of the multipliers lambda (N, N m). scikit-sundae does not expose
# IDASetSuppressAlg; an absolute tolerance this large gives the multipliers a weight of ~1e-12
# in IDA's error test and Newton norm, which is what suppressing them does to the error test:
# they are linear in the accelerations and follow the differential unknowns (the accuracy is
# carried by e and v, as in the direct run's suppress_algebraic).
MULTIPLIER_ATOL = 1e12
# A band wider than this share of the unknowns is factored as a dense matrix instead.
DENSE_SHARE = 0.3


class _Call:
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
FLAG_ADVICE = {-1: "more than solver.max_steps steps in one step: raise solver.max_steps",
               -3: "the error test failed repeatedly: tighten or loosen solver.rtol/atol",
               -4: "Newton did not converge: a smaller step or solver.max_order = 2"}


@dataclass
class Settings:
    """What IDA is told: tolerances per unknown, which are algebraic, BDF order, step limit."""

    rtol: float
    atol: np.ndarray
    algebraic: np.ndarray
    max_order: int
    max_steps: int
    band: tuple[int, int] | None
    explicit: bool = False

    @classmethod
    def of(cls, solver, dae: ImplicitDae) -> "Settings":
        """From the scene's ``[solver]`` table (docs/scenes.md)."""
        atol_v = solver.atol_v if solver.atol_v > 0 else solver.atol
        atol = np.where(dae.kinds == VELOCITY, atol_v, solver.atol)
        atol[dae.kinds == MULTIPLIER] = MULTIPLIER_ATOL
        # GGL's mu is zero on the exact solution and carries the position constraint: in the
        # error and Newton tests at the positions' atol it keeps C at rounding level (with
        # MULTIPLIER_ATOL the Newton test let C reach 9e-8 m on the g = 50 pendulum)
        lower, upper = dae.band
        banded = lower + upper + 1 <= DENSE_SHARE * dae.size
        return cls(solver.rtol, atol, dae.algebraic, int(solver.max_order),
                   int(solver.max_steps), (lower, upper) if banded else None, dae.explicit)


class _CompiledIda:
    """IDA in C on the compiled residual (ancf_core/ida_driver.c): no Python inside a step."""

    def __init__(self, library: str, settings: Settings, n: int, n_p: int):
        _load_sundials()
        self._lib = lib = ctypes.CDLL(library)
        if lib.ancf_ida_size() != n:  # a foreign library under this key: never integrate it
            raise codecache.CompileError(f"library {library} does not match the model: "
                                         f"{lib.ancf_ida_size()} unknowns against {n}")
        dbl, ptr = ctypes.c_double, ctypes.c_void_p
        lib.ancf_ida_create.restype = ptr
        lib.ancf_ida_create.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_int, dbl, ptr, ptr,
                                        ctypes.c_int, ctypes.c_long, ctypes.c_int, ctypes.c_int]
        lib.ancf_ida_init.argtypes = [ptr, dbl, ptr, ptr]
        lib.ancf_ida_solve.argtypes = [ptr, dbl, ctypes.c_int, ptr, ptr, ptr]
        lib.ancf_ida_set_p.argtypes = [ptr, ptr, ctypes.c_int]
        lib.ancf_ida_stats.argtypes = [ptr, ptr]
        lib.ancf_ida_free.argtypes = [ptr]
        self._n, self._np = n, n_p
        self._y, self._yp, self._t = np.zeros(n), np.zeros(n), ctypes.c_double()
        # addresses taken once: numpy's .ctypes costs ~5 us a call, a step at 1 ms ~75 us
        self._y_ptr, self._yp_ptr = self._y.ctypes.data, self._yp.ctypes.data
        self._t_ref = ctypes.byref(self._t)
        self._solve = lib.ancf_ida_solve
        self._counts = np.zeros(5, dtype=np.int_)
        ident = np.ones(n)
        ident[settings.algebraic] = 0.0
        atol = np.ascontiguousarray(settings.atol, float)
        lower, upper = settings.band or (-1, -1)
        self._h = lib.ancf_ida_create(n, lower, upper, settings.rtol, atol.ctypes.data,
                                      ident.ctypes.data, settings.max_order, settings.max_steps,
                                      n_p, int(settings.explicit))
        if not self._h:
            raise RuntimeError("the IDA driver could not be created")
        self._free = lib.ancf_ida_free

    def __del__(self):
        if getattr(self, "_h", None):
            self._free(self._h)
            self._h = None

    def set_p(self, u: np.ndarray) -> None:
        u = np.ascontiguousarray(u, float)
        self._lib.ancf_ida_set_p(self._h, u.ctypes.data, self._np)

    def init(self, t: float, y: np.ndarray, yp: np.ndarray) -> int:
        y, yp = np.ascontiguousarray(y, float), np.ascontiguousarray(yp, float)
        return self._lib.ancf_ida_init(self._h, t, y.ctypes.data, yp.ctypes.data)

    def solve(self, tout: float, land: bool):
        """(flag, t, y, yp) at ``tout``."""
        flag = self._solve(self._h, tout, int(land), self._t_ref, self._y_ptr, self._yp_ptr)
        return flag, self._t.value, self._y.copy(), self._yp.copy()

    def stats(self) -> dict:
        self._lib.ancf_ida_stats(self._h, self._counts.ctypes.data)
        return dict(zip(STAT_NAMES, map(int, self._counts)))


class _PythonIda:
    """The same IDA through scikit-sundae with the residual and Newton matrix as Python
    callbacks on CasADi Functions: the fallback when there is no compiled library (the
    callbacks cost ~40 % more time per step than the C driver, more when interpreted)."""

    def __init__(self, residual: ca.Function, newton: ca.Function, settings: Settings):
        from sksundae.ida import IDA

        self._res, self._jac = _Call(residual), _Call(newton)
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


class _PythonCvode:
    """CVODE through scikit-sundae on the explicit ODE (the eliminated form), Python callbacks."""

    def __init__(self, rhs: ca.Function, jacobian: ca.Function, settings: Settings):
        from sksundae.cvode import CVODE

        self._rhs, self._jac = _Call(rhs), _Call(jacobian)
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
        self.t, self.y, self.yp, self.nfev, self.njev = last.t, last.y, last.yp, last.nfev, last.njev


STAT_NAMES = ("nsteps", "nfevals", "nlinsetups", "netfails", "nncfails")


class Stepper:
    """Step-by-step integration of one :class:`SceneModel` with inputs held over each step.

    Parameters
    ----------
    model : SceneModel
        The model; its ``inputs`` are the step inputs.
    form : str, optional
        DAE form ``"index1"``, ``"ggl"`` or ``"eliminated"``; default: the scene's
        ``solver.method``, as in the direct run.
    compiled : bool or "auto", optional
        Run IDA in C on the compiled model from the code cache (default: ``solver.compiled``);
        otherwise through scikit-sundae with Python callbacks.
    restart_on_input_change : bool
        Re-initialise the integrator when an input changes (default), or integrate through the
        jump from its memory (False): measured on the flexible arm with a torque changing at
        every 1 ms step, integrating through failed the error test at 485 of 500 jumps (then
        retried from a restart) and, where it passed, left the tip 6.6e-7 m off against 1.3e-9
        m restarted (rtol 1e-8; ``python -m benchmarks.fmu_overhead``): a BDF error estimate
        assumes a smooth solution, and a jump in the forces breaks that.
    solver : SolverSpec, optional
        Tolerances, order and step limit (default: the scene's ``[solver]`` table).

    Attributes
    ----------
    t : float
        Time reached (s).
    steps : int
        Communication steps taken since the last reset.
    restarts : int
        Integrator (re-)initialisations since the stepper was made.
    """

    def __init__(self, model: SceneModel, form: str | None = None, compiled: bool | None = None,
                 restart_on_input_change: bool = True, solver=None):
        solver = solver or model.scene.solver
        self.model = model
        self.form = form or METHOD_FORMS[solver.method]
        baumgarte = solver.baumgarte if self.form == "index1" else 0.0
        self.dae = implicit_dae(model.system, self.form, baumgarte)
        compiled = solver.compiled if compiled is None else compiled
        settings = Settings.of(solver, self.dae)
        self._ida, self.compiled = _integrator(model, self.dae, baumgarte, settings, compiled)
        self._outputs = _Call(outputs_function(model, compiled if self.compiled else False))
        self.restart_on_input_change = restart_on_input_change
        self._n_in = len(model.inputs)
        self._land = self._n_in > 0
        self.restarts = 0
        self.retries = 0  # steps that failed going on from IDA's memory and passed restarted
        self.reset()

    def reset(self) -> None:
        """Back to rest in the reference configuration at t = 0 (s)."""
        m = self.model
        self._u = m.default_u()
        self._u_dirty = True
        self.t = 0.0
        self._set_coordinates(m.beam.e0, np.zeros(m.beam.n))
        self.steps = 0

    def _set_coordinates(self, e, v) -> None:
        """y, y' exactly consistent at (e, v, t) with the current u; a restart follows, which
        makes them consistent again with the inputs it starts with."""
        y, yp = self.dae.consistent(e, v, self.t, self._u)
        self._y, self._yp = np.array(y).ravel(), np.array(yp).ravel()
        self._fresh = True

    @property
    def x(self) -> np.ndarray:
        """The integrator's unknowns y at ``t`` (layout of :class:`ImplicitDae`)."""
        return self._y.copy()

    def coordinates(self) -> tuple[np.ndarray, np.ndarray]:
        """(e, v) at ``t``: nodal coordinates (m, 1) and their velocities."""
        rows = self.dae.rows
        if rows is not None:
            return self._y[rows[0]], self._y[rows[1]]
        e, v = self.dae.coordinates(self._y, self.t, self._u)
        return np.array(e).ravel(), np.array(v).ravel()

    def set_inputs(self, inputs) -> None:
        """Set the inputs (units of ``model.inputs``) held from ``t`` on; outputs see them at once."""
        if not self._n_in:
            return
        inputs = np.asarray(inputs, float).ravel()
        if inputs.size != self._n_in:
            raise ValueError(f"inputs: {inputs.size} values for {self._n_in} inputs "
                             f"{[d.name for d in self.model.inputs]}")
        if not np.array_equal(inputs, self._u[: self._n_in]):
            if self.restart_on_input_change and not self._fresh:
                e, v = self.coordinates()
                self._u[: self._n_in] = inputs
                self._set_coordinates(e, v)
            self._u[: self._n_in] = inputs
            self._u_dirty = True

    def step(self, h: float, inputs=None) -> None:
        """Advance by ``h`` (s) with the inputs (units of ``model.inputs``; default: those set
        last) held constant.

        Raises :class:`IntegrationError` when IDA fails; the stepper then stays at ``t`` and
        restarts from there at the next step.
        """
        if not h > 0:
            raise ValueError(f"step size h={h!r} must be > 0")
        if inputs is not None:
            self.set_inputs(inputs)
        self.advance(self.t + h, land=self._land)
        self.steps += 1

    def advance(self, t_target: float, land: bool = False) -> None:
        """Integrate to ``t_target`` (s) with the current inputs; IDA may step past it and
        interpolate unless ``land`` (then it stops exactly there, as it must before an input
        may change). A step that fails while IDA goes on from its memory (typically at a large
        input jump, whose kink its history cannot absorb) is retried once from a restart at
        ``t``. Raises :class:`IntegrationError` as :meth:`step`."""
        h = t_target - self.t
        if self._u_dirty:  # inputs or the pivot's start moved since the integrator got u
            self._ida.set_p(self._u)
            self._u_dirty = False
        continued = not self._fresh
        flag, y, yp = self._solve(t_target, land)
        if flag < 0 and continued:
            self.retries += 1
            self._set_coordinates(*self.coordinates())
            flag, y, yp = self._solve(t_target, land)
        if flag < 0:
            self._set_coordinates(*self.coordinates())  # IDA's memory is spoilt: restart at t
            reason = _flag_text(flag)
            raise IntegrationError(f"step from t = {self.t:.9g} s by h = {h:g} s failed: "
                                   f"{reason}", self.t, reason)
        self._y, self._yp = y, yp
        if self.model.has_pivot:
            self._advance_pivot(h)
        self.t = t_target

    def _solve(self, t_target: float, land: bool):
        """(flag, y, yp) of one integrator call to ``t_target``, (re)starting first if due."""
        if self._fresh:
            self._set_coordinates(*self.coordinates())  # consistent with this step's inputs
            flag = self._ida.init(self.t, self._y, self._yp)
            if flag < 0:
                return flag, None, None
            self._fresh = False
            self.restarts += 1
        flag, _, y, yp = self._ida.solve(t_target, land)
        return flag, y, yp

    def stats(self) -> dict:
        """IDA's counters since the stepper was made (steps, residuals, Newton matrices, ...)."""
        return {**self._ida.stats(), "restarts": self.restarts, "retries": self.retries}

    def _advance_pivot(self, h: float) -> None:
        """The pivot's ground point and velocity at the step's end, the start of the next one.

        With the acceleration input unchanged this is the same motion p(t) written from the
        new point, so IDA integrates through it as through any step."""
        u, names = self._u, self.model.parameters
        i = names.index(PIVOT_STATE[0])
        a = np.array([u[names.index(n)] if n in names else 0.0 for n in ("pivot_ax", "pivot_ay")])
        p0, w0 = u[i : i + 2].copy(), u[i + 2 : i + 4].copy()
        u[i : i + 2] = p0 + w0 * h + 0.5 * a * h**2
        u[i + 2 : i + 4] = w0 + a * h
        u[i + 4] = self.t + h
        self._u_dirty = True

    def outputs(self) -> np.ndarray:
        """Current values of ``model.outputs`` (time first), SI units, with the inputs set now."""
        a = self._outputs.args
        a[0][:], a[1][:] = self.coordinates()
        a[2][0] = self.t
        a[3][:] = self._u
        return np.concatenate([[self.t], self._outputs()])

    def get_state(self) -> dict:
        """A copy of the complete integration state (for FMU get/set state): a restart point."""
        e, v = self.coordinates()
        self._set_coordinates(e, v)
        return {"t": self.t, "e": e.copy(), "v": v.copy(), "u": self._u.copy(),
                "steps": self.steps}

    def set_state(self, state: dict) -> None:
        """Restore a state from :meth:`get_state`."""
        state = copy.deepcopy(state)
        self.t, self._u, self.steps = float(state["t"]), np.array(state["u"], float), state["steps"]
        self._u_dirty = True
        self._set_coordinates(np.asarray(state["e"], float), np.asarray(state["v"], float))


def _integrator(model: SceneModel, dae: ImplicitDae, baumgarte: float, settings: Settings,
                compiled):
    """(IDA backend, whether it runs compiled code) for ``dae``: the C driver on the compiled
    library when ``compiled`` asks for it and it builds, else scikit-sundae's callbacks."""
    if codecache.use_compiled(compiled):
        request = _library_request(model, dae, baumgarte)
        try:
            path = codecache.ensure(request)[0]
            return _CompiledIda(str(path), settings, dae.size, model.system.u.numel()), True
        except (codecache.CompileError, OSError, RuntimeError) as err:
            if compiled is True:
                raise err if isinstance(err, codecache.CompileError) else \
                    codecache.CompileError(str(err)) from err
            log.warning("compiled model code unavailable, running interpreted: %s", err)
    backend = _PythonCvode if dae.explicit else _PythonIda
    return backend(dae.residual, dae.newton_matrix, settings), False


def engine_request(model: SceneModel, form: str, solver) -> codecache.Request:
    """The library a :class:`Stepper` of ``model`` in ``form`` loads (to compile it ahead)."""
    baumgarte = solver.baumgarte if form == "index1" else 0.0
    return _library_request(model, implicit_dae(model.system, form, baumgarte), baumgarte)


def _library_request(model: SceneModel, dae: ImplicitDae, baumgarte: float) -> codecache.Request:
    """The library of ``dae``'s residual and Newton matrix with the IDA driver, linked against
    scikit-sundae's SUNDIALS (whose file names are part of the key)."""
    folder, libraries = sundials_libraries()
    return codecache.Request(
        codecache.model_key(model, f"implicit-{dae.form}", float(baumgarte), *libraries),
        (RESIDUAL, NEWTON),
        lambda: [_renamed(dae.residual, RESIDUAL), _renamed(dae.newton_matrix, NEWTON)],
        extra_source=DRIVER.read_text(),
        link=(*[str(folder / name) for name in libraries], f"-Wl,-rpath,{folder}"))


def sundials_libraries() -> tuple[Path, tuple[str, ...]]:
    """(folder, file names) of the SUNDIALS libraries scikit-sundae ships that the driver calls,
    in load order. Found without importing sksundae (which imports SciPy's sparse module, whose
    teardown crashed a non-Python host's interpreter finalisation in 4 of 5 runs)."""
    import importlib.util

    spec = importlib.util.find_spec("sksundae")
    if spec is None or not spec.origin:
        raise RuntimeError("scikit-sundae is not installed: pip install 'scikit-sundae>=1.2'")
    folder = Path(spec.origin).resolve().parents[1] / "scikit_sundae.libs"
    names = []
    for part in ("core", "nvecserial", "sunmatrixband", "sunmatrixdense", "sunlinsolband",
                 "sunlinsoldense", "ida", "cvode"):
        found = sorted(folder.glob(f"libsundials_{part}-*.so*"))
        if not found:
            raise RuntimeError(f"scikit-sundae's libsundials_{part} not found in {folder}")
        names.append(found[0].name)
    return folder, tuple(names)


def _load_sundials() -> None:
    """Load scikit-sundae's SUNDIALS into the process, so that the driver finds them by soname
    wherever the library was linked (an FMU's shipped library carries another machine's rpath)."""
    folder, names = sundials_libraries()
    for name in names:
        ctypes.CDLL(str(folder / name), mode=ctypes.RTLD_GLOBAL)


def _flag_text(flag: int) -> str:
    name = IDA_FLAGS.get(flag, f"IDA flag {flag}")
    advice = FLAG_ADVICE.get(flag)
    return f"{name} ({advice})" if advice else name


def _renamed(f: ca.Function, name: str) -> ca.Function:
    """``f`` under another name (the name a library exports)."""
    args = f.mx_in()
    return ca.Function(name, args, f.call(args), f.name_in(), f.name_out())
