"""Identification of runtime parameters from measured motion: least squares on exact
sensitivities.

Given measured columns (any of the scene's output names, e.g. ``tip_x``, ``tip_y``) at the times
of a file, :func:`identify` finds the values of the chosen parameters (``material.E``,
``material.damping``, ``gravity.g``, load values) that minimise

    sum over columns c and times t_i of ((y_c(t_i; p) - y_c,measured(t_i)) / sigma_c)^2

by scipy's trust-region least squares (``scipy.optimize.least_squares``, method ``trf``, a
Gauss-Newton / Levenberg-Marquardt type method) with the Jacobian from the IDAS forward
sensitivities of :mod:`ancf_core.studies.sensitivities`, never differences. Positive parameters
that start above 0 are fitted as their logarithm (E spans decades; a step cannot make it
negative); one that starts at 0 (the damping of an undamped scene) is fitted as itself, bounded
below by 0.

Standard errors come from the Jacobian and the residual at the optimum, Cov = s^2 (J'J)^-1 with
s^2 = |r|^2 / (m - k) (m residuals, k parameters), computed from the column-scaled Jacobian
(:mod:`ancf_core.studies.fit_statistics`: E and a damping time differ by ten decades, J'J in SI
units is singular to double precision); the intervals are the Wald intervals estimate +-
t_(1 - alpha/2, m - k) se, the linearisation of the model at the optimum. A converged fit can
still be implausible (data in millimetres fitted as metres drive E to 0): such a fit, and a
parameter combination the data do not determine, is a warning on the ``ancf_core`` logger and
in the result's ``warnings``.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ancf_core.studies.fit_statistics import implausibilities, wald_statistics
from ancf_core.studies.measurements import (check_data, parse_sigma,  # noqa: F401 (public path)
                                            read_measurements)
from ancf_core.scene.messages import SceneError
from ancf_core.studies.parameter_keys import (DAMPING_KEY, check_keys, parameter_units,
                                              parameter_values)
from ancf_core.studies.sensitivities import SensitivityModel
from ancf_core.engine.options import SolverOptions

log = logging.getLogger(__name__)

POSITIVE = ("material.E", DAMPING_KEY)
"""Keys whose values must be > 0 (E) or >= 0 (damping): fitted as logarithms when they start > 0."""


@dataclass(frozen=True)
class Identification:
    """The result of :func:`identify`.

    Attributes
    ----------
    keys : tuple of str
        The fitted parameters' scene keys.
    estimates, start, standard_errors : dict of str to float
        Values at the optimum and at the start, standard errors (SI units of each key); a
        standard error is ``inf`` when the data do not determine the parameter.
    intervals : dict of str to (float, float)
        Confidence intervals at ``confidence``.
    confidence : float
        Their level, e.g. 0.95.
    correlation : numpy.ndarray
        (k, k) correlation matrix of the estimates.
    columns : tuple of str
        The measured columns fitted; ``sigma`` their scales (column units).
    residual_norm : float
        |r| of the scaled residuals at the optimum; ``rms`` per column in its units.
    iterations : int
        Model runs (function evaluations); ``jacobians`` sensitivity runs.
    converged : bool
        Whether scipy's least squares met a convergence test; ``message`` says which.
    fitted : Results
        The run at the estimates at the data's times (and t = 0).
    data : numpy.ndarray
        The measurements fitted (structured: ``time`` and the columns).
    warnings : tuple of str
        Why the answer may not be trusted although scipy converged: a residual far above a
        column's sigma, an estimate six decades from its start, a parameter combination the
        data do not determine (:mod:`ancf_core.studies.fit_statistics`). Empty when none.
    """

    keys: tuple[str, ...]
    estimates: dict
    start: dict
    standard_errors: dict
    intervals: dict
    confidence: float
    correlation: np.ndarray
    columns: tuple[str, ...]
    sigma: dict
    residual_norm: float
    rms: dict
    iterations: int
    jacobians: int
    converged: bool
    message: str
    fitted: object
    data: np.ndarray
    warnings: tuple[str, ...] = ()

    def as_dict(self) -> dict:
        """Everything but the fitted run, JSON-ready: a value that is not finite (the
        standard error of an undetermined parameter) is null, as JSON has no inf or NaN."""
        units = parameter_units(self.fitted.scene)
        return {"parameters": {k: {"estimate": self.estimates[k], "start": self.start[k],
                                   "standard_error": _json(self.standard_errors[k]),
                                   "interval": [_json(x) for x in self.intervals[k]],
                                   "unit": units[k]}
                               for k in self.keys},
                "confidence": self.confidence,
                "correlation": [[_json(x) for x in row] for row in self.correlation.tolist()],
                "columns": list(self.columns), "sigma": self.sigma,
                "residual_norm": self.residual_norm, "rms": self.rms,
                "iterations": self.iterations, "jacobians": self.jacobians,
                "converged": self.converged, "message": self.message,
                "warnings": list(self.warnings)}


def _json(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


class _Problem:
    """The residual and its Jacobian in the fitted variables theta, one run per new theta."""

    def __init__(self, scene, data, keys, sigma, options):
        self.sm = SensitivityModel(scene, keys, options)
        self.scene, self.keys, self.options = scene, keys, options
        self.columns = tuple(f for f in data.dtype.names if f != "time")
        t = data["time"]
        self.times = t if t[0] == 0 else np.concatenate([[0.0], t])  # a run starts at 0
        self.rows = slice(len(self.times) - len(t), None)
        self.sigma = np.array([float(sigma.get(c, 1.0)) for c in self.columns])
        self.measured = np.column_stack([data[c] for c in self.columns])
        self._cache = {}
        self.runs = self.jacobians = 0

    def run(self, values):
        """Results of the model at parameter ``values`` (SI) at the data's times (and 0)."""
        from ancf_core.engine.integrate import IntegrationError, integrate
        from ancf_core.run import advice
        from ancf_core.run.simulation import evaluate_outputs

        model = _with_defaults(self.sm.model, self.keys, values)
        traj = integrate(model, self.options, self.times, progress=False)
        if cycle := advice.failure_cycle_advice(traj.stats, self.options):
            log.warning(cycle)
        if traj.failure is not None:
            reason = advice.with_flag_advice(traj.failure)
            raise IntegrationError(f"the run at {dict(zip(self.keys, values))} failed after t = "
                                   f"{traj.t[-1]:.6g} s: {reason}", float(traj.t[-1]), reason)
        self.runs += 1
        scene = _scene_at(self.scene, self.keys, values)
        return evaluate_outputs(model, traj.t, traj.e, traj.v, traj.stats,
                                compiled=traj.stats["compiled"], scene=scene)

    def residual(self, values) -> tuple[np.ndarray, object]:
        key = tuple(values)
        if key not in self._cache:
            self._cache = {key: self.run(values)}  # least_squares asks for J at the same point
        results = self._cache[key]
        y = np.column_stack([results[c][self.rows] for c in self.columns])
        return ((y - self.measured) / self.sigma).ravel(order="F"), results

    def jacobian(self, values) -> np.ndarray:
        """d residual / d parameter (m x k), from the forward sensitivities along the run."""
        from ancf_core.engine.integrate import IntegrationError
        from ancf_core.studies.sensitivities import SensitivityError

        _, results = self.residual(values)
        try:
            sens = self.sm.evaluate(results["time"], results.e, results.v, values)
        except SensitivityError as err:
            raise IntegrationError(f"at {dict(zip(self.keys, values))}: {err}", err.t_reached,
                                   err.reason) from None
        self.jacobians += 1
        idx = [self.sm.outputs.index(c) for c in self.columns]
        J = sens.values[self.rows][:, idx, :] / self.sigma[None, :, None]  # (N, c, k)
        return np.concatenate([J[:, i, :] for i in range(len(idx))], axis=0)


def _with_defaults(model, keys, values):
    """``model`` whose parameter table holds ``values`` for ``keys``: the u a run starts
    with (the symbolic model and its compiled code are the same)."""
    table = tuple(dataclasses.replace(p, default=float(values[keys.index(p.key)]))
                  if p.key in keys else p for p in model.parameters)
    return dataclasses.replace(model, parameters=table)


def _scene_at(scene, keys, values):
    """``scene`` with ``values`` (SI) for ``keys``: the scene the results say they are of."""
    from ancf_core.model.parameters import parameter_table, with_numbers

    by_key = dict(zip(keys, values))
    names = {p.key: p.name for p in parameter_table(scene, ())}
    numbers = {names[k]: v for k, v in by_key.items() if k in names}
    out = with_numbers(scene, numbers)
    if DAMPING_KEY in by_key:
        out = dataclasses.replace(out, material=dataclasses.replace(
            out.material, damping=float(by_key[DAMPING_KEY])))
    return out


def identify(scene, data, fit, *, sigma=None, start=None, options: SolverOptions | None = None,
             confidence: float = 0.95, max_runs: int = 50) -> Identification:
    """Fit the parameters ``fit`` (scene keys) of ``scene`` to measured outputs.

    Parameters
    ----------
    scene : Scene
        A validated scene; its values of ``fit`` are the start unless ``start`` gives others.
    data : numpy structured array or path
        ``time`` (s, >= 0, increasing) and measured columns named after the scene's outputs
        (their SI units), e.g. from :func:`read_measurements`.
    fit : sequence of str
        Scene keys of runtime parameters (:func:`.parameter_keys.sensitivity_keys`).
    sigma : dict of str to float, optional
        Scale of each column's residual (its units; default 1): weights columns of different
        units or noise levels.
    start : dict of str to float, optional
        Start values (SI) instead of the scene's.
    options : SolverOptions, optional
        The runs' integrator options (default: the scene's ``[solver]``).
    confidence : float
        Level of the intervals, in (0, 1).
    max_runs : int
        Model runs allowed (each with its sensitivities), >= 1.

    Raises ValueError naming ``max_runs`` and SceneError naming every bad key, column or value
    before any model is built. A fit that converged to an implausible answer is logged as a
    warning and listed in the result's ``warnings``.
    """
    import scipy.optimize

    if isinstance(max_runs, bool) or not isinstance(max_runs, int) or max_runs < 1:
        raise ValueError(f"max_runs = {max_runs!r}: must be an integer >= 1 (the model runs "
                         f"the fit may make)")

    data = read_measurements(data) if isinstance(data, (str, Path)) else data
    keys = check_keys(scene, fit, "fit")
    columns = check_data(scene, data)
    p_start = _start_values(scene, data, keys, columns, sigma or {}, start or {}, confidence)
    options = options or SolverOptions.of(scene, integrator="ida")
    problem = _Problem(scene, data, keys, sigma or {}, options)
    # theta: log p for a positive parameter that starts > 0, else p over its scale
    log_fit = np.array([k in POSITIVE and p > 0 for k, p in zip(keys, p_start)])
    scale = np.where(p_start != 0, np.abs(p_start), 1.0)

    def values(theta):  # theta -> parameter values (SI)
        return np.where(log_fit, np.exp(theta), theta * scale)

    def dvalues(theta):
        return np.where(log_fit, np.exp(theta), scale)

    theta0 = np.where(log_fit, np.log(np.where(log_fit, p_start, 1.0)), p_start / scale)
    lower = np.where(~log_fit & np.isin(keys, POSITIVE), 0.0, -np.inf)
    sol = scipy.optimize.least_squares(
        lambda th: problem.residual(values(th))[0], theta0,
        jac=lambda th: problem.jacobian(values(th)) * dvalues(th)[None, :],
        bounds=(lower, np.full(len(keys), np.inf)), method="trf", x_scale="jac",
        max_nfev=max_runs)
    p = values(sol.x)
    r, fitted = problem.residual(p)
    stats = wald_statistics(r, problem.jacobian(p), confidence, keys, p)
    se, half = stats.standard_errors, stats.half_widths
    rms = {c: float(np.sqrt(np.mean((r.reshape(len(columns), -1)[i] * problem.sigma[i]) ** 2)))
           for i, c in enumerate(columns)}
    sigmas = {c: float(s) for c, s in zip(columns, problem.sigma)}
    estimates, starts = dict(zip(keys, map(float, p))), dict(zip(keys, map(float, p_start)))
    warnings = (*implausibilities(columns, rms, sigmas, keys, starts, estimates),
                *stats.unidentifiable)
    for text in warnings:
        log.warning("identify: %s", text)
    return Identification(
        keys, estimates, starts, dict(zip(keys, map(float, se))),
        {k: (float(p[j] - half[j]), float(p[j] + half[j])) for j, k in enumerate(keys)},
        confidence, stats.correlation, columns, sigmas, float(np.linalg.norm(r)), rms,
        problem.runs, problem.jacobians, bool(sol.status > 0), str(sol.message), fitted, data,
        warnings)


def _start_values(scene, data, keys, columns, sigma, start, confidence) -> np.ndarray:
    """The start values (SI) of ``keys``; SceneError naming every bad sigma, start, confidence
    or too short data."""
    problems = [f"sigma {c!r}: not a measured column ({', '.join(columns)})"
                for c in sigma if c not in columns]
    problems += [f"sigma {c!r} = {v!r}: must be > 0" for c, v in sigma.items()
                 if not float(v) > 0]
    problems += [f"start {k!r}: not among the fitted keys {keys}" for k in start
                 if k not in keys]
    if not 0 < confidence < 1:
        problems.append(f"confidence = {confidence!r}: must be in (0, 1)")
    m = len(data) * len(columns)
    if m <= len(keys):
        problems.append(f"data: {m} measured values for {len(keys)} parameters; need more")
    p_start = parameter_values(scene, keys)
    for j, k in enumerate(keys):
        p_start[j] = float(start.get(k, p_start[j]))
        if k in POSITIVE and not (p_start[j] > 0 or k == DAMPING_KEY and p_start[j] == 0):
            problems.append(f"start {k} = {p_start[j]!r}: must be > 0")
    if problems:
        raise SceneError(problems)
    return p_start


def write_identification(result: Identification, out, data_name: str | None = None) -> Path:
    """Write ``identification.json`` (estimates, standard errors, intervals, convergence),
    ``fitted.csv`` (time, and for each measured column the measured value, the fitted one and
    their difference, units of the column) and the fitted run's ``results.csv``, ``scene.toml``
    (the scene at the estimates) and ``run.json`` into the folder ``out``."""
    out = Path(out)
    info = {**result.as_dict(), "data": data_name}
    (out / "identification.json").write_text(json.dumps(info, indent=2) + "\n")
    f, d = result.fitted, result.data
    rows = slice(len(f.data) - len(d), None)  # the run's t = 0 when the data start later
    header, cols = ["time"], [d["time"]]
    for c in result.columns:
        header += [f"{c}_measured", f"{c}_fitted", f"{c}_residual"]
        cols += [d[c], f[c][rows], f[c][rows] - d[c]]
    np.savetxt(out / "fitted.csv", np.column_stack(cols), delimiter=",",
               header=",".join(header), comments="", fmt="%.12g")
    f.write(out, also=["identification.json", "fitted.csv"])
    return out
