"""A run: a scene's motion at its output times, on the one stepping engine.

:class:`ancf_core.engine.stepper.Stepper` advances from output time to output time without
restarting (IDA steps past an output time and interpolates there, as with any output grid), so
a run and an FMU's communication steps share one integrator and one set of options. A one-step
integrator (``solver.integrator`` "bathe", "generalized_alpha") lands on each output time
instead, shortening its last step there (its outputs are its own steps' values; an FMU's Bathe
steps past held communication points). Each output
is one progress tick; a failure keeps every output computed before it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from tqdm import tqdm

from ancf_core.model.build import SceneModel
from ancf_core.engine.options import SolverOptions
from ancf_core.engine.stepper import IntegrationError, Stepper

__all__ = ["INTERRUPTED", "IntegrationError", "Trajectory", "integrate", "output_times"]

INTERRUPTED = "interrupted (SIGINT or SIGTERM)"
"""The failure of a run stopped by the user: it ends at the last output before the signal."""


@dataclass(frozen=True)
class Trajectory:
    """States at the output times of one run.

    Attributes
    ----------
    t : numpy.ndarray
        Output times (s), starting at 0.
    e, v : numpy.ndarray
        (n_times, n) nodal coordinates and velocities.
    stats : dict
        Integrator statistics, CPU and wall times (s).
    failure : str or None
        The solver's reason when it stopped early.
    """

    t: np.ndarray
    e: np.ndarray
    v: np.ndarray
    stats: dict = field(default_factory=dict)
    failure: str | None = None


# Relative slack in t_end / dt_out: 1.0 / 0.01 is 99.99999999999999 in binary, and an output
# grid that ends one step short of t_end because of it would be wrong
GRID_SLACK = 1e-9


def output_times(solver) -> np.ndarray:
    """Output times (s) of a ``[solver]`` table: 0, dt_out, 2 dt_out, ... and t_end itself, last,
    when dt_out does not divide it (dt_out = 0.3, t_end = 1: 0, 0.3, 0.6, 0.9, 1.0)."""
    n_out = int(np.floor(solver.t_end / solver.dt_out * (1 + GRID_SLACK)))
    times = np.linspace(0.0, n_out * solver.dt_out, n_out + 1)
    if solver.t_end - times[-1] > GRID_SLACK * solver.t_end:
        times = np.append(times, solver.t_end)
    else:
        times[-1] = solver.t_end
    return times


def integrate(model: SceneModel, options: SolverOptions, times, u=None,
              progress: bool | None = None, on_output=None, stop=None) -> Trajectory:
    """Integrate the model's motion from its reference configuration at rest.

    Parameters
    ----------
    model : SceneModel
        The built model.
    options : SolverOptions
        DAE form, tolerances, order, step limit, compiled or not.
    times : array_like
        Output times (s), increasing from 0 (:func:`output_times` of a ``[solver]`` table).
    u : array_like, optional
        Constant inputs: the values of ``model.inputs`` (N, N m, m/s^2), or a whole parameter
        vector (``model.u_names``) whose first entries are those; zeros by default.
    progress : bool, optional
        Show a tqdm bar; default: only on a terminal.
    on_output : callable, optional
        ``on_output(t, e, v)`` at every output time (s) as it is reached, t = 0 first, e.g. a
        :class:`ancf_core.run.results.ResultsStream`.
    stop : threading.Event, optional
        The run's stop request: once set (e.g. by a signal handler), the run ends at its next
        output time with the failure :data:`INTERRUPTED`. A signal's KeyboardInterrupt alone
        can be lost when it lands inside an integrator callback called from C (a landing check
        saw the SIGINT test's 20 s run go on to its end).

    Its statistics carry IDA's step and error-test counts; what they advise (a failure cycle)
    is the run room's to tell (:mod:`ancf_core.run.advice`).
    """
    cpu0, wall0 = time.process_time(), time.perf_counter()
    stepper = Stepper(model, options)
    if u is not None and len(model.inputs):
        stepper.set_inputs(np.asarray(u, float).ravel()[: len(model.inputs)])
    build_cpu = time.process_time() - cpu0
    started_at = time.time()  # Unix time (s) at which stepping starts: for start-up studies
    times = np.asarray(times, float)
    E, V = [stepper.coordinates()[0].copy()], [stepper.coordinates()[1].copy()]
    if on_output is not None:
        on_output(0.0, E[0], V[0])
    failure = None
    bar = tqdm(total=len(times) - 1, unit="out", disable=None if progress is None else not progress)
    for t_out in times[1:]:
        try:
            stepper.advance(float(t_out), land=stepper.one_step)
        except IntegrationError as err:
            failure = err.reason
            break
        except KeyboardInterrupt:  # Ctrl-C (or SIGTERM in the CLI): keep what was computed
            failure = INTERRUPTED
            break
        e, v = stepper.coordinates()
        E.append(e.copy())
        V.append(v.copy())
        if on_output is not None:
            on_output(float(t_out), E[-1], V[-1])
        bar.update(1)
        if stop is not None and stop.is_set():  # a signal whose KeyboardInterrupt got lost
            failure = INTERRUPTED
            break
    bar.close()
    stats = stepper.stats()
    stats.update(cpu_time=time.process_time() - cpu0, wall_time=time.perf_counter() - wall0,
                 build_cpu_time=build_cpu, started_at=started_at, form=stepper.form,
                 compiled=stepper.compiled)
    N = len(E)
    return Trajectory(times[:N], np.array(E), np.array(V), stats, failure)
