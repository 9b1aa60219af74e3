"""Public entry point ``ancf_core.simulation.simulate`` (README, "From Python"): a run of a scene
(:func:`ancf_core.run.simulation.simulate`), with its exact sensitivities when asked for
(:func:`ancf_core.studies.sensitivities.simulate_with_sensitivities`). The run room cannot reach
up into the studies; this path, above both, joins them for users' scripts."""

from __future__ import annotations

from ancf_core.run.simulation import simulate as _run
from ancf_core.studies.sensitivities import simulate_with_sensitivities

__all__ = ["simulate"]


def simulate(scene, options=None, *, progress=None, model=None, on_output=None, stop=None,
             sensitivities=()):
    """Simulate ``scene`` from rest in its reference configuration; the parameters, result and
    errors of :func:`ancf_core.run.simulation.simulate` (``scene`` a Scene or a scene file's
    path; ``options`` a SolverOptions, default the scene's ``[solver]``).

    ``sensitivities``: scene keys of runtime parameters (``material.E``, ``gravity.g``,
    ``material.damping``, ``loads[k].value[i]``): adds the columns ``d_<output>__d_<key>``
    (output unit / parameter unit), IDAS forward sensitivities through CasADi along this run
    (:mod:`ancf_core.studies.sensitivities`). The keys are checked before anything is built.
    """
    run = dict(progress=progress, model=model, on_output=on_output, stop=stop)
    if sensitivities:
        return simulate_with_sensitivities(scene, sensitivities, options, **run)
    return _run(scene, options, **run)
