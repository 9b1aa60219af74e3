"""An a-posteriori estimate of a run's error: the same scene again at tighter tolerances.

The difference of the two runs' node positions estimates the error of the first (the tighter
run's own error is smaller by about the factor). On an irregular motion (the falling pendulum:
errors grow as exp(3.7 t), docs/verification.md, "How far a trajectory is valid") it also finds
the horizon: the time after which the two runs are different trajectories, beyond which the
positions of the run are not a result of the model at its tolerance.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from ancf_core.engine.accuracy import CHOSEN_KEYS, check_settings, chosen_settings
from ancf_core.engine.options import SolverOptions

log = logging.getLogger(__name__)

CHECK_FACTOR = 100.0
"""The reference run is this much more accurate: its rtol, atol and atol_v are the run's divided
by it, or those :mod:`ancf_core.engine.accuracy` chooses for ``solver.accuracy`` divided by it."""
HORIZON_DISTANCE = 1e-3
"""Position difference (m) beyond which the two runs count as different trajectories."""


@dataclass(frozen=True)
class AccuracyCheck:
    """The run against one at tolerances :data:`CHECK_FACTOR` tighter.

    Attributes
    ----------
    t : numpy.ndarray
        Output times (s) both runs reached.
    position_error : numpy.ndarray
        Largest distance (m) of a node between the two runs at each of those times.
    reference : SolverOptions
        The reference run's options.
    horizon : float or None
        First output time (s) at which ``position_error`` exceeds :data:`HORIZON_DISTANCE`,
        None when it never does.
    requested : float or None
        The scene's ``solver.accuracy`` (m), which the estimate is held against.
    set_by_scene : tuple of str
        The tolerance keys the scene set itself (not chosen from the accuracy).
    """

    t: np.ndarray
    position_error: np.ndarray
    reference: SolverOptions
    horizon: float | None
    requested: float | None = None
    set_by_scene: tuple[str, ...] = ()

    @property
    def error_max(self) -> float:
        """Largest position difference (m) over the run."""
        return float(self.position_error.max()) if self.position_error.size else 0.0

    def as_dict(self) -> dict:
        """For run.json: the estimate, where the horizon lies and the reference's tolerances."""
        return {"position_error_max": self.error_max,
                "position_error_end": float(self.position_error[-1]) if self.t.size else 0.0,
                "horizon": self.horizon, "horizon_distance": HORIZON_DISTANCE,
                "reference_rtol": self.reference.rtol, "reference_atol": self.reference.atol,
                "reference_atol_v": self.reference.atol_v,
                "reference_max_order": self.reference.max_order,
                "requested_m": self.requested, "within_request": self.within_request}

    @property
    def within_request(self) -> bool | None:
        """Whether the estimate is at most the requested accuracy (None: nothing requested)."""
        return None if self.requested is None else self.error_max <= self.requested

    def advice(self) -> str | None:
        """A warning when the estimate exceeds the requested accuracy or the runs part beyond
        :data:`HORIZON_DISTANCE`, else None."""
        messages = [m for m in (self._request_advice(), self._horizon_advice()) if m]
        return "; and ".join(messages) if messages else None

    def _request_advice(self) -> str | None:
        if self.within_request is False:
            return (f"the estimated error {self.error_max:.3g} m (largest node distance from a "
                    f"run {CHECK_FACTOR:g}x more accurate) exceeds solver.accuracy = "
                    f"{self.requested:g} m"
                    + (f"; the scene sets {', '.join(self.set_by_scene)} itself, which the "
                       f"accuracy does not override" if self.set_by_scene else
                       "; ask for a smaller solver.accuracy (docs/performance.md, \"Accuracy\")"))
        return None

    def _horizon_advice(self) -> str | None:
        if self.horizon is None:
            return None
        return (f"from t = {self.horizon:.4g} s on the run and one at rtol / {CHECK_FACTOR:g} "
                f"differ by more than {HORIZON_DISTANCE * 1e3:g} mm (largest node distance "
                f"{self.error_max:.3g} m): positions after it are not a result of the model at "
                f"this tolerance. Tighten solver.rtol and solver.atol to push it out, or read what "
                f"stays meaningful (energies, time averages; docs/verification.md, \"How far a "
                f"trajectory is valid\")")


def node_positions(results, scene) -> np.ndarray:
    """Node positions (m) of a run of ``scene``: array (output times, nodes, 2)."""
    n = len(results["time"])
    per_node = results.e.shape[1] // (scene.beam.elements + 1)
    return np.asarray(results.e).reshape(n, -1, per_node)[:, :, :2]


def check_accuracy(scene, results, options: SolverOptions | None = None,
                   factor: float = CHECK_FACTOR, model=None) -> AccuracyCheck:
    """Run ``scene`` again at tolerances ``factor`` times tighter than ``options`` (default: the
    scene's) and compare its node positions with ``results`` (of ``scene`` with ``options``).
    ``model``: the model already built from ``scene``. The warning of :meth:`AccuracyCheck.advice`
    is logged."""
    from ancf_core.run.simulation import simulate

    options = options or SolverOptions.of(scene)
    reference = check_settings(scene, options, factor)
    tight = simulate(scene, reference, progress=False, model=model)
    n = min(len(results["time"]), len(tight["time"]))
    a, b = node_positions(results, scene)[:n], node_positions(tight, scene)[:n]
    error = np.linalg.norm(a - b, axis=2).max(axis=1)
    beyond = np.nonzero(error > HORIZON_DISTANCE)[0]
    t = np.asarray(results["time"][:n])
    chosen = chosen_settings(scene)
    check = AccuracyCheck(t, error, reference, float(t[beyond[0]]) if beyond.size else None,
                          scene.solver.accuracy,
                          tuple(k for k in CHOSEN_KEYS if k not in chosen))
    if check.advice():
        log.warning(check.advice())
    return check
