"""The convenience call on top of the pipeline: scene -> model -> DAE -> the stepping engine ->
results."""

from __future__ import annotations

import dataclasses
import logging
import os
import time

import numpy as np

from ancf_core.engine import codecache
from ancf_core.engine.accuracy import report as accuracy_report
from ancf_core.engine.compiled import outputs_function, outputs_request, prepare
from ancf_core.engine.integrate import IntegrationError, integrate, output_times
from ancf_core.engine.stepper import engine_request
from ancf_core.model.build import SceneModel, build_model
from ancf_core.run import advice
from ancf_core.run.advice import start_failure  # noqa: F401 - its former place (tests)
from ancf_core.run.results import Results, structured
from ancf_core.engine.options import SolverOptions
from casadi_models.vocabulary import COORDS_PER_NODE

log = logging.getLogger(__name__)


def simulate(scene, options: SolverOptions | None = None, *, progress: bool | None = None,
             model: SceneModel | None = None, on_output=None, stop=None) -> Results:
    """Simulate ``scene`` from rest in its reference configuration.

    Parameters
    ----------
    scene : Scene, str or os.PathLike
        A validated scene (:func:`ancf_core.scene.load_scene`), or the path of a scene file,
        which is loaded (``load_scene(path)``).
    options : SolverOptions, optional
        DAE form, tolerances, order, step limit, compiled or not (default: the scene's
        ``[solver]`` table, ``SolverOptions.of(scene)``; e.g.
        ``SolverOptions.of(scene, compiled=False)`` to run interpreted). The output grid
        is the scene's ``solver.t_end`` and ``solver.dt_out``.
    progress : bool, optional
        Progress bar (default: only on a terminal).
    model : SceneModel, optional
        A model already built from ``scene``, or from a scene that differs from it only in the
        ``solver`` table (and name, description).
    on_output : callable, optional
        ``on_output(t, e, v)`` at each output time as it is reached (e.g.
        :class:`ancf_core.run.results.ResultsStream`, which writes results.csv as the run goes).
    stop : threading.Event, optional
        This run's stop request (a signal handler sets it): the run ends at its next output
        time and raises IntegrationError with ``reason`` INTERRUPTED.

    Returns
    -------
    Results
        Outputs by name (see ``docs/scenes.md`` and :mod:`ancf_core.model.outputs`). The
        sensitivities' columns are added by :func:`ancf_core.studies.sensitivities.simulate`
        (the public :func:`ancf_core.simulation.simulate` with ``sensitivities=``).

    Raises
    ------
    IntegrationError
        When the integrator stops early; its ``results`` hold the outputs up to ``t_reached``.
    ValueError
        When ``model`` was built from a scene that differs from ``scene`` beyond its solver, or
        when the start's accelerations cannot be solved for (the message names the keys).
    TypeError
        When ``scene`` is neither a Scene nor a path.
    """
    scene = as_scene(scene)
    options = options or SolverOptions.of(scene)
    tell_locking(scene)
    check_memory(scene, options.compiled)
    if model is None:
        model = build_model(scene)
    else:
        require_same_model(model, scene)
    wall = time.perf_counter()
    if codecache.use_compiled(options.compiled):  # a first run compiles both side by side
        try:
            requests = [engine_request(model, options), outputs_request(model)]
        except codecache.CacheFolderError:
            raise
        except codecache.CompileError:  # e.g. no usable SUNDIALS: the stepper's load reports it
            requests = [outputs_request(model)]  # with the fallback policy of options.compiled
        prepare(*requests, compiled=options.compiled)
    prepared = time.perf_counter() - wall
    try:
        traj = integrate(model, options, output_times(scene.solver), progress=progress,
                         on_output=on_output, stop=stop)
    except RuntimeError as err:
        failure = advice.start_failure(scene, err)
        if failure is None:
            raise
        raise failure from None
    traj.stats["compile_wall_time"] = prepared  # finding (or first compiling) the libraries
    traj.stats["options"] = dataclasses.asdict(options)
    traj.stats["accuracy"] = accuracy_report(scene, options)
    results = evaluate_outputs(model, traj.t, traj.e, traj.v, traj.stats, traj.failure,
                               compiled=traj.stats["compiled"], scene=scene)
    for text in (advice.failure_cycle_advice(traj.stats, options),
                 advice.energy_drift_advice(results, scene, options)):
        if text:
            log.warning(text)
            results.stats.setdefault("warnings", []).append(text)
    if traj.failure is not None:
        t_reached, reason = float(traj.t[-1]), advice.with_flag_advice(traj.failure)
        results = dataclasses.replace(results, failure=reason)
        raise IntegrationError(
            f"integration failed after t = {t_reached:.6g} s of {scene.solver.t_end:g} s: "
            f"{reason}", t_reached, reason, results)
    return results


def as_scene(scene):
    """``scene`` itself when it is a Scene, else the scene file at that path (str or PathLike);
    TypeError for anything else."""
    from ancf_core.scene import Scene, load_scene

    if isinstance(scene, Scene):
        return scene
    if isinstance(scene, (str, os.PathLike)):
        return load_scene(scene)
    raise TypeError(f"scene = {scene!r:.80}: expected a Scene (from ancf_core.scene.load_scene) "
                    f"or the path of a scene file, got a {type(scene).__name__}")


DENSE_COPIES = 1.05
"""Dense N x N matrices of doubles the interpreted engine (scikit-sundae's IDA with Python
callbacks) holds, N its unknowns (:func:`unknowns`): measured peak memory 0.45, 1.34 and 4.8 GB
at 500, 1000 and 2000 elements of the pendulum (N = 6014, 12014, 24014), 1.56, 1.16 and 1.04
times 8 N^2 bytes: one Newton matrix, plus the interpreter's 0.1-0.2 GB at the smaller meshes."""

CONSTRAINT_EQUATIONS = {"pin": 2, "clamp": 3, "crank": 2, "slider": 1}
"""Equations per joint kind (casadi_models/constraints.py: a position; a position and the
cross-section's orientation; the crank tip's position; the distance from the guide)."""


def unknowns(scene, method: str | None = None) -> int:
    """Unknowns of the integrated DAE of ``scene`` (``method``, default ``solver.method``),
    counted before any model is built, term by term from the layout of
    :func:`casadi_models.implicit.implicit_dae` (tests/integration/test_simulate.py holds it
    to the built DAE's ``size``):

    - ``y = [v; e]``: the velocities and the positions of the n nodal coordinates, 2 n;
    - ``index1``: then the m multipliers lambda (one per constraint equation,
      :data:`CONSTRAINT_EQUATIONS`);
    - ``ggl``: lambda and GGL's correction mu, 2 m;
    - ``eliminate``: ``[q; w]`` of the free coordinates alone, fewer than 2 n: 2 n is its
      upper bound (which coordinates a joint frees is only known once it is built).
    """
    method = scene.solver.method if method is None else method
    n = COORDS_PER_NODE[scene.beam.element] * (scene.beam.elements + 1)
    m = sum(CONSTRAINT_EQUATIONS[j.kind] for j in scene.joints)
    return 2 * n + {"index1": m, "ggl": 2 * m}.get(method, 0)


def memory_estimate(scene, compiled: bool | str | None = None) -> float:
    """Peak memory (bytes) a run of ``scene`` needs beyond the interpreter, before any model is
    built: the interpreted engine's dense Newton matrix when it would run (``compiled``, default
    ``solver.compiled``, does not give compiled code), else 0: the compiled engine's band
    storage grows linearly (3 MB at 1000 elements); what grows there is the compile (gcc ran
    over 10 minutes at 1000 elements, 1.2 GB, measured and stopped)."""
    compiled = scene.solver.compiled if compiled is None else compiled
    if codecache.use_compiled(compiled):
        return 0.0
    n = unknowns(scene)
    return DENSE_COPIES * 8.0 * n * n


def physical_memory() -> float:
    """The machine's memory (bytes), or 16 GB where the system does not tell."""
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return 16e9


def check_memory(scene, compiled: bool | str | None = None) -> None:
    """Raise SceneError naming beam.elements when :func:`memory_estimate` exceeds half the
    machine's memory: such a run would swap or be killed without a word."""
    from ancf_core.scene.messages import SceneError

    refusal = advice.memory_advice(scene, memory_estimate(scene, compiled), physical_memory())
    if refusal:
        raise SceneError([refusal])


def tell_locking(scene) -> None:
    """Log :func:`ancf_core.run.advice.locking_advice` for ``scene`` (warnings, then notes)."""
    warnings, notes = advice.locking_advice(scene)
    for text in warnings:
        log.warning(text)
    for text in notes:
        log.info(text)


def require_same_model(model: SceneModel, scene) -> None:
    """Raise ValueError naming the tables in which ``scene`` and the scene ``model`` was built
    from differ, unless only in their solver tables (and name, description)."""
    # field by field: a replaced scene would be validated again (1.6 ms of a 35 ms run)
    differing = [f.name for f in dataclasses.fields(scene)
                 if f.name not in ("solver", "name", "description")
                 and getattr(scene, f.name) != getattr(model.scene, f.name)]
    if differing:
        raise ValueError(f"model: built from a scene that differs from 'scene' in {differing}; "
                         "pass the scene it was built from, or build_model(scene)")


def evaluate_outputs(model: SceneModel, t, e, v, stats=None, failure=None, u=None,
                     compiled: bool | str = False, scene=None) -> Results:
    """Outputs of ``model`` at states (t: (N,), e, v: (N, n)) with constant inputs ``u``.

    ``compiled``: evaluate them with the model's compiled outputs library (True, False, "auto");
    ``scene``: the scene the results say they are of (default: the model's).
    """
    N = len(t)
    u = model.default_u() if u is None else np.asarray(u, float)
    u = np.broadcast_to(u.reshape(-1, 1), (u.size, N))
    y = np.array(outputs_function(model, compiled).map(N)(e.T, v.T, t[None, :], u))
    columns = [np.asarray(t)] + [y[i, :] for i in range(y.shape[0])]
    units = {d.name: d.unit for d in model.outputs}
    data = structured(model.output_names, columns)
    return Results(data, units, e, v, dict(stats or {}), failure, scene or model.scene)
