"""``solver.accuracy``: from the position error a user accepts (m) to the integrator's settings.

The mapping (:func:`settings_for`) was fitted on the scan of every shipped scene
(``benchmarks/accuracy_calibration.py``, table in docs/performance.md): for each accuracy it is the
family of settings that reached it on every scene at the least CPU. What it encodes:

- Loose accuracies go to BDF order 2: it is L-stable, so it steps over the beam's fast axial and
  shear vibrations and damps them, where BDF-5 must either resolve them or go unstable.
- Tight accuracies go to BDF-5 (its error falls as h^5; at order 2 1e-7 m takes 10-40x the
  steps), with the velocities held 10x looser than the positions.
- The tolerances are relative to the beam's length ``L``: coordinates are of order L (positions)
  and 1 (slopes), so a relative tolerance ``rtol`` moves a node by about ``rtol L``.

Explicit ``rtol``, ``atol``, ``atol_v`` or ``max_order`` in ``[solver]`` override the mapping key
by key (:func:`resolve`), except that a scene which sets ``atol`` and not ``atol_v`` holds the
velocities to its ``atol`` (``atol_v = 0``, as before the mapping existed); the scene's ``method`` (the DAE form) is never changed: the index-1
form is the cheapest where it applies (docs/performance.md, "DAE forms").
"""

from __future__ import annotations

import math
from dataclasses import replace

DEFAULT_ACCURACY = 1e-7
"""Default ``solver.accuracy`` (m): the default pendulum reached 1.3e-7 m at the earlier fixed
defaults (rtol 1e-5, atol 1e-7); the default keeps that accuracy or better."""

CHOSEN_KEYS = ("max_order", "rtol", "atol", "atol_v")
"""The ``[solver]`` keys :func:`settings_for` chooses when the scene does not set them."""

LOW_ORDER_ABOVE = 3e-4
"""Relative accuracy (accuracy / L) from which BDF order 2 is the cheaper (the scan's crossover
lies between 1e-4 and 1e-3 on every scene)."""

RTOL_PER_ACCURACY = 1.0
"""rtol / (accuracy / L) at either order: rtol is the largest tolerance of the scan's grid (half
decades) not above accuracy / L. At BDF-5 the global error stayed below rtol L on every scene;
at BDF order 2 below 0.6 rtol L (the order-2 steps the fast modes' damping adds keep it small)."""

VELOCITY_RATIO = {2: 1.0, 5: 10.0}
"""atol_v / atol per BDF order: at order 2 a looser velocity tolerance gained nothing the scan
could measure, at BDF-5 10x looser velocities saved 10-30 % of the steps within the accuracy."""


def _half_decade_below(x: float) -> float:
    """The largest 10^(k/2) (k integer) not above ``x``: the scan's grid of tolerances."""
    return 10.0 ** (math.floor(2.0 * math.log10(x) + 1e-9) / 2.0)


def settings_for(accuracy: float, length: float) -> dict:
    """BDF order and tolerances for a largest node-position error of ``accuracy`` (m) on a beam
    of length ``length`` (m): ``{"max_order", "rtol" (-), "atol" (m, -), "atol_v" (m/s)}``."""
    if not accuracy > 0 or not math.isfinite(accuracy):
        raise ValueError(f"accuracy={accuracy!r} must be a positive number of metres")
    if not length > 0:
        raise ValueError(f"length={length!r} must be > 0")
    relative = accuracy / length
    order = 2 if relative >= LOW_ORDER_ABOVE else 5
    rtol = _half_decade_below(RTOL_PER_ACCURACY * relative)
    # positions are held to rtol L in absolute terms too, slopes (of order 1) to rtol; a beam
    # shorter than 1 m takes the positions' (smaller) value for both
    atol = rtol if length >= 1.0 else _half_decade_below(rtol * length)
    return {"max_order": order, "rtol": rtol, "atol": atol,
            "atol_v": VELOCITY_RATIO[order] * atol}


def resolve(spec, length: float):
    """``spec`` (a :class:`ancf_core.scene.SolverSpec`) with every key of :data:`CHOSEN_KEYS` it
    leaves unset (None) taken from :func:`settings_for` at its ``accuracy``. The keys taken are
    recorded in ``spec.chosen`` with their values: one still at its recorded value is chosen
    again when the accuracy changes, one given a new value is the user's."""
    earlier = dict(spec.chosen or ())
    unset = [k for k in CHOSEN_KEYS
             if getattr(spec, k) is None or (k in earlier and getattr(spec, k) == earlier[k])]
    if not unset:
        return replace(spec, chosen=None) if spec.chosen else spec
    settings = settings_for(spec.accuracy, length)
    if "atol_v" in unset and "atol" not in unset:
        settings["atol_v"] = 0.0  # the velocities at the user's atol
    chosen = {k: settings[k] for k in unset}
    return replace(spec, **chosen, chosen=tuple(chosen.items()))


def report(spec, options) -> dict:
    """For run.json (``solver.accuracy``): the accuracy asked for (m), the keys chosen from it and
    the ones the scene set, and whether the run used the chosen values (``options``, the
    :class:`ancf_core.solver_options.SolverOptions` that ran)."""
    chosen = dict(spec.chosen or ())
    return {"requested_m": spec.accuracy,
            "chosen": chosen,
            "set_by_scene": [k for k in CHOSEN_KEYS if k not in chosen],
            "run_as_chosen": all(getattr(options, k) == v for k, v in chosen.items())}


def check_settings(spec, options, length: float, factor: float):
    """The options of an a-posteriori check run ``factor`` times more accurate than ``options``
    (of a scene whose ``[solver]`` is ``spec``, on a beam ``length`` m long):
    the mapping at ``accuracy / factor`` for keys chosen from the accuracy (so the order can
    rise with it), the run's tolerances divided by ``factor`` for the keys the scene set."""
    chosen = dict(spec.chosen or ())
    tighter = settings_for(spec.accuracy / factor, length) if chosen else {}
    changes = {}
    for k in ("rtol", "atol", "atol_v"):
        changes[k] = tighter[k] if k in chosen and k in tighter else getattr(options, k) / factor
    if "max_order" in chosen:
        changes["max_order"] = tighter["max_order"]
    return options.but(**changes)
