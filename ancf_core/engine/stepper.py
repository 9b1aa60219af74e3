"""Advance a scene's motion by communication steps of any length: the engine of the FMU.

One SUNDIALS IDA instance (CVODE for the eliminated form) lives as long as the stepper and keeps
its memory, order, step size and Newton matrix from one communication step to the next: while
only time advances, nothing is re-initialised. It integrates the implicit DAE of
:mod:`casadi_models.implicit`, compiled to C (:mod:`ancf_core.engine.codecache`), in C through
``ida_driver.c``, or through scikit-sundae's Python callbacks when nothing is compiled
(:mod:`ancf_core.engine.backends`); its Newton matrix is banded. Runs
(:mod:`ancf_core.engine.integrate`) and the FMU step the same engine.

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

With ``solver.integrator`` "bathe" or "generalized_alpha" a one-step integrator
(:mod:`ancf_core.engine.onestep`, in C through ``onestep_driver.c``) takes IDA's place on the
same residual and Newton matrix: it keeps only (y, y') between steps. Bathe lands on a
communication point only after an input changed at the step's start (a master that changes
them will likely do so again); while they are held it steps past and interpolates
(:mod:`ancf_core.engine.onestep_dense`), and a change at a point it stepped past first takes it
back there on its own path (``rewind``: the last step's start, one step to the point), not from
the interpolant. Generalized-alpha lands on every point. At an input change nothing is
restarted: in the index-1 form the driver makes y' and the multipliers consistent with the new
inputs (one linear solve, in C when compiled) and goes on with its Newton matrix; the GGL form
restarts from the KKT system.

A state capture is a restart point: :meth:`Stepper.get_state` re-initialises the integrator at
the captured state both when stepping goes on and when the state is restored later, so a
rollback reproduces the continued run bit for bit, in this process or after serialisation.
"""

from __future__ import annotations

import copy
import logging
from dataclasses import replace
from pathlib import Path
from typing import Callable, Iterable

import casadi as ca
import numpy as np

from casadi_models.implicit import ImplicitDae, implicit_dae
from ancf_core.engine import codecache
from ancf_core.engine.backends import (Settings, Call, CompiledIda, PythonCvode, PythonIda,
                                       flag_text)
from ancf_core.engine.compiled import outputs_function
from ancf_core.engine.onestep import BATHE, GENERALIZED_ALPHA, ONE_STEP, PythonOneStep
from ancf_core.engine.onestep_compiled import CompiledOneStep
from ancf_core.engine.onestep_damping import damped_modes
from ancf_core.engine.options import SolverOptions
from ancf_core.engine.sundials import check_abi, sundials_libraries
from ancf_core.model.build import SceneModel

log = logging.getLogger(__name__)


class IntegrationError(RuntimeError):
    """IDA stopped before the end time; ``results`` holds every output computed before that."""

    def __init__(self, message: str, t_reached: float, reason: str, results=None):
        super().__init__(message)
        self.t_reached = t_reached
        self.reason = reason
        self.results = results


RESIDUAL, NEWTON = "ancf_implicit_residual", "ancf_implicit_newton"
DRIVER = Path(__file__).with_name("ida_driver.c")
ONESTEP_DRIVER = Path(__file__).with_name("onestep_driver.c")  # appended after DRIVER, uses it


class Stepper:
    """Step-by-step integration of one :class:`SceneModel` with inputs held over each step.

    Parameters
    ----------
    model : SceneModel
        The model; its ``inputs`` are the step inputs.
    options : SolverOptions
        DAE form, tolerances, order, step limit and whether IDA runs in C on the compiled model
        from the code cache (else through scikit-sundae with Python callbacks); a scene's
        ``[solver]`` table gives them: ``SolverOptions.of(scene)``.
    restart_on_input_change : bool
        Re-initialise IDA when an input changes (default), or integrate through the jump from
        its memory (False: on the flexible arm with a torque changed every 1 ms it failed the
        error test at 485 of 500 jumps, and left the tip 6.6e-7 m off against 1.3e-9 m
        restarted, rtol 1e-8; a BDF estimate assumes a smooth solution). A one-step integrator
        (index-1 form) goes on: y', multipliers made consistent (``consistent``).
    shipped : iterable of Path
        Read-only folders of libraries compiled ahead (an FMU's resources/lib), searched before
        the code cache (:func:`ancf_core.engine.codecache.ensure`).

    Attributes
    ----------
    t : float
        Time reached (s).
    steps : int
        Communication steps taken since the last reset.
    restarts : int
        Integrator (re-)initialisations since the stepper was made.
    one_step : bool
        A one-step integrator (a run lands it on its output times).
    """

    def __init__(self, model: SceneModel, options: SolverOptions,
                 restart_on_input_change: bool = True, shipped: Iterable[Path] = ()):
        self.model, self.options = model, options
        self.form = options.method
        baumgarte = options.index1_baumgarte
        self.dae = implicit_dae(model.system, self.form, baumgarte)
        settings = replace(Settings.of(options, self.dae), **damped_modes(model))
        problem = _one_step_problem(settings, self.form)
        if problem:
            raise ValueError(problem)
        shipped = tuple(shipped)
        self._ida, self.compiled = _integrator(model, self.dae, baumgarte, settings,
                                               options.compiled, shipped)
        self._outputs = Call(outputs_function(model, options.compiled if self.compiled else False,
                                              shipped=shipped))
        self.restart_on_input_change = restart_on_input_change
        # a one-step integrator keeps nothing an input change spoils (y', multipliers made
        # consistent in the driver); the GGL form's matrix for that is singular: it restarts
        self._jump_in_place = (restart_on_input_change and settings.integrator in ONE_STEP
                               and self.form == "index1")
        self._n_in = len(model.inputs)
        self._land = self._n_in > 0
        self.one_step = settings.integrator in ONE_STEP
        # Bathe steps past a communication point while the inputs are held (_past: self._y is
        # interpolated) and lands only after a change (_changed since the last step)
        self._lazy, self._past, self._changed = settings.integrator == BATHE, False, False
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
        """y, y' exactly consistent at (e, v, t) with the current u; a restart follows."""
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
        """Set the inputs (units of ``model.inputs``) held from ``t`` on; outputs see them at
        once."""
        if not self._n_in:
            return
        inputs = np.asarray(inputs, float).ravel()
        if inputs.size != self._n_in:
            raise ValueError(f"inputs: {inputs.size} values for {self._n_in} inputs "
                             f"{[d.name for d in self.model.inputs]}")
        if not np.array_equal(inputs, self._u[: self._n_in]):
            self._changed = True
            if self._past and not self._fresh:
                self._on_path()
            if self._jump_in_place and not self._fresh:
                self._u[: self._n_in] = inputs
                self._consistent_in_place()  # the integrator has u now: not dirty
                return
            if self.restart_on_input_change and not self._fresh:
                e, v = self.coordinates()
                self._u[: self._n_in] = inputs
                self._set_coordinates(e, v)
            self._u[: self._n_in] = inputs
            self._u_dirty = True

    def _on_path(self) -> None:
        """y, y' at ``t`` on the integrator's path (``rewind``), else a restart from there."""
        flag, y, yp = self._ida.rewind(self.t)
        self._past = False
        if flag < 0:
            self._set_coordinates(*self.coordinates())
        else:
            self._y, self._yp = y, yp

    def _consistent_in_place(self) -> None:
        """y', multipliers consistent with the new u at ``t`` from the one-step backend, in C
        when compiled; positions and velocities stay (they do not jump) and the integrator goes
        on. Should that fail, a restart from the KKT system follows instead."""
        self._ida.set_p(self._u)
        self._u_dirty = False
        flag, y, yp = self._ida.consistent(self.t, self._y, self._yp)
        if flag < 0:
            self._set_coordinates(*self.coordinates())
        else:
            self._y, self._yp = y, yp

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
        self.advance(self.t + h, land=self._land and (self._changed or not self._lazy))
        self._changed = False
        self.steps += 1

    def advance(self, t_target: float, land: bool = False) -> None:
        """Integrate to ``t_target`` (s, not before ``t``) with the current inputs; IDA (Bathe)
        may step past it and interpolate unless ``land``. A step that fails going on from memory
        is retried once from a restart at ``t``. Raises :class:`IntegrationError` as ``step``."""
        if not t_target >= self.t:  # NaN too
            raise ValueError(f"t_target = {t_target!r} s: before the stepper's t = {self.t!r} s")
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
            reason = flag_text(flag)
            raise IntegrationError(f"step from t = {self.t:.9g} s by h = {h:g} s failed: "
                                   f"{reason}", self.t, reason)
        self._y, self._yp = y, yp
        self._past = self._lazy and not land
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
        u, slots = self._u, self.model.pivot
        at, speed = list(slots.position), list(slots.velocity)
        a = np.array([0.0 if i is None else u[i] for i in slots.acceleration])
        p0, w0 = u[at], u[speed]  # copies (fancy indexing)
        u[at] = p0 + w0 * h + 0.5 * a * h**2
        u[speed] = w0 + a * h
        u[slots.start] = self.t + h
        self._u_dirty = True

    def outputs(self) -> np.ndarray:
        """Current values of ``model.outputs`` (time first), SI units, with the inputs set now."""
        a = self._outputs.args
        a[0][:], a[1][:] = self.coordinates()
        a[2][0], a[3][:] = self.t, self._u
        out = np.empty(self._outputs.out.size + 1)  # not concatenate: 0.5 us of an FMU step
        out[0], out[1:] = self.t, self._outputs()
        return out

    def get_state(self) -> dict:
        """A copy of the complete integration state (for FMU get/set state): a restart point."""
        e, v = self.coordinates()
        self._set_coordinates(e, v)
        state = dict(t=self.t, e=e.copy(), v=v.copy(), u=self._u.copy(), steps=self.steps)
        if self.one_step:  # what a restart keeps: the step the controller plans next (s)
            state["h"] = self._ida.step_size
        return state

    def set_state(self, state: dict) -> None:
        """Restore a state from :meth:`get_state`."""
        state = copy.deepcopy(state)
        self.t, self._u, self.steps = float(state["t"]), np.array(state["u"], float), state["steps"]
        self._u_dirty = True
        if self.one_step and "h" in state:
            self._ida.step_size = state["h"]
        self._set_coordinates(np.asarray(state["e"], float), np.asarray(state["v"], float))


def _integrator(model: SceneModel, dae: ImplicitDae, baumgarte: float, settings: Settings,
                compiled, shipped: tuple[Path, ...]):
    """(IDA backend, whether it runs compiled code) for ``dae``: the C driver on the compiled
    library (from the ``shipped`` folders or the cache) when ``compiled`` asks for it and it
    builds, else scikit-sundae's callbacks.

    With ``compiled = "auto"`` any failure of the compiled path (the SUNDIALS build, the driver's
    source, the compiler, the library) is a logged warning and an interpreted run; with True it
    is a :class:`codecache.CompileError`. An unusable ``$ANCF_CACHE_DIR`` is an error either way
    (:class:`codecache.CacheFolderError`)."""
    if codecache.use_compiled(compiled):
        try:
            check_abi()  # before compiling: a library for another ABI would be of no use
            request = _library_request(model, dae.form, baumgarte, lambda: dae)
            path = codecache.ensure(request, shipped=shipped)[0]
            backend = CompiledOneStep if settings.integrator in ONE_STEP else CompiledIda
            return backend(str(path), settings, dae.size, model.system.u.numel()), True
        except codecache.CacheFolderError:
            raise
        except Exception as err:  # noqa: BLE001 - whatever fails, the interpreted engine runs
            if compiled is True:
                if isinstance(err, codecache.CompileError):
                    raise
                raise codecache.CompileError(f"compiled model code unavailable: {err}") from err
            log.warning("compiled model code unavailable, running interpreted: %s", err)
    elif compiled == "auto" and codecache.compiler() is None:  # "auto" asked for compiled code
        log.warning("no C compiler (gcc, cc or $CC) found: running interpreted, ~5x slower")
    if settings.integrator in ONE_STEP:
        return PythonOneStep(dae.residual, dae.newton_matrix, settings), False
    backend = PythonCvode if dae.explicit else PythonIda
    return backend(dae.residual, dae.newton_matrix, settings), False


def _one_step_problem(settings: Settings, form: str) -> str | None:
    """Why the one-step integrator of ``settings`` cannot run the ``form`` DAE, or None."""
    if settings.integrator not in ONE_STEP:
        return None
    if form == "eliminate":
        return (f"solver.integrator = {settings.integrator!r} integrates the implicit DAE "
                f"(solver.method = 'index1' or 'ggl'), not solver.method = 'eliminate' (an "
                f"explicit ODE for CVODE)")
    if settings.integrator == GENERALIZED_ALPHA and settings.step is None:
        return (f"solver.integrator = {settings.integrator!r} runs at a fixed step only: set "
                f"solver.step (s), e.g. 2.5e-4 for a tip error of about 1e-5 m on the pendulum")
    return None


def engine_request(model: SceneModel, options: SolverOptions) -> codecache.Request:
    """The library a :class:`Stepper` of ``model`` with ``options`` loads (to compile it ahead);
    its DAE is built only if the library is compiled."""
    baumgarte = options.index1_baumgarte
    return _library_request(model, options.method, baumgarte,
                            lambda: implicit_dae(model.system, options.method, baumgarte))


def engine_key(structure_key: str, options: SolverOptions) -> str:
    """The key of the library a :class:`Stepper` with ``options`` loads for a model whose
    structure key is ``structure_key`` (:func:`ancf_core.model.parameters.structure_key`, the
    model's ``key``), without building the model: what a sweep compares to compile each
    library once. ``engine_request(model, options).key == engine_key(model.key, options)``."""
    _, libraries = sundials_libraries()
    return codecache.library_key(structure_key, f"implicit-{options.method}",
                                 float(options.index1_baumgarte), *libraries)


def _library_request(model: SceneModel, form: str, baumgarte: float,
                     dae: Callable[[], ImplicitDae]) -> codecache.Request:
    """The library of the ``form`` DAE's (``dae()``) residual and Newton matrix with the IDA
    driver and the one-step driver (one library serves every ``solver.integrator``), linked
    against scikit-sundae's SUNDIALS (whose file names are part of the key). The DAE and the
    drivers' sources are needed only when the library is compiled (:class:`codecache.Request`)."""
    folder, libraries = sundials_libraries()
    return codecache.Request(
        codecache.library_key(model.key, f"implicit-{form}", float(baumgarte), *libraries),
        (RESIDUAL, NEWTON),
        lambda: [_renamed(dae().residual, RESIDUAL), _renamed(dae().newton_matrix, NEWTON)],
        extra_source=(DRIVER, ONESTEP_DRIVER),
        link=(*[str(folder / name) for name in libraries], f"-Wl,-rpath,{folder}"))


def _renamed(f: ca.Function, name: str) -> ca.Function:
    """``f`` under another name (the name a library exports)."""
    args = f.mx_in()
    return ca.Function(name, args, f.call(args), f.name_in(), f.name_out())
