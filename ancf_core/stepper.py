"""Advance a scene's DAE by communication steps of any length: the engine of the FMU.

One IDAS integrator is built once, on the normalised time tau in [0, 1] of a step:
t = t_k + h tau, dx/dtau = h f. Its parameters are the inputs, t_k and h, so every step length
uses the same integrator and nothing symbolic happens per step. The state (x, t and the pivot's
kinematics) is kept between steps; IDAS restarts from it at every step with the exact algebraic
variables of the KKT system (as :mod:`ancf_core.integrate` does at its restarts), as a
co-simulation master's step boundaries are input discontinuities anyway.
"""

from __future__ import annotations

import copy

import casadi as ca
import numpy as np

from casadi_models.dae import build_dae
from ancf_core.integrate import (METHOD_FORMS, IntegrationError, _reason, integrator_options,
                                  make_integrator, plugin)
from ancf_core.compiled import outputs_function, resolve_dae
from ancf_core.model import PIVOT_STATE, SceneModel


def step_dae(dae) -> dict:
    """The DAE dict of one step on normalised time tau in [0, 1], p = [inputs; t_k (s); h (s)]."""
    tau, t_k, h = dae.t, ca.MX.sym("t_k"), ca.MX.sym("h")
    ode, alg = ca.substitute([dae.ode, dae.alg], [tau], [t_k + h * tau])
    d = dae.casadi_dict()
    d.update(ode=h * ode, p=ca.vertcat(dae.p, t_k, h))
    if "alg" in d:
        d["alg"] = alg
    return d


STEP_FIRST_TIME = 0.01  # IDACalcIC's trial step in units of the step: 0.01 passed, 1.0 failed
STEP_RETRY_FIRST_TIME = 1e-4  # after an IDACalcIC failure (cf. integrate.RESTART_FIRST_TIME)


class Stepper:
    """Step-by-step integration of one :class:`SceneModel` with inputs held over each step.

    Parameters
    ----------
    model : SceneModel
        The model; its ``inputs`` are the step inputs.
    form : str, optional
        DAE form; default: the scene's ``solver.method``, as in the direct run. The index-1 form
        on IDAS is sparse: 5.8 ms per 1e-3 s step of the default pendulum against 29 ms for the
        eliminated form on CVODES, whose dense Jacobian (132 x 132, 4 ms each, ~8 per restart)
        dominates (measured 2026-12-17). Until then the stepper always used the eliminated form:
        IDACalcIC failed now and then at restarts of the index-1 form (t = 0.161 s and 0.336 s of
        the pendulum at h = 1e-3 s) when it restarted from IDAS's own z; it now restarts from the
        exact KKT z, retries a failed IDACalcIC with a 100x smaller trial step, and projects the
        index-1 state back onto the constraints after every step (no drift).
    compiled : bool or "auto", optional
        Run the compiled model from the code cache (default: ``solver.compiled``).
    """

    def __init__(self, model: SceneModel, form: str | None = None, compiled: bool | None = None):
        solver = model.scene.solver
        self.model = model
        self.form = form or METHOD_FORMS[solver.method]
        self.dae = build_dae(model.system, self.form, solver.baumgarte)
        compiled = solver.compiled if compiled is None else compiled
        library = resolve_dae(model, self.dae, "step", step_dae, compiled)
        self.compiled = library is not None
        self._dae_of_step = library or step_dae(self.dae)
        self._integrators = {}
        self._F = self._integrator(STEP_FIRST_TIME)
        self._outputs = outputs_function(model, compiled if self.compiled else False)
        self._n_in = len(model.inputs)
        self._projection = model.system.projection_function()
        self.reset()

    def _integrator(self, first_time: float):
        """The step integrator with IDACalcIC's trial step ``first_time`` (units of the step)."""
        if first_time not in self._integrators:
            opts = integrator_options(self.model.scene.solver, self.dae, first_time=first_time)
            self._integrators[first_time] = make_integrator(
                "ancf_step", plugin(self.dae), self._dae_of_step, [1.0], opts)
        return self._integrators[first_time]

    def reset(self) -> None:
        """Back to rest in the reference configuration at t = 0 (s)."""
        m = self.model
        e0, v0 = m.beam.e0, np.zeros(m.beam.n)
        self._u = m.default_u()
        self.t = 0.0
        self.x = np.array(self.dae.state(e0, v0)).ravel()
        self.z = self.dae.initial_algebraic(m.system, e0, v0, 0.0, self._u)
        self.steps = 0

    def step(self, h: float, inputs=()) -> None:
        """Advance by ``h`` (s) with the inputs (units of ``model.inputs``) held constant.

        Raises :class:`IntegrationError` (state unchanged) when IDAS fails.
        """
        if not h > 0:
            raise ValueError(f"step size h={h!r} must be > 0")
        u = self._u.copy()
        u[: self._n_in] = np.asarray(inputs, float) if self._n_in else u[:0]
        p = np.concatenate([u, [self.t, h]])
        if self.z.size:  # exact algebraic variables at the restart, with this step's inputs
            e, v = self.dae.coordinates(self.x, self.t, u)
            self.z = self.dae.initial_algebraic(self.model.system, np.array(e).ravel(),
                                                np.array(v).ravel(), self.t, u)
        res, reason = None, None
        for first_time in (STEP_FIRST_TIME, STEP_RETRY_FIRST_TIME):
            F = self._integrator(first_time)
            try:
                res = F(x0=self.x, z0=self.z, p=p)
                break
            except RuntimeError as err:
                reason = _reason(err, F)
                if "IDACalcIC" not in reason:
                    break
        if res is None:
            raise IntegrationError(f"step from t = {self.t:.9g} s by h = {h:g} s failed: {reason}",
                                   self.t, reason)
        self.x = np.array(res["xf"]).ravel()
        if self.z.size:
            self.z = np.array(res["zf"]).ravel()
        if self.form == "index1" and self.model.system.m:
            self._project(u, h)
        if self.model.has_pivot:
            self._advance_pivot(u, h)
        self._u = u
        self.t += h
        self.steps += 1

    def _project(self, u: np.ndarray, h: float) -> None:
        """Back onto C = 0, C' = 0 at the step's end (the index-1 form drifts in between)."""
        e, v = self.dae.coordinates(self.x, self.t + h, u)
        e, v = self._projection(e, v, self.t + h, u)
        self.x = np.array(self.dae.state(e, v)).ravel()

    def _advance_pivot(self, u: np.ndarray, h: float) -> None:
        names = self.model.parameters
        i = names.index(PIVOT_STATE[0])
        a = np.array([u[names.index(n)] if n in names else 0.0 for n in ("pivot_ax", "pivot_ay")])
        p0, w0 = u[i : i + 2], u[i + 2 : i + 4]
        u[i : i + 2] = p0 + w0 * h + 0.5 * a * h**2
        u[i + 2 : i + 4] = w0 + a * h
        u[i + 4] = self.t + h

    def outputs(self) -> np.ndarray:
        """Current values of ``model.outputs`` (time first), SI units."""
        e, v = self.dae.coordinates(self.x, self.t, self._u)
        y = np.array(self._outputs(e, v, self.t, self._u)).ravel()
        return np.concatenate([[self.t], y])

    def get_state(self) -> dict:
        """A copy of the complete integration state (for FMU get/set state)."""
        return {"t": self.t, "x": self.x.copy(), "z": self.z.copy(), "u": self._u.copy(),
                "steps": self.steps}

    def set_state(self, state: dict) -> None:
        """Restore a state from :meth:`get_state`."""
        state = copy.deepcopy(state)
        self.t, self.x, self.z, self._u = state["t"], state["x"], state["z"], state["u"]
        self.steps = state["steps"]
