"""Exact sensitivities of a run's outputs to its runtime parameters: IDAS forward sensitivities
through CasADi.

``d y_i(t) / d p_j`` for every output y_i (:mod:`ancf_core.model.outputs`) at every output time
and every chosen parameter p_j of the parameter table (:mod:`ancf_core.model.parameters`:
``material.E``, ``gravity.g``, ``material.damping``, ``loads[k].value...``), as results columns
``d_<output>__d_<key>`` (units: the output's over the parameter's).

How: the scene's DAE form (:mod:`casadi_models.dae`, the same form the run integrates) goes to
``casadi.integrator(..., "idas", ...)`` with the chosen parameters as its ``p``; the forward
derivative of that integrator (``Function.forward``, an IDAS integration of the DAE augmented
with its forward sensitivity equations) gives the states' sensitivities on the output grid, and
the chain rule through the outputs' expressions gives the outputs' (their direct dependence on
E, g, ... included). Nothing is differenced. The trajectory itself is the plain run's
(:func:`ancf_core.run.simulation.simulate`), so the outputs' columns are those of a run without
sensitivities.

Each parameter is differentiated relative to its value, p_j = p_j0 (1 + s_j) (by a scale of its
own where p_j0 = 0, :data:`ancf_core.studies.parameter_keys.ZERO_SCALES`), so that the
sensitivity states have the size of the states and the integrator's absolute tolerances fit
them. A run with its sensitivities: :func:`simulate_with_sensitivities` (the public
``ancf_core.simulation.simulate(..., sensitivities=...)``).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from ancf_core.engine.integrate import IntegrationError
from ancf_core.engine.options import SolverOptions
from ancf_core.studies.parameter_keys import (DAMPING_KEY, DAMPING_PLACEHOLDER, check_keys,
                                              column_name, parameter_scales, parameter_units,
                                              parameter_values)

log = logging.getLogger(__name__)

# IDACalcIC's first output time as a share of the integration interval: the algebraic states
# and x' at the start are computed there (consistent values of the augmented system, whose
# derivatives are not an integrator input). At the default (the last output time) it was
# inaccurate enough to fail at t = 0 (docs: toolchain notes); 1e-4 of the interval gave the
# same sensitivities as exactly consistent init_xdot to 5e-13 (default pendulum, measured).
FIRST_TIME = 1e-4
# IDAS takes the algebraic states (multipliers, accelerations) out of its error test, as the
# engine does (engine.backends.MULTIPLIER_ATOL): they follow the differential states.
SUPPRESS_ALGEBRAIC = True


class SensitivityError(RuntimeError):
    """The sensitivity integration stopped; ``t_reached`` (s) is the last output time it
    passed and ``reason`` IDAS's message."""

    def __init__(self, message: str, t_reached: float, reason: str):
        super().__init__(message)
        self.t_reached, self.reason = t_reached, reason


@dataclass(frozen=True)
class Sensitivities:
    """d outputs / d parameters on an output grid.

    Attributes
    ----------
    keys : tuple of str
        The parameters' scene keys.
    outputs : tuple of str
        The outputs differentiated (every output but ``time``).
    values : numpy.ndarray
        (N, n_outputs, n_keys): d output / d parameter (output unit / parameter unit); NaN after
        ``t_reached`` when the integration stopped.
    t_reached : float
        Last output time (s) with sensitivities.
    stats : dict
        CPU and wall times (s) of building and integrating, the form.
    """

    keys: tuple[str, ...]
    outputs: tuple[str, ...]
    values: np.ndarray
    t_reached: float
    stats: dict


class SensitivityModel:
    """The forward-sensitivity integrator of a scene for some of its parameters, built once and
    evaluated at any parameter values and trajectory (an identification calls it per iteration).

    Parameters
    ----------
    scene : Scene
        A validated scene; its keys of ``keys`` are checked first (:func:`check_keys`).
    keys : sequence of str
        Scene keys of runtime parameters.
    options : SolverOptions, optional
        Form, tolerances, order and step limit (default: the scene's ``[solver]``). The
        sensitivity integration runs interpreted whatever ``compiled`` says (CasADi's SX
        virtual machine; see :meth:`_integrator` for why).
    """

    def __init__(self, scene, keys, options: SolverOptions | None = None):
        from ancf_core.model.build import build_model

        self.keys = check_keys(scene, keys)
        self.scene = scene
        self.options = options or SolverOptions.of(scene, integrator="ida")
        cpu0, wall0 = time.process_time(), time.perf_counter()
        shaped = scene
        if DAMPING_KEY in self.keys and scene.material.damping <= 0:
            shaped = replace(scene, material=replace(scene.material, damping=DAMPING_PLACEHOLDER))
        self.model = model = build_model(shaped)
        self.outputs = model.output_names[1:]
        self._index = [_u_index(model, k) for k in self.keys]
        self._build(model)
        self._integrators: dict[tuple, ca.Function] = {}
        self.stats = {"build_cpu_time": time.process_time() - cpu0,
                      "build_wall_time": time.perf_counter() - wall0}

    def _build(self, model) -> None:
        """The DAE in the symbols [s; p0; scale; t_start]: u's chosen entries are
        p0 + scale s, time is shifted by t_start (one integrator serves every start time)."""
        from casadi_models.dae import build_dae
        from ancf_core.engine.compiled import state_outputs

        o, k = self.options, len(self.keys)
        dae = build_dae(model.system, o.method, o.index1_baumgarte)
        s, p0, scale = ca.MX.sym("s", k), ca.MX.sym("p0", k), ca.MX.sym("scale", k)
        t_start = ca.MX.sym("t_start")
        u = [ca.MX(float(x)) for x in model.default_u()]
        for j, i in enumerate(self._index):
            u[i] = p0[j] + scale[j] * s[j]
        u = ca.vertcat(*u)
        P = ca.vertcat(s, p0, scale, t_start)
        t = dae.t
        ode, alg = ca.substitute([dae.ode, dae.alg], [dae.p, t], [u, t + t_start])
        self.dae, self._P = dae, P
        d = {"x": dae.x, "t": t, "p": P, "ode": ode}
        if dae.z.numel():
            d.update(z=dae.z, alg=alg)
        self._dae_dict = d
        # outputs of a state x at (relative) time t and their forward derivative along the
        # state sensitivities Sx (nx x k) and s
        e, v = dae.coordinates(dae.x, t + t_start, u)
        y = state_outputs(model)(e, v, t + t_start, u)
        Sx = ca.MX.sym("Sx", dae.x.numel(), k)
        dy = ca.mtimes(ca.jacobian(y, dae.x), Sx) + ca.jacobian(y, s)
        args = ca.substitute([dy], [s], [ca.MX.zeros(k)])
        self._dy = ca.Function("d_outputs", [dae.x, t, p0, scale, t_start, Sx], args)
        # consistent algebraic states and their sensitivities at a start: IDACalcIC starts
        # from them (from zero sensitivities it failed its line search at damping 0, measured)
        z = self._consistent_z(model, dae, u, t + t_start)
        dz = ca.mtimes(ca.jacobian(z, dae.x), Sx) + ca.jacobian(z, s)
        z, dz = ca.substitute([z, dz], [s], [ca.MX.zeros(k)])
        self._z0 = ca.Function("z0", [dae.x, t, p0, scale, t_start, Sx], [z, dz])

    @staticmethod
    def _consistent_z(model, dae, u, t):
        """The algebraic states at a state x (a guess IDACalcIC starts from): the KKT
        accelerations and multipliers (and GGL's mu = 0)."""
        if not dae.z.numel():
            return ca.MX(0, 1)
        e, v = dae.coordinates(dae.x, t, u)
        a, lam = model.system.accelerations_function()(e, v, t, u)
        parts = [a, lam] + ([ca.MX.zeros(model.system.m)] if dae.form == "ggl" else [])
        return ca.vertcat(*parts)

    def _integrator(self, grid: tuple[float, ...]) -> ca.Function:
        """The forward-derivative Function of the integrator over ``grid`` (s, relative to the
        start, first point excluded), one per distinct grid (a run needs one)."""
        if grid in self._integrators:
            return self._integrators[grid]
        o, k = self.options, len(self.keys)
        atol = self._atol()
        opts = {"reltol": o.rtol, "abstolv": list(atol), "max_num_steps": int(o.max_steps),
                "max_multistep_order": int(o.max_order), "calc_ic": True,
                "first_time": FIRST_TIME, "suppress_algebraic": SUPPRESS_ALGEBRAIC,
                "expand": True, "disable_internal_warnings": True}
        # The augmented integrator (states and k directions) is the one that runs: the
        # sensitivities have the states' size (relative parameters), so the states'
        # tolerances. Its Newton matrix with the second-order terms (CasADi's default), not
        # block-diagonal: the block-diagonal one was 5.8x cheaper on the undamped default
        # pendulum (0.2 s: 0.95 s against 5.5 s) but its Newton iteration stalled with
        # damping (0.6 s at damping 0.01 s: 193 s against 6.4 s) and with atol_v = 1e-5 m/s
        # undamped (4 elements, 0.3 s: 13 s against 1.8 s; measured).
        aug = {**opts, "abstolv": list(np.tile(atol, 1 + k)), "second_order_correction": True}
        # Interpreted (SX, expand), never CasADi's jit: with it, 1 s of the default pendulum
        # (keys E and damping) took 249 s wall, gcc compiling the augmented DAE at -O1 in it,
        # against 7.5-9.4 s interpreted for one or two keys (measured)
        opts["augmented_options"] = aug
        F = ca.integrator("sensitivities", "idas", self._dae_dict, 0.0, list(grid), opts)
        fwd = F.forward(k)
        self._integrators[grid] = fwd
        return fwd

    def _atol(self) -> np.ndarray:
        """Absolute tolerances of x and z as the engine sets them (engine.backends.Settings):
        positions atol, velocities atol_v (atol when 0); z is out of the error test."""
        o, dae = self.options, self.dae
        atol_v = o.atol_v if o.atol_v > 0 else o.atol
        nx = dae.x.numel()
        x_atol = np.full(nx, o.atol)
        if dae.rows is not None:  # [v; e]
            x_atol[list(dae.rows[1])] = atol_v
        else:  # eliminated: [q; w]
            x_atol[nx // 2:] = atol_v
        return np.concatenate([x_atol, np.full(dae.z.numel(), o.atol)])

    def evaluate(self, t, e, v, values=None) -> Sensitivities:
        """d outputs / d parameters along the trajectory (t: (N,) s from 0; e, v: (N, n) at
        those times, a run of this scene with the parameters at ``values``, default the
        scene's, SI units). A failure of the integration is retried interval by interval from
        the trajectory's states to find the time it reached; the values after it are NaN.
        Raises :class:`SensitivityError` then, with the partial result as ``.partial``."""
        cpu0, wall0 = time.process_time(), time.perf_counter()
        t = np.asarray(t, float)
        p0 = parameter_values(self.scene, self.keys) if values is None else \
            np.asarray(values, float).ravel()
        scale = parameter_scales(self.keys, p0)
        N, k, n_out = len(t), len(self.keys), len(self.outputs)
        X = np.array(self.dae.state.map(N)(np.asarray(e).T, np.asarray(v).T))
        Sx = np.zeros((N, X.shape[0], k))  # the rest state does not depend on any parameter
        failure = None
        try:
            if N > 1:  # an empty grid is no integration (and crashes CasADi's integrator)
                Sx[1:] = self._segment(t, 0, N - 1, X, Sx[0], p0, scale)
        except RuntimeError:
            failure = self._locate(t, X, Sx, p0, scale)
        reached = N if failure is None else failure[0]
        values_out = np.full((N, n_out, k), np.nan)
        dy = self._dy.map(reached)(X[:, :reached], t[None, :reached], np.tile(p0[:, None], reached),
                                   np.tile(scale[:, None], reached), np.zeros((1, reached)),
                                   np.hstack(list(Sx[:reached])))
        dy = np.array(dy).reshape(n_out, reached, k)  # columns: call by call, k each
        values_out[:reached] = np.transpose(dy, (1, 0, 2)) / scale  # d/ds -> d/dp
        stats = {"cpu_time": time.process_time() - cpu0,
                 "wall_time": time.perf_counter() - wall0,
                 "form": self.options.method, **self.stats}
        result = Sensitivities(self.keys, self.outputs, values_out, float(t[reached - 1]), stats)
        if failure is not None:
            err = SensitivityError(
                f"the sensitivity integration failed after t = {t[reached - 1]:.6g} s of "
                f"{t[-1]:g} s: {failure[1]}", float(t[reached - 1]), failure[1])
            err.partial = result
            raise err
        return result

    def _segment(self, t, i0: int, i1: int, X, S0, p0, scale) -> np.ndarray:
        """State sensitivities (i1 - i0, nx, k) at t[i0+1 .. i1], integrated from the state
        X[:, i0] with sensitivities S0 (nx, k) at t[i0]."""
        k = len(self.keys)
        grid = tuple(float(x) for x in np.round(t[i0 + 1:i1 + 1] - t[i0], 12))
        fwd = self._integrator(grid)
        P = np.concatenate([np.zeros(k), p0, scale, [t[i0]]])
        x0 = X[:, i0]
        z0, dz0 = (np.array(a) for a in self._z0(x0, 0.0, p0, scale, t[i0], S0))
        seeds = np.zeros((P.size, k))
        seeds[:k] = np.eye(k)
        r = fwd(x0=x0, z0=z0.ravel(), p=P, fwd_x0=S0, fwd_z0=dz0.reshape(z0.size, k),
                fwd_p=seeds)
        S = np.array(r["fwd_xf"]).reshape(x0.size, k, len(grid))  # direction-major columns
        return np.transpose(S, (2, 0, 1))

    def _locate(self, t, X, Sx, p0, scale) -> tuple[int, str]:
        """After a failed integration: integrate output interval by output interval from the
        trajectory's states, filling Sx, until one fails; (outputs reached, IDAS's reason)."""
        for i in range(len(t) - 1):
            try:
                Sx[i + 1] = self._segment(t, i, i + 1, X, Sx[i], p0, scale)[0]
            except RuntimeError as err:
                reason = str(err).strip().splitlines()[-1][:300]
                return i + 1, reason
        return len(t), "the whole-run integration failed, every interval on its own passed"


def _u_index(model, key: str) -> int:
    """Index in u of the parameter with scene ``key``."""
    for i, p in enumerate(model.parameters):
        if p.key == key:
            return i
    raise ValueError(f"{key!r}: not a runtime parameter of the model")  # check_keys ran first


def add_columns(results, sens: Sensitivities):
    """``results`` with the columns ``d_<output>__d_<key>`` of ``sens`` appended (and their
    units, output unit / parameter unit), and the sensitivity run's statistics in
    ``stats["sensitivities"]``."""
    from ancf_core.run.results import Results, structured

    units = dict(results.units)
    p_units = parameter_units(results.scene)
    names, columns = list(results.names), [results.data[n] for n in results.names]
    N = len(results.data)
    for j, key in enumerate(sens.keys):
        for i, out in enumerate(sens.outputs):
            name = column_name(out, key)
            names.append(name)
            columns.append(sens.values[:N, i, j])
            units[name] = f"{units.get(out, '-')}/{p_units[key]}"
    stats = {**results.stats, "sensitivities": {"keys": list(sens.keys),
                                                "t_reached": sens.t_reached, **sens.stats}}
    return Results(structured(names, columns), units, results.e, results.v, stats,
                   results.failure, results.scene)


def with_sensitivities(results, scene, keys, options: SolverOptions | None = None):
    """``results`` (a run of ``scene``, complete or not) with the sensitivity columns of
    ``keys`` along it (:func:`add_columns`). Raises :class:`IntegrationError` naming the time
    reached when the sensitivity integration stops; its ``results`` hold the columns up to
    there (NaN after)."""
    model = SensitivityModel(scene, keys, options)
    try:
        sens = model.evaluate(results["time"], results.e, results.v)
    except SensitivityError as err:
        raise IntegrationError(str(err), err.t_reached, err.reason,
                               add_columns(results, err.partial)) from None
    return add_columns(results, sens)


def simulate_with_sensitivities(scene, keys, options: SolverOptions | None = None, **run):
    """A run of ``scene`` (:func:`ancf_core.run.simulation.simulate` with ``options`` and its
    keyword arguments ``run``) plus the columns ``d_<output>__d_<key>`` (output unit /
    parameter unit) of the scene keys ``keys`` (``material.E``, ``gravity.g``,
    ``material.damping``, ``loads[k].value[i]``), IDAS forward sensitivities along it. The keys
    are checked before anything is built (SceneError naming each bad one). Raises
    IntegrationError when either integration stops early: a run that stops keeps its own time
    reached, with the sensitivities of the outputs it computed in its ``results``."""
    from ancf_core.run.simulation import as_scene, simulate

    scene = as_scene(scene)
    keys = check_keys(scene, keys)
    options = options or SolverOptions.of(scene, integrator="ida")
    try:
        results = simulate(scene, options, **run)
    except IntegrationError as err:
        partial = with_sensitivities(err.results, scene, keys, options)
        raise IntegrationError(str(err), err.t_reached, err.reason, partial) from None
    return with_sensitivities(results, scene, keys, options)
