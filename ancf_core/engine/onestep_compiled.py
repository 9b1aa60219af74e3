"""The one-step integrators of :mod:`ancf_core.engine.onestep` in C (``onestep_driver.c``, in
the engine's library beside ``ida_driver.c``): no Python inside a step, the same calls as
:class:`ancf_core.engine.backends.CompiledIda`."""

from __future__ import annotations

import ctypes

import numpy as np

from ancf_core.engine import codecache
from ancf_core.engine.backends import CompiledDriver
from ancf_core.engine.onestep import BATHE, coefficients
from ancf_core.engine.sundials import check_abi, load_sundials

STAT_NAMES = ("nsteps", "nfevals", "nlinsetups", "netfails", "nncfails", "nniters",
              "ncsetups")


def _int_array(values) -> np.ndarray:
    return np.ascontiguousarray(values, dtype=np.intc)


class CompiledOneStep(CompiledDriver):
    """``settings.integrator`` in C on the compiled residual and Newton matrix of
    ``library``."""

    def __init__(self, library: str, settings, n: int, n_p: int):
        load_sundials()
        check_abi()  # the driver's prototypes hold for this SUNDIALS only
        self._lib = lib = ctypes.CDLL(library)
        if lib.ancf_ida_size() != n:  # a foreign library under this key: never integrate it
            raise codecache.CompileError(f"library {library} does not match the model: "
                                         f"{lib.ancf_ida_size()} unknowns against {n}")
        dbl, ptr, i32 = ctypes.c_double, ctypes.c_void_p, ctypes.c_int
        lib.ancf_onestep_create.restype = ptr
        lib.ancf_onestep_create.argtypes = [i32, i32, i32, dbl, ptr, ptr, i32, ptr, ptr, i32,
                                            i32, ptr, dbl, ctypes.c_long, i32,
                                            ctypes.c_char_p, i32]
        lib.ancf_onestep_init.argtypes = [ptr, dbl, ptr, ptr]
        lib.ancf_onestep_solve.argtypes = [ptr, dbl, i32, ptr, ptr, ptr]
        lib.ancf_onestep_consistent.argtypes = [ptr, dbl, ptr, ptr]
        lib.ancf_onestep_consistent.restype = i32
        lib.ancf_onestep_set_p.argtypes = [ptr, ptr, i32]
        lib.ancf_onestep_set_p.restype = i32
        lib.ancf_onestep_stats.argtypes = [ptr, ptr]
        lib.ancf_onestep_free.argtypes = [ptr]
        self._n, self._np = n, n_p
        self._y, self._yp, self._t = np.zeros(n), np.zeros(n), ctypes.c_double()
        self._y_ptr, self._yp_ptr = self._y.ctypes.data, self._yp.ctypes.data
        self._t_ref = ctypes.byref(self._t)
        self._solve = lib.ancf_onestep_solve
        self._counts = np.zeros(len(STAT_NAMES), dtype=np.int_)
        atol = np.ascontiguousarray(settings.atol, float)
        if atol.shape != (n,):
            raise ValueError(f"settings.atol: {atol.size} tolerances for {n} unknowns")
        alg, pos, vel = (_int_array(settings.algebraic), _int_array(settings.positions),
                         _int_array(settings.velocities))
        coef = np.ascontiguousarray(coefficients(settings.integrator, settings.rho_inf), float)
        lower, upper = settings.band or (-1, -1)
        why = ctypes.create_string_buffer(512)
        self._free = lib.ancf_onestep_free
        self._created(lib.ancf_onestep_create(
            n, lower, upper, settings.rtol, atol.ctypes.data, alg.ctypes.data, alg.size,
            pos.ctypes.data, vel.ctypes.data, pos.size, 0 if settings.integrator == BATHE else 1,
            coef.ctypes.data, settings.step or 0.0, settings.max_steps, n_p, why, len(why)),
            why, "one-step", library)

    def set_p(self, u: np.ndarray) -> None:
        """The model's parameter vector u (units of ``model.u_names``) from now on."""
        u = self._parameters(u)
        self._lib.ancf_onestep_set_p(self._h, u.ctypes.data, self._np)

    def init(self, t: float, y: np.ndarray, yp: np.ndarray) -> int:
        """(Re)start at t (s) from consistent (y, y')."""
        y, yp = np.ascontiguousarray(y, float).ravel(), np.ascontiguousarray(yp, float).ravel()
        if y.size != self._n or yp.size != self._n:
            raise ValueError(f"initial state: y has {y.size} and yp {yp.size} values, the "
                             f"compiled model expects {self._n}")
        return self._lib.ancf_onestep_init(self._h, t, y.ctypes.data, yp.ctypes.data)

    def consistent(self, t: float, y: np.ndarray, yp: np.ndarray):
        """(flag, y, yp): y' (differential unknowns) and the multipliers consistent at t (s)
        with the parameters set last, positions and velocities kept; the integrator goes on
        from them (:meth:`PythonOneStep.consistent`)."""
        y = np.array(y, float).ravel()
        yp = np.array(yp, float).ravel()
        if y.size != self._n or yp.size != self._n:
            raise ValueError(f"state: y has {y.size} and yp {yp.size} values, the compiled "
                             f"model expects {self._n}")
        flag = self._lib.ancf_onestep_consistent(self._h, t, y.ctypes.data, yp.ctypes.data)
        return flag, y, yp

    def solve(self, tout: float, land: bool = True):
        """(flag, t, y, yp) at ``tout`` (s), landed on exactly."""
        flag = self._solve(self._h, tout, int(land), self._t_ref, self._y_ptr, self._yp_ptr)
        return flag, self._t.value, self._y.copy(), self._yp.copy()

    def stats(self) -> dict:
        """Steps, residuals, factorisations, error-test and Newton failures, Newton iterations,
        factorisations of the consistency matrix."""
        self._lib.ancf_onestep_stats(self._h, self._counts.ctypes.data)
        return dict(zip(STAT_NAMES, map(int, self._counts)))
