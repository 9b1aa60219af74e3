"""The one-step integrators of :mod:`ancf_core.engine.onestep` in C (``onestep_driver.c``, in
the engine's library beside ``ida_driver.c``): no Python inside a step, the same calls as
:class:`ancf_core.engine.backends.CompiledIda`."""

from __future__ import annotations

import ctypes

import numpy as np

from ancf_core.engine.backends import CompiledDriver
from ancf_core.engine.onestep import BATHE, coefficients
from ancf_core.engine.onestep_method import _positive_step

STAT_NAMES = ("nsteps", "nfevals", "nlinsetups", "netfails", "nncfails", "nniters",
              "ncsetups", "njevals")


def _int_array(values) -> np.ndarray:
    return np.ascontiguousarray(values, dtype=np.intc)


class CompiledOneStep(CompiledDriver):
    """``settings.integrator`` in C on the compiled residual and Newton matrix of
    ``library``."""

    PREFIX = "ancf_onestep"
    STAT_NAMES = STAT_NAMES

    def __init__(self, library: str, settings, n: int, n_p: int):
        self._open(library, n, n_p)
        dbl, ptr, i32 = ctypes.c_double, ctypes.c_void_p, ctypes.c_int
        self._create.argtypes = [i32, i32, i32, dbl, ptr, ptr, i32, ptr, ptr, i32, i32, ptr,
                                 dbl, ctypes.c_long, i32, i32, dbl, ctypes.c_char_p, i32]
        self._consistent = self._call("consistent", [ptr, dbl, ptr, ptr])
        self._rewind = self._call("rewind", [ptr, dbl, ptr, ptr])
        self._get_h = self._call("get_h", [ptr], ctypes.c_double)
        self._set_h = self._call("set_h", [ptr, dbl])
        set_z_exact = self._call("set_z_exact", [ptr, i32])
        atol = self._atol(settings)
        alg, pos, vel = (_int_array(settings.algebraic), _int_array(settings.positions),
                         _int_array(settings.velocities))
        coef = np.ascontiguousarray(coefficients(settings.integrator, settings.rho_inf), float)
        lower, upper = settings.band or (-1, -1)
        why = ctypes.create_string_buffer(512)
        self._created(self._create(
            n, lower, upper, settings.rtol, atol.ctypes.data, alg.ctypes.data, alg.size,
            pos.ctypes.data, vel.ctypes.data, pos.size, 0 if settings.integrator == BATHE else 1,
            coef.ctypes.data, settings.step or 0.0, settings.max_steps, n_p,
            settings.damping_slot, settings.horizon, why, len(why)),
            why, "one-step", library)
        if set_z_exact(self._h, int(bool(settings.z_exact))) != 0:
            raise RuntimeError(f"ancf_onestep_set_z_exact({int(bool(settings.z_exact))}) "
                               f"failed in {library}")

    def consistent(self, t: float, y: np.ndarray, yp: np.ndarray):
        """(flag, y, yp): y' (differential unknowns) and the multipliers consistent at t (s)
        with the parameters set last, positions and velocities kept; the integrator goes on
        from them (:meth:`PythonOneStep.consistent`)."""
        y, yp = np.asarray(y, float).ravel(), np.asarray(yp, float).ravel()
        if y.size != self._n or yp.size != self._n:
            raise ValueError(f"state: y has {y.size} and yp {yp.size} values, the compiled "
                             f"model expects {self._n}")
        self._y[:], self._yp[:] = y, yp  # solve's buffers: their addresses are taken once
        flag = self._consistent(self._h, t, self._y_ptr, self._yp_ptr)
        return flag, self._y.copy(), self._yp.copy()

    def rewind(self, tout: float):
        """(flag, y, yp) at ``tout`` (s) on the integrator's own path after a solve that
        stepped past it (:meth:`PythonOneStep.rewind`)."""
        flag = self._rewind(self._h, tout, self._y_ptr, self._yp_ptr)
        return flag, self._y.copy(), self._yp.copy()

    @property
    def step_size(self) -> float:
        """The step (s) the controller plans next; settable (> 0): what a restart keeps."""
        return self._get_h(self._h)

    @step_size.setter
    def step_size(self, value: float) -> None:
        self._set_h(self._h, _positive_step(value))
