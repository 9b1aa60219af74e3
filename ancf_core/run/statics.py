"""Static equilibrium of a scene: Newton's method with load stepping and step cutting.

One step of the pipeline beside the integrators: scene -> model (:mod:`ancf_core.model.build`) ->
residual R(x, s) and its exact sparse Jacobian (CasADi) -> Newton on each load increment ->
outputs by name (the same table as :func:`ancf_core.run.simulation.simulate`, at v = 0).

With x = [e; lambda], the equilibrium of ``M e'' = Q + C_e' lambda, C = 0`` at rest is

    R(x, s) = [ Q_el(e) + s Q_ext(e) + C_e(e)' lambda ;  C(e) ] = 0,

Q_el = -dU/de the elastic force, Q_ext the scene's gravity and loads (a moment load's generalised
force M d gamma/de depends on e) and s in (0, 1] the load factor. lambda is, as in the
dynamics, the force (and moment) the ground exerts on the beam. Damping forces vanish at rest
and do not enter.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import MatrixRankWarning, spsolve

from ancf_core.run.advice import NO_EQUILIBRIUM, strain_advice
from ancf_core.model.build import SceneModel, build_model
from ancf_core.run.results import structured

log = logging.getLogger(__name__)

MIN_INCREMENT = 1e-4
"""Smallest load-factor increment step cutting may reach before the solver gives up."""
FAST_STEP = 4
"""With adaptive steps, an increment that converged in at most this many Newton iterations is
doubled for the next step."""
DIVERGED = 1e8
"""A Newton iterate whose residual exceeds this multiple of the load scale has diverged."""
ROUNDING = 10.0
"""Safety factor on the rounding floor eps |J| |x| of the residual. ANCF coordinates are absolute
(positions of order L), so the elastic force carries rounding errors of about eps |K| |e|
whatever the load: measured 0.2-0.45 eps max(|J| |x|) on the tip-moment cantilevers (8 and 64
elements, cable and shear), up to 6e-7 N at 64 elements, 2e-9 of a 275 N m moment. A tolerance
below that floor could never be met."""


class StaticError(RuntimeError):
    """Newton failed at the smallest increment, or the user interrupted; ``result`` holds the
    steps that converged.

    Attributes
    ----------
    load_factor : float
        The last load factor at which equilibrium was found (0 if none).
    result : StaticResult
        Converged steps up to ``load_factor``.
    interrupted : bool
        Stopped by SIGINT or SIGTERM rather than by Newton.
    """

    def __init__(self, message: str, load_factor: float, result: "StaticResult",
                 interrupted: bool = False) -> None:
        super().__init__(message)
        self.load_factor = load_factor
        self.result = result
        self.interrupted = interrupted


@dataclass(frozen=True)
class StaticResult:
    """Equilibria along the load path of a scene.

    Attributes
    ----------
    e : numpy.ndarray
        (n,) nodal coordinates at the last converged load factor.
    lam : numpy.ndarray
        (m,) constraint multipliers there: the ground's forces (N) and moments on the beam.
    load_factors : numpy.ndarray
        (N,) converged load factors s, increasing, the last one 1 unless the solver failed.
    iterations : numpy.ndarray
        (N,) Newton iterations (linear solves) each step took.
    data : numpy.ndarray
        Structured array, one row per converged step: ``load_factor``, then every output of
        the scene's output table except ``time`` (velocities and kinetic energy are zero).
    units : dict
        Field name -> SI unit.
    e_steps, lam_steps : numpy.ndarray
        (N, n) and (N, m): coordinates and multipliers of every step.
    cuts : int
        Increments that failed and were halved (their iterations are not in ``iterations``).
    scene : Scene
        The scene solved.
    warnings : tuple of str
        What the result should not be trusted for (e.g. strains beyond the law's range),
        also logged.
    """

    e: np.ndarray
    lam: np.ndarray
    load_factors: np.ndarray
    iterations: np.ndarray
    data: np.ndarray
    units: dict = field(default_factory=dict)
    e_steps: np.ndarray | None = None
    lam_steps: np.ndarray | None = None
    cuts: int = 0
    scene: object = None
    warnings: tuple[str, ...] = ()

    @property
    def names(self) -> tuple[str, ...]:
        """Field names of :attr:`data`, ``load_factor`` first."""
        return self.data.dtype.names

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self.names:
            raise KeyError(f"no output {name!r}; outputs are {self.names}")
        return self.data[name]

    def write(self, out_dir) -> Path:
        """Write ``static.csv`` (one row per load step, header of field names) into ``out_dir``."""
        from ancf_core.run.results import write_csv

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        write_csv(out / "static.csv", self.data)
        return out


@dataclass(frozen=True)
class _Problem:
    """Residual of one scene: ``F(x, s) -> (R, J)``, its sizes and convergence scales."""

    F: ca.Function
    n: int
    m: int
    force_scale: float
    length_scale: float


def solve_static(scene, *, steps: int | None = None, tol: float = 1e-10, max_iter: int = 30,
                 model: SceneModel | None = None) -> StaticResult:
    """Static equilibrium of ``scene`` under its gravity and loads, reached by load stepping.

    Parameters
    ----------
    scene : Scene
        A validated scene (:func:`ancf_core.scene.load_scene`); solver options are not used.
    steps : int, optional
        Number of equal load increments (load factors 1/steps, ..., 1; an increment that fails is
        halved and the grid rejoined). Default: adaptive, starting with the full load, halving
        on failure and doubling after a step that took at most :data:`FAST_STEP` iterations.
    tol : float
        Converged when |Q_el + s Q_ext + C_e' lambda|_inf <= tol * |Q_ext(e0)|_inf (the load scale,
        1 N if there is no load) and |C|_inf <= tol * L; the force tolerance is raised to the
        rounding floor :data:`ROUNDING` eps |J| |x| of the residual where that is larger.
    max_iter : int
        Newton iterations per increment before it counts as failed.
    model : SceneModel, optional
        A model already built from ``scene``.

    Returns
    -------
    StaticResult

    Raises
    ------
    StaticError
        When an increment fails below :data:`MIN_INCREMENT`; names the load factor reached.
    """
    if steps is not None and steps < 1:
        raise ValueError(f"steps={steps!r} must be >= 1")
    from ancf_core.run.simulation import tell_locking

    tell_locking(scene)
    model = model or build_model(_without_damping(scene))
    problem = _problem(model)
    x = np.concatenate([np.asarray(model.beam.e0, float), np.zeros(problem.m)])
    s, nominal = 0.0, (1.0 / steps if steps else 1.0)
    ds, cuts, path = nominal, 0, []
    while s < 1.0:
        target = _next_target(s, ds, steps)
        # Newton from the last equilibrium: its first step is the tangent (Euler) predictor
        try:
            x_new, its, reason = _newton(problem, x, target, tol, max_iter)
        except KeyboardInterrupt:  # Ctrl-C or SIGTERM: keep every converged load step
            raise StaticError(f"static solution interrupted (SIGINT or SIGTERM) on the way from "
                              f"load factor {s:.6g} to {target:.6g}; equilibrium reached up to "
                              f"load factor {s:.6g}", s, _result(model, path, cuts),
                              interrupted=True) from None
        if x_new is None:
            ds, cuts = 0.5 * (target - s), cuts + 1
            if ds < MIN_INCREMENT:
                hint = "" if path else f"; {NO_EQUILIBRIUM}"
                raise StaticError(
                    f"static solution failed: Newton did not converge from load factor {s:.6g} "
                    f"to {target:.6g} ({reason}); equilibrium reached up to load factor "
                    f"{s:.6g}{hint}", s, _result(model, path, cuts))
            continue
        path.append((target, x_new, its))
        step = target - s
        s, x = target, x_new
        if steps:
            ds = min(2.0 * step, nominal)
        elif its <= FAST_STEP:
            ds = 2.0 * step
        else:
            ds = step
    return _with_strain_warning(_result(model, path, cuts), model)


def _with_strain_warning(result: StaticResult, model: SceneModel) -> StaticResult:
    """``result`` with a warning (logged) when its last equilibrium strains the beam beyond
    what the material law is meant for (:func:`ancf_core.run.advice.strain_advice`)."""
    strain, at = model.beam.largest_strain(result.e)
    advice = strain_advice(strain, at, model.scene.material.law)
    if advice is None:
        return result
    log.warning(advice)
    return dataclasses.replace(result, warnings=(*result.warnings, advice))


def _without_damping(scene):
    """The scene with damping 0: damping forces vanish at rest, so the model need not carry them."""
    material = dataclasses.replace(scene.material, damping=0.0)
    return dataclasses.replace(scene, material=material)


def _next_target(s: float, ds: float, steps: int | None) -> float:
    """s + ds, not beyond 1 and, with fixed steps, not beyond the next grid point k / steps."""
    target = min(1.0, s + ds)
    if steps:
        grid = math.floor(s * steps + 1e-9) + 1
        target = min(target, grid / steps)
    if 1.0 - target < 1e-12:
        target = 1.0
    return target


def _problem(model: SceneModel) -> _Problem:
    """R(x, s) = [s Q(e) + (1 - s) Q_el(e) + C_e' lambda; C(e)] at v = 0, t = 0, default inputs.

    s Q + (1 - s) Q_el = Q_el + s Q_ext with Q_ext = Q - Q_el, written so that s = 1 gives the
    model's own Q exactly; ``casadi.cse`` merges the two calls of the elastic force (and of its
    assembled Jacobian), so an iteration costs one stiffness assembly.
    """
    S = model.system
    u0 = ca.DM(model.default_u())
    Q, C, Q_el = ca.substitute([S.Q, S.C, model.elastic_force], [S.v, S.t, S.u],
                               [ca.DM.zeros(S.n), ca.DM(0), u0])
    s, lam = ca.MX.sym("s"), ca.MX.sym("lam", S.m)
    x = ca.vertcat(S.e, lam)
    R = ca.vertcat(s * Q + (1 - s) * Q_el + ca.mtimes(ca.jacobian(C, S.e).T, lam), C)
    R, J = ca.cse([R, ca.jacobian(R, x)])
    F = ca.Function("static_residual", [x, s], [R, J], ["x", "s"], ["R", "J"])
    Q_ext = ca.Function("Q_ext", [S.e], [ca.cse(Q - Q_el)])
    load = float(np.abs(np.array(Q_ext(model.beam.e0))).max())
    return _Problem(F, S.n, S.m, load if load > 0 else 1.0, float(model.beam.mesh.length))


def _newton(problem: _Problem, x: np.ndarray, s: float, tol: float, max_iter: int):
    """(x, iterations, "") on convergence at load factor s, else (None, iterations, reason)."""
    n = problem.n
    for it in range(max_iter + 1):
        R, J = problem.F(x, s)
        R = np.array(R).ravel()
        if not np.all(np.isfinite(R)):
            return None, it, "non-finite residual"
        rq = np.abs(R[:n]).max(initial=0.0) / problem.force_scale
        rc = np.abs(R[n:]).max(initial=0.0) / problem.length_scale
        if rq <= max(tol, _rounding_floor(J, x, n) / problem.force_scale) and rc <= tol:
            return x, it, ""
        if rq > DIVERGED:
            return None, it, f"diverged, residual {rq:.3g} times the load scale"
        if it == max_iter:
            break
        dx = _solve(J, -R)
        if dx is None:
            return None, it, ("singular Jacobian: a mechanism? The joints must hold every rigid "
                              "motion of the beam")
        x = x + dx
    return None, max_iter, (f"no convergence in {max_iter} iterations, residual {rq:.3g} times "
                            "the load scale")


def _rounding_floor(J: ca.DM, x: np.ndarray, n: int) -> float:
    """ROUNDING eps max_i (|J| |x|)_i over the force rows: what rounding alone leaves in R."""
    colind, row = J.sparsity().get_ccs()
    A = sp.csc_matrix((np.abs(np.array(J.nonzeros())), row, colind), shape=J.shape)
    return ROUNDING * np.finfo(float).eps * float((A @ np.abs(x))[:n].max(initial=0.0))


def _solve(J: ca.DM, b: np.ndarray) -> np.ndarray | None:
    """Sparse LU solve of J dx = b (SuperLU); None if J is singular or the result not finite."""
    colind, row = J.sparsity().get_ccs()
    A = sp.csc_matrix((np.array(J.nonzeros()), row, colind), shape=J.shape)
    with warnings.catch_warnings():
        warnings.simplefilter("error", MatrixRankWarning)
        try:
            dx = spsolve(A, b)
        except (MatrixRankWarning, RuntimeError):
            return None
    return dx if np.all(np.isfinite(dx)) else None


def _result(model: SceneModel, path, cuts: int) -> StaticResult:
    """StaticResult of the converged steps ``[(s, x, iterations), ...]`` (outputs at v = 0)."""
    n, m = model.system.n, model.system.m
    X = np.array([x for _, x, _ in path]).reshape(len(path), n + m)
    E, Lam = X[:, :n], X[:, n:]
    names = model.output_names[1:]
    if path:
        N = len(path)
        u = np.broadcast_to(model.default_u().reshape(-1, 1), (len(model.u_names), N))
        y = np.array(model.output_function.map(N)(E.T, np.zeros((n, N)), np.zeros((1, N)), u,
                                                  Lam.T)).reshape(len(names), N)
    else:
        y = np.zeros((len(names), 0))
    s = np.array([p[0] for p in path])
    data = structured(("load_factor",) + names, [s] + list(y))
    units = {"load_factor": "1"} | {d.name: d.unit for d in model.outputs[1:]}
    e_last = E[-1] if path else np.asarray(model.beam.e0, float)
    return StaticResult(
        e=e_last, lam=Lam[-1] if path else np.zeros(m), load_factors=s,
        iterations=np.array([p[2] for p in path], dtype=int), data=data, units=units,
        e_steps=E, lam_steps=Lam, cuts=cuts, scene=model.scene)
