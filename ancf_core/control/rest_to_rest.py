"""Rest-to-rest slewing of a pinned flexible beam by optimal control: one call that converges.

::

          y
          ^    o  tip: at rest at L (cos a, sin a) after time T, stress free
          |   /
     tau  |  /            tau(t): torque on the root cross-section (counter-clockwise)
      ->  o=============================o  tip: at rest along the reference axis at t = 0

:func:`rest_to_rest` turns the beam of a scene (pinned at its root, input ``root_torque``) by the
angle a in the time T from rest to rest, minimising int_0^T tau^2 dt, optionally with
|tau| <= a bound. The recipes that make the NLP converge live here, not in a script
(``docs/optimal_control.md`` says why each is needed):

- direct collocation, Radau IIA (degree 5 by default) on N intervals of the ODE of
  :func:`ancf_core.control.ocp.ocp_model`; the torque continuous and piecewise linear between
  the N + 1 grid times and zero at t = 0 and T;
- the free nodal vectors in magnitude-angle form
  (:class:`ancf_core.control.polar.PolarCoordinates`), the velocities scaled by the peak rigid
  rate, the torque by the peak rigid-optimal torque;
- terminal conditions on the rigid rotation and the elastic modes the grid resolves
  (omega h < :data:`MODE_CUTOFF`), about the rigidly turned rest state;
- an initial guess: the rigid sine-acceleration torque
  (:func:`ancf_core.control.slew_torques.sine_torque`, clipped to the bound) simulated by the
  project's integrator and polished by Newton on each interval's
  collocation equations; if IPOPT fails from it, one restart from the torque that is optimal for
  the arm's linear modal model (:func:`ancf_core.control.slew_torques.linear_optimum`);
- IPOPT with the exact Hessian and the options of :data:`IPOPT`.

The call is :func:`ancf_core.control.slew_problem.slew_problem` (the same NLP as an open
``casadi.Opti``) solved at once: ``rest_to_rest(...) == slew_problem(...).solve()``. The grid
(``intervals=None``) holds every mode the torque excites (:mod:`ancf_core.control.grid`).
The result is checked the way a user would: both the optimal torque and the rigid-body optimum
under the same bound are re-simulated by the project's own integrator
(:class:`ancf_core.engine.stepper.Stepper`), and the residual vibration after T is measured.
"""

from __future__ import annotations

from ancf_core.control.resimulation import (midpoint_torques, residual_vibration,  # noqa: F401
                                            resimulate, tip_deviation)
from ancf_core.control.slew_check import SUBSTEPS, RestToRest  # noqa: F401
from ancf_core.control.slew_problem import slew_problem
# the torques and constants are also used from here (tests, benchmarks): their former place
from ancf_core.control.slew_torques import (MODE_CUTOFF, linear_optimum,  # noqa: F401
                                            rigid_optimum, sine_torque)
from ancf_core.control.transcription import DEGREE, INTERVALS, IPOPT  # noqa: F401
from ancf_core.engine.options import SolverOptions

__all__ = ["RestToRest", "midpoint_torques", "residual_vibration", "resimulate", "rest_to_rest",
           "tip_deviation"]  # the re-simulation's helpers as well: their former place


def rest_to_rest(scene, angle: float, duration: float, *, torque_bound: float | None = None,
                 intervals: int | None = None, degree: int | None = None,
                 ipopt: dict | None = None, form: str = "implicit",
                 options: SolverOptions | None = None) -> RestToRest:
    """Turn the beam of ``scene`` by ``angle`` (rad, counter-clockwise) in ``duration`` (s) from
    rest to rest, minimising int tau^2 dt with |tau| <= ``torque_bound`` (N m, optional).

    ``scene`` must pin the beam at its root (its first joint); its ``fmu.inputs`` are replaced by
    ``root_torque``. ``intervals`` torque intervals (default None: :data:`INTERVALS`, refined
    until the grid holds every mode the torque excites; a forced grid that leaves such a mode
    free gives a warning naming it and its expected residual) of Radau IIA of ``degree``
    (default :data:`DEGREE`); ``ipopt`` adds or overrides options of :data:`IPOPT` (for both
    starts: if IPOPT fails from the first guess
    (:func:`ancf_core.control.slew_problem.first_start`), it starts once more from the other;
    ``RestToRest.starts`` says which ran).
    ``options``: tolerances and order of the re-simulations that check the result (default
    the scene's ``[solver]``, compiled when a C compiler is found).
    Raises ValueError for a task the rigid arm cannot do within the bound.

    The same as ``slew_problem(scene, angle, duration, ...).solve()``
    (:func:`ancf_core.control.slew_problem.slew_problem`).
    """
    return slew_problem(scene, angle, duration, torque_bound=torque_bound, intervals=intervals,
                        degree=degree, ipopt=ipopt, form=form, options=options).solve()
