"""How the engine integrates, apart from the scene: the options a :class:`Stepper` and a run take.

The boundary between scene and engine is :meth:`SolverOptions.of`: it reads the scene's
``[solver]`` table and chooses what the table leaves to ``solver.accuracy``
(:func:`ancf_core.engine.accuracy.chosen_settings`); past it the engine sees options only, never
the scene. The output grid (``t_end``, ``dt_out``) is the run's, not the integrator's, and stays
in the scene (:func:`ancf_core.engine.integrate.output_times`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from ancf_core.engine.accuracy import chosen_settings
from ancf_core.scene.schema import INTEGRATOR_DEFAULT, INTEGRATOR_KEYS, RHO_INF_DEFAULT
from casadi_models.vocabulary import FORMS, INTEGRATORS

__all__ = ["SolverOptions", "chosen_settings"]
# chosen_settings is here too: the FMU reaches the accuracy's choice through its bundled options


@dataclass(frozen=True)
class SolverOptions:
    """Integrator options (docs/scenes.md, ``[solver]``).

    Attributes
    ----------
    method : str
        DAE form, one of :data:`FORMS`.
    rtol, atol : float
        Relative (-) and absolute (units of the states) tolerances.
    atol_v : float
        Absolute tolerance of the velocities (m/s); 0 uses ``atol``.
    max_order : int
        Largest BDF order, 1..5.
    max_steps : int
        Integrator steps allowed between two output times.
    baumgarte : float
        Baumgarte rate (1/s) of the index-1 form; 0 switches it off.
    compiled : bool or str
        Run the compiled model (True), interpreted (False), or compiled when a C compiler is
        found ("auto").
    integrator : str
        One of :data:`INTEGRATORS`: ``"ida"`` (SUNDIALS' BDF, which reads ``max_order``),
        ``"bathe"`` or ``"generalized_alpha"`` (one-step).
    rho_inf : float
        Spectral radius at infinity (-) of generalized-alpha, in [0, 1]; the other integrators
        do not read it.
    step : float or None
        Fixed step (s) of a one-step integrator; None lets it choose its steps. Only with
        ``"bathe"`` or ``"generalized_alpha"``.
    """

    method: str
    rtol: float
    atol: float
    atol_v: float
    max_order: int
    max_steps: int
    baumgarte: float
    compiled: bool | str
    integrator: str = INTEGRATOR_DEFAULT
    rho_inf: float = RHO_INF_DEFAULT
    step: float | None = None

    def __post_init__(self) -> None:
        if self.method not in FORMS:
            raise ValueError(f"method={self.method!r}: expected one of {FORMS}")
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"integrator={self.integrator!r}: expected one of {INTEGRATORS}")
        if not 0.0 <= self.rho_inf <= 1.0:
            raise ValueError(f"rho_inf={self.rho_inf!r} must lie in [0, 1]")
        if self.step is not None:
            if not (math.isfinite(self.step) and self.step > 0):
                raise ValueError(f"step={self.step!r} must be a finite number > 0 (s) or None")
            if self.integrator not in INTEGRATOR_KEYS["step"]:
                raise ValueError(f"step={self.step!r} with integrator={self.integrator!r}: a "
                                 f"fixed step needs one of {INTEGRATOR_KEYS['step']}")
        for name in ("rtol", "atol"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}={getattr(self, name)!r} must be > 0")
        if not 1 <= self.max_order <= 5:
            raise ValueError(f"max_order={self.max_order!r} must be in 1..5")

    @classmethod
    def of(cls, scene, **changes) -> "SolverOptions":
        """From a scene's ``[solver]`` table (:class:`ancf_core.scene.Scene`), the keys it leaves
        unset chosen from its ``solver.accuracy`` (m) on its beam
        (:func:`ancf_core.engine.accuracy.chosen_settings`), then ``changes`` (e.g.
        ``compiled=False``) applied; None values change nothing. An unset ``integrator`` is the
        accuracy's choice (:func:`ancf_core.engine.accuracy.integrator_for`), or the one
        ``changes`` names, with that integrator's tolerances (sensitivities pass
        ``integrator="ida"``); an unset ``rho_inf`` is 0.6, an unset ``step`` stays None."""
        values = {f.name: getattr(scene.solver, f.name) for f in dataclasses.fields(cls)}
        # None in the scene is "left out": the fields' defaults, or the accuracy's choice below
        values = {k: v for k, v in values.items() if v is not None}
        values.update(chosen_settings(scene, changes.get("integrator")))
        values.update({k: v for k, v in changes.items() if v is not None})
        return cls(**values)

    def but(self, **changes) -> "SolverOptions":
        """These options with ``changes``; None values change nothing."""
        return dataclasses.replace(self, **{k: v for k, v in changes.items() if v is not None})

    @property
    def index1_baumgarte(self) -> float:
        """The Baumgarte rate (1/s) the DAE form uses: only the index-1 form has one."""
        return self.baumgarte if self.method == "index1" else 0.0
