"""``solver.accuracy``: from the position error a user accepts (m) to the integrator's settings.

The mapping (:func:`settings_for`) is the member of a family of mappings, scored on the scans of
the shipped scenes (``benchmarks/accuracy_calibration.py --fit``; docs/performance.md,
"Accuracy"), that kept every scene within its accuracy with the most cases within 1.5x of the
cheapest scanned setting. What it encodes:

- Loose accuracies go to BDF order 2: it is L-stable, so it steps over the beam's fast axial and
  shear vibrations and damps them, where BDF-5 must either resolve them or go unstable. Where
  loose ends depends on the mesh: the finer the mesh, the faster its fastest modes.
- Tight accuracies go to BDF-5 (its error falls as h^5; at order 2 1e-7 m takes 10-40x the
  steps). The velocities are held looser than the positions (100x at order 2, 10x at BDF-5).
- The tolerances are relative to the beam's length ``L``: coordinates are of order L (positions)
  and 1 (slopes), so a relative tolerance ``rtol`` moves a node by about ``rtol L``; the global
  error is a multiple of that which depends on the motion, hence the safety factors of
  :data:`RTOL_PER_ACCURACY`.

Explicit ``rtol``, ``atol``, ``atol_v`` or ``max_order`` in ``[solver]`` override the mapping key
by key (:func:`resolve`), except that a scene which sets ``atol`` and not ``atol_v`` holds the
velocities to its ``atol`` (``atol_v = 0``, as before the mapping existed). The scene's
``method`` (the DAE form) is never changed: the index-1 form is the cheapest where it applies
(docs/performance.md, "Work-precision on the default pendulum").
"""

from __future__ import annotations

import math
from dataclasses import replace

DEFAULT_ACCURACY = 1e-5
"""Default ``solver.accuracy`` (m). On the default pendulum it gives 3.2e-8 m: better than the
1.3e-7 m of the earlier fixed defaults (rtol 1e-5, atol 1e-7), at about their cost; the margin
is what the stiff steel cantilever needs at the same request."""

CHOSEN_KEYS = ("max_order", "rtol", "atol", "atol_v")
"""The ``[solver]`` keys :func:`settings_for` chooses when the scene does not set them."""

LOW_ORDER_ABOVE = 1.2e-2
"""BDF order 2 when accuracy / L times the number of elements is at least this. The crossover
moves with the mesh: order 2 was the cheaper at 1e-2 m on 6 and 12 elements, down to 1e-5 m on
96 (BDF-5's step is held by the finer mesh's faster modes)."""

RTOL_PER_ACCURACY = {2: 0.003, 5: 0.03}
"""rtol / (accuracy / L) per BDF order, rounded down to the scan's half decades: the largest
factors of the fit that kept every scanned scene within its accuracy. The global error per unit
of rtol L differs 300x between scenes: 0.1-0.3 on the default pendulum, 2-6 at g = 50 m/s^2,
30-60 on the damped steel cantilever under a tip moment, which sets these factors (0.69 of
1e-4 m and of 1e-5 m at BDF-5, 0.57 of 1e-2 m at order 2)."""

VELOCITY_RATIO = {2: 100.0, 5: 10.0}
"""atol_v / atol per BDF order: the velocities held looser than the positions, so that the fine
meshes' fast modes do not set the step (order 2 on 96 elements: 3x fewer steps at 1e-3 m)."""


def _half_decade_below(x: float) -> float:
    """The largest 10^(k/2) (k integer) not above ``x``: the scan's grid of tolerances."""
    return 10.0 ** (math.floor(2.0 * math.log10(x) + 1e-9) / 2.0)


def settings_for(accuracy: float, length: float, elements: int, order: int | None = None) -> dict:
    """BDF order and tolerances for a largest node-position error of ``accuracy`` (m) on a beam
    of length ``length`` (m) in ``elements`` elements:
    ``{"max_order", "rtol" (-), "atol" (m, -), "atol_v" (m/s)}``. ``order``: a BDF order the
    scene fixed; the tolerances are then those of that order (up to 2: order 2's)."""
    if not accuracy > 0 or not math.isfinite(accuracy):
        raise ValueError(f"accuracy={accuracy!r} must be a positive number of metres")
    if not length > 0:
        raise ValueError(f"length={length!r} must be > 0")
    relative = accuracy / length
    chosen = 2 if relative * elements >= LOW_ORDER_ABOVE else 5
    order = chosen if order is None else int(order)
    rtol = _half_decade_below(RTOL_PER_ACCURACY[2 if order <= 2 else 5] * relative)
    # positions are held to rtol L in absolute terms too, slopes (of order 1) to rtol; a beam
    # shorter than 1 m takes the positions' (smaller) value for both
    atol = rtol if length >= 1.0 else _half_decade_below(rtol * length)
    return {"max_order": order, "rtol": rtol, "atol": atol,
            "atol_v": VELOCITY_RATIO[2 if order <= 2 else 5] * atol}


def resolve(spec, length: float, elements: int):
    """``spec`` (a :class:`ancf_core.scene.SolverSpec`) with every key of :data:`CHOSEN_KEYS` it
    leaves unset (None) taken from :func:`settings_for` at its ``accuracy``. The keys taken are
    recorded in ``spec.chosen`` with their values: one still at its recorded value is chosen
    again when the accuracy changes, one given a new value is the user's."""
    earlier = dict(spec.chosen or ())
    unset = [k for k in CHOSEN_KEYS
             if getattr(spec, k) is None or (k in earlier and getattr(spec, k) == earlier[k])]
    if not unset:
        return replace(spec, chosen=None) if spec.chosen else spec
    fixed_order = None if "max_order" in unset else spec.max_order
    settings = settings_for(spec.accuracy, length, elements, fixed_order)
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


def check_settings(spec, options, length: float, elements: int, factor: float):
    """The options of an a-posteriori check run ``factor`` times more accurate than ``options``
    (of a scene whose ``[solver]`` is ``spec``, on a beam ``length`` m long in ``elements``):
    the mapping at ``accuracy / factor`` for keys chosen from the accuracy (so the order can
    rise with it), the run's tolerances divided by ``factor`` for the keys the scene set."""
    chosen = dict(spec.chosen or ())
    fixed_order = None if "max_order" in chosen else options.max_order
    tighter = settings_for(spec.accuracy / factor, length, elements, fixed_order) if chosen \
        else {}
    changes = {}
    for k in ("rtol", "atol", "atol_v"):
        changes[k] = tighter[k] if k in chosen and k in tighter else getattr(options, k) / factor
    if "max_order" in chosen:
        changes["max_order"] = tighter["max_order"]
    return options.but(**changes)
