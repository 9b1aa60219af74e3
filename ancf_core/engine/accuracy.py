"""``solver.accuracy``: from the position error a user accepts (m) to the integrator's settings.

The mapping (:func:`settings_for`) is the member of a family of mappings, scored on the scans of
the shipped scenes (``benchmarks/accuracy_calibration.py --fit``; docs/performance.md,
"Accuracy"), that kept every scene within its accuracy with the most cases within 1.5x of the
cheapest scanned setting. What it encodes:

- Loose accuracies go to BDF order 2: it is L-stable, so it steps over the beam's fast axial and
  shear vibrations and damps them, where BDF-5 must resolve them (it is unstable on an undamped
  mode for 0.71 < h omega < 9.4). Where loose ends depends on the fastest mode BDF-5 would have to
  resolve (:func:`fastest_frequency`): the finer the mesh or the stiffer the material, the sooner.
- Tight accuracies go to BDF-5 (its error falls as h^5; at order 2 1e-7 m takes 10-40x the
  steps). The velocities are held 10x looser than the positions.
- The tolerances are relative to the beam's length ``L``: coordinates are of order L (positions)
  and 1 (slopes), so a relative tolerance ``rtol`` moves a node by about ``rtol L``; the global
  error is a multiple of that which depends on the motion, hence the safety factors of
  :data:`RTOL_PER_ACCURACY`.

Explicit ``rtol``, ``atol``, ``atol_v`` or ``max_order`` in ``[solver]`` override the mapping key
by key (:func:`chosen_settings`), except that a scene which sets ``atol`` and not ``atol_v``
holds the velocities to its ``atol`` (``atol_v = 0``, as before the mapping existed). The scene's
``method`` (the DAE form) is never changed: the index-1 form is the cheapest where it applies
(docs/performance.md, "Work-precision on the default pendulum").

The integrator is chosen too when ``solver.integrator`` is left out (:func:`integrator_for`):
Bathe's one-step scheme (``"bathe"``, adaptive, :func:`bathe_settings`) on a soft beam whose
fastest mode holds BDF-5's step far below what the motion needs (fine meshes, slender
sections), IDA everywhere else: the eliminated form (an ODE for CVODE), a nearly rigid beam, and
every scene whose fastest mode BDF-5 can follow (docs/performance.md, "Accuracy chooses the
integrator"). Sensitivities are IDAS's: they ask for ``integrator="ida"``
(:func:`chosen_settings`).

The scene keeps what its file says (None for a key left to the accuracy); the values are chosen
where the engine's options are made, :meth:`ancf_core.engine.options.SolverOptions.of`.
"""

from __future__ import annotations

import dataclasses
import math

from ancf_core.scene.spec import DEFAULT_ACCURACY  # noqa: F401 - the scene's default, here too

CHOSEN_KEYS = ("max_order", "rtol", "atol", "atol_v")
"""The ``[solver]`` keys :func:`settings_for` chooses when the scene does not set them (and
``integrator``, :func:`integrator_for`)."""

ONE_STEP_ABOVE = 22.0
"""Bathe's scheme where the fastest mode (rad/s, :func:`fastest_frequency`) times the cube root
of Bathe's rtol (:func:`bathe_settings`) is at least this (rad/s): omega h_B above a constant,
h_B Bathe's step. BDF-5 is stable on an undamped mode only for h omega < 0.71, so its steps grow
with that mode (1.3 omega per simulated second on the cable pendulum, 2107 to 197604 from 6 to
96 elements), while Bathe's L-stable steps follow the motion: h_B ~ 0.063 s rtol^(1/3) on the
pendulums (2500-7000 steps per second at rtol 3.2e-8, the 1e-5 m of the shipped mapping; at
loose tolerances longer: 1.6e-3 s at rtol 3e-6 on the default pendulum, against 9e-4), at
2-2.5x an IDA step's cost: Bathe is the cheaper above a constant of omega rtol^(1/3) near
30 rad/s. The constant is the boundary in the measured table (``python -m
benchmarks.onestep_accuracy``, docs/performance.md "Accuracy chooses the integrator"): on every
soft scene and accuracy there, IDA was the cheaper up to 19.6 (96 shear elements at 1e-5 m, 2.2x)
and Bathe from 24.6 (the default and printed-inertia pendulums at 1e-3 m, 1.5x and 1.4x; 30
chose IDA there); 22 is between them."""

SOFT_BELOW = 30.0
"""...and only on a beam that bends within its motion: slowest bending mode (rad/s,
:func:`slowest_bending`) below this. The steel pendulum (285 rad/s) swings as a rigid body, and
Bathe's large steps over its stiff modes bled its energy (28 % lost in 0.3 s at rtol 1e-3; an
error 100x its error estimate's at rtol 1e-3 to 1e-7, measured): it stays with IDA's BDF-2. The
soft pendulums, slender one included, bend at 0.63 rad/s."""

GRAVITY_GROUP_BELOW = 600.0
"""...and a bending group rho g A L^3 / (E I) (-, :func:`gravity_group`) below this. The group
sets how far gravity bends the pendulum: 251 on the default, slender and cable pendulums, 1281 at
g = 50 m/s^2, where the motion amplifies adaptive Bathe's local errors ten times more (K = 38
needed at 1e-2 to 1e-4 m against at most 3.9, :data:`BATHE_ERROR_FACTOR`) and BDF-5, whose error
falls as h^5, was 10-20x cheaper for the same error. Two measured groups, the threshold between
them: a heuristic."""

BATHE_ERROR_FACTOR = 4.0
"""K in the largest node error ~ K L rtol^(2/3) (m) of adaptive Bathe runs over 1 s
(:mod:`ancf_core.engine.onestep`: local errors of steps h ~ rtol^(1/3) add up): the largest K
that the scans of the scenes it is chosen on needed at 1e-2 to 1e-6 m, rounded up (slender
pendulum 3.9, the 24- and 96-element cable pendulums 1.8, the 96-element default 1.6). The
error test holds every coordinate to atol, gradients included. Held to atol / (L / 2 pi)
instead (a gradient error counted as the distance it moves the points of a deformation of
wavelength L), 96 cable elements took 6216 steps at 1e-5 m instead of 14186, but the slender
pendulum's tip then missed 1e-3 to 1e-5 m by 1.8-2.2x, and at the K = 9 that repairs it the
96 elements took 12435 steps again (scratch runs against fixed-step Bathe at 2.5e-5 s)."""

LOW_ORDER_ABOVE = 5.0
"""BDF order 2 when accuracy / L times :func:`fastest_frequency` (rad/s) is at least this (rad/s).
The crossover moves with the fastest mode: order 2 was the cheaper at 1e-2 m on 6 and 12 shear
elements of the soft pendulum (fastest 860 and 1700 rad/s), down to 1e-3 m on 96 (13600 rad/s);
on the steel pendulum (784000 rad/s) and the slider-crank (2.6e6 rad/s) down to 1e-5 m and
beyond. The fit ranks 1.7 and 5 equal in cases within the goals; 5 has the lower mean cost (the
cable pendulum at 1e-3 m stays at BDF-5)."""

DAMPED_SECTOR = math.radians(51.84)
"""BDF-5 is stable on every eigenvalue h lambda within this angle of the negative real axis
(A(alpha)-stability; tests/unit/test_accuracy.py). A mode of damping ratio zeta has its
eigenvalue at arccos(zeta) from that axis: BDF-5 steps over it whatever h once zeta >= cos(alpha),
0.618."""

RTOL_PER_ACCURACY = {2: 0.001, 5: 0.03}
"""rtol / (accuracy / L) per BDF order, rounded down to the scan's half decades: the largest
factors of the fit that kept every scanned scene within its accuracy. The global error per unit
of rtol L differs 1000x between scenes: 0.1-0.3 on the default pendulum, 2-6 at g = 50 m/s^2,
30-60 on the damped steel cantilever under a tip moment, which sets BDF-5's factor (0.69 of
1e-4 m and of 1e-5 m); at order 2 the undamped slender pendulum sets it (at 0.003 it missed
1e-4 m by 1.38x: 1.4e-4 m at rtol 1e-7, 8.6e-7 m at 3.2e-8)."""

VELOCITY_RATIO = {2: 10.0, 5: 10.0}
"""atol_v / atol per BDF order: the velocities held looser than the positions, so that the fast
modes do not set the step. 10, not the 100 that is cheaper on the soft pendulums (3x fewer steps
on 96 elements at 1e-3 m): at order 2 with 100 the undamped steel pendulum missed 1e-2 to 1e-4 m
by 2.3-15x, with 10 it reaches 0.30-0.53 of them
(``benchmarks/accuracy_calibration.py --fit`` on the scans with the steel pendulum's)."""


def _half_decade_below(x: float) -> float:
    """The largest 10^(k/2) (k integer) not above ``x``: the scan's grid of tolerances."""
    return 10.0 ** (math.floor(2.0 * math.log10(x) + 1e-9) / 2.0)


def bdf_growth(order: int, z: complex) -> float:
    """Largest root modulus (-) of fixed-step BDF of ``order`` (1..6) on y' = lambda y with
    h lambda = ``z``: above 1 the step amplifies that mode. The root condition behind
    :data:`DAMPED_SECTOR` and the unstable band 0.71 < h omega < 9.4 of BDF-5 on an undamped
    mode (tests/unit/test_accuracy.py)."""
    import numpy as np

    if not 1 <= int(order) <= 6:
        raise ValueError(f"order={order!r} must be 1..6")
    coefficients = np.zeros(order + 1, dtype=complex)  # of y_{n+1}, y_n, ..., y_{n+1-order}
    for j in range(1, order + 1):  # sum_j nabla^j / j
        for i in range(j + 1):
            coefficients[i] += (-1) ** i * math.comb(j, i) / j
    coefficients[0] -= z
    return float(np.abs(np.roots(coefficients)).max())


def fastest_frequency(beam, material) -> float:
    """The fastest natural frequency (rad/s) BDF-5 would have to resolve on a beam (a
    :class:`ancf_core.scene.BeamSpec`) of ``material`` (a :class:`ancf_core.scene.MaterialSpec`):
    the element bound of :func:`casadi_models.spectrum.element_frequency_bound`, or, with
    Kelvin-Voigt damping ``beta`` (s; modal damping ratio beta omega / 2), the frequency above
    which the modes are damped into BDF-5's stable sector, 2 cos(alpha) / beta, if lower."""
    # imported here: loading and checking a scene does not load casadi (tests/unit/test_scene.py)
    from casadi_models.elements import element_type
    from casadi_models.material import Material
    from casadi_models.section import Section
    from casadi_models.spectrum import element_frequency_bound

    bound = element_frequency_bound(
        element_type(beam.element), beam.length / beam.elements, Section(beam.width, beam.height),
        Material(material.E, material.nu, material.rho, material.law))
    if material.damping > 0:
        bound = min(bound, 2.0 * math.cos(DAMPED_SECTOR) / material.damping)
    return bound


def slowest_bending(beam, material) -> float:
    """The slowest bending frequency (rad/s) of ``beam`` (a :class:`ancf_core.scene.BeamSpec`) of
    ``material``, clamped at one end: 3.516 sqrt(E I / (rho A L^4)) (Euler-Bernoulli), I / A =
    h^2 / 12. Whether the beam bends within a motion of seconds, or moves as a rigid body."""
    return 3.516 * math.sqrt(material.E * beam.height**2 / (12.0 * material.rho)) / beam.length**2


BATHE_STEP_PER_CBRT_RTOL = 0.063
"""Bathe's adaptive step h_B (s) per rtol^(1/3) on the pendulums: 2500-7000 steps a second at
rtol 3.2e-8 (``benchmarks.onestep_accuracy``'s scan), h ~ rtol^(1/3) for a second-order
local error. :data:`ONE_STEP_ABOVE` and :func:`bathe_settings` read it."""

BATHE_VELOCITY_STEPS = 10.0
"""atol_v of adaptive Bathe is atol / (this x h_B) (1/s), of both one-step integrators at a
fixed ``solver.step`` h atol / (this x h). The velocities enter only Newton's
test (the error estimate is the positions'), and a velocity error dv moves a stage's positions
by about h dv: held to atol / (10 h_B) that is a tenth of atol. At a fixed step the velocities
were held to 10 atol (:data:`VELOCITY_RATIO`, IDA's) before: on 24 cable elements at 1e-5 m,
Bathe at h = 3.1e-4 s took 3.3 Newton iterations a step, 2.1 at atol / (10 h) (32 atol), its
tip error the same 7.0e-6 m; generalized-alpha at 2.1e-4 s 2.9 and 2.0, 7.5e-6 m both; the PD
loop of ``benchmarks.fmu_loop`` at a fixed 1 ms 6476 and 5543 iterations, 3.5e-7 and 3.8e-7 m
(scratch runs). Held at atol instead, the
velocities of the fast modes set Newton's work: 4.9 iterations a step on 96 cable elements at
1e-5 m against 2.1 at 1000 atol (this rule's 1100 there), 3.0 s against 1.5 s, the same error;
1000 atol at 1e-2 m, where steps are 30x longer, put the slender pendulum at 1.75e-2 m (this
rule gives 35 atol there). Measured side by side with scratch runs of
``benchmarks.accuracy_scan.Runner``; the shipped rule in ``python -m
benchmarks.onestep_accuracy``."""


def gravity_group(scene) -> float:
    """The bending group rho g A L^3 / (E I) (-) of ``scene``'s beam under its gravity: how far
    its own weight bends it, 12 rho g L^3 / (E h^2) for the rectangular section."""
    b, m = scene.beam, scene.material
    return 12.0 * m.rho * abs(scene.gravity.g) * b.length**3 / (m.E * b.height**2)


def integrator_for(scene) -> str:
    """The integrator ``solver.accuracy`` chooses for ``scene`` when its ``solver.integrator``
    is left out: ``"bathe"`` on a soft beam (:data:`SOFT_BELOW`, :data:`GRAVITY_GROUP_BELOW`)
    whose fastest mode holds BDF-5 to steps far shorter than Bathe's (:data:`ONE_STEP_ABOVE`)
    or that has FMU inputs (``fmu.inputs``: IDA restarts at every input
    change, 29x the cost of the held input in a 1 ms loop, docs/fmu.md), in an implicit DAE
    form, with every tolerance left to the accuracy; ``"ida"`` else."""
    solver = scene.solver
    if solver.integrator is not None:
        return solver.integrator
    if solver.method == "eliminate" or solver.step is not None:
        return "ida"  # the one-step integrators take the implicit forms; a step is theirs
    if any(getattr(solver, k) is not None for k in CHOSEN_KEYS):
        return "ida"  # tolerances (or a BDF order) a scene sets were meant for IDA
    if slowest_bending(scene.beam, scene.material) >= SOFT_BELOW:
        return "ida"
    if gravity_group(scene) >= GRAVITY_GROUP_BELOW:
        return "ida"
    if scene.fmu.inputs:
        return "bathe"  # a master sets inputs every communication step: each restarts IDA
    rtol = bathe_settings(solver.accuracy, scene.beam.length, solver.t_end)["rtol"]
    omega = fastest_frequency(scene.beam, scene.material)
    return "bathe" if omega * rtol ** (1.0 / 3.0) >= ONE_STEP_ABOVE else "ida"


def _check(accuracy: float, length: float) -> None:
    """ValueError unless ``accuracy`` (m) and ``length`` (m) are positive and finite."""
    if not accuracy > 0 or not math.isfinite(accuracy):
        raise ValueError(f"accuracy={accuracy!r} must be a positive number of metres")
    if not length > 0:
        raise ValueError(f"length={length!r} must be > 0")


BATHE_DURATION_EXPONENT = 1.5
"""Beyond 1 s Bathe's error factor grows as T^this, T = duration / 1 s. The local errors add up
over the run (T^1), and on a swinging beam the scheme's phase error, a frequency error of order
h^2, moves the nodes by a further amplitude x frequency error x T (T^2): the 3 s root-torque
pendulum needed K = 8.3-18 at 1e-2 to 1e-4 m (2.1-4.5 times :data:`BATHE_ERROR_FACTOR`,
T^0.7-T^1.4); with T^1 (12) Bathe missed 1e-3 m there by 1.1x (docs/performance.md). The only
shipped scene longer than 1 s: the exponent is that scene's, between the two mechanisms."""


def bathe_settings(accuracy: float, length: float, duration: float = 1.0) -> dict:
    """Tolerances of adaptive Bathe for a largest node error of ``accuracy`` (m) on a beam of
    ``length`` (m) over a run of ``duration`` (s): rtol = (accuracy / (K L T^p))^(3/2),
    K = :data:`BATHE_ERROR_FACTOR`, T = max(1, duration / 1 s), p =
    :data:`BATHE_DURATION_EXPONENT` (the local and phase errors add up over the run); atol as
    :func:`settings_for`'s, the velocities' at atol / (10 h_B) (:data:`BATHE_VELOCITY_STEPS`;
    they enter Newton's test, not the error estimate). ``max_order`` is IDA's and unread here; it is 5 so
    the options stay valid."""
    _check(accuracy, length)
    if not duration > 0 or not math.isfinite(duration):
        raise ValueError(f"duration={duration!r} must be a positive number of seconds")
    growth = max(1.0, duration) ** BATHE_DURATION_EXPONENT
    rtol = (accuracy / (BATHE_ERROR_FACTOR * length * growth)) ** 1.5
    atol = rtol if length >= 1.0 else rtol * length
    step = BATHE_STEP_PER_CBRT_RTOL * rtol ** (1.0 / 3.0)  # s, Bathe's step to expect
    return {"max_order": 5, "rtol": rtol, "atol": atol,
            "atol_v": atol / (BATHE_VELOCITY_STEPS * step)}


def settings_for(accuracy: float, length: float, fastest: float, order: int | None = None) -> dict:
    """BDF order and tolerances for a largest node-position error of ``accuracy`` (m) on a beam
    of length ``length`` (m) whose fastest mode to resolve is ``fastest`` (rad/s,
    :func:`fastest_frequency`): ``{"max_order", "rtol" (-), "atol" (m, -), "atol_v" (m/s)}``.
    ``order``: a BDF order the scene fixed; the tolerances are then those of that order (up to 2:
    order 2's)."""
    _check(accuracy, length)
    if not fastest > 0 or not math.isfinite(fastest):
        raise ValueError(f"fastest={fastest!r} must be a positive frequency in rad/s")
    relative = accuracy / length
    chosen = 2 if relative * fastest >= LOW_ORDER_ABOVE else 5
    order = chosen if order is None else int(order)
    rtol = _half_decade_below(RTOL_PER_ACCURACY[2 if order <= 2 else 5] * relative)
    # positions are held to rtol L in absolute terms too, slopes (of order 1) to rtol; a beam
    # shorter than 1 m takes the positions' (smaller) value for both
    atol = rtol if length >= 1.0 else _half_decade_below(rtol * length)
    return {"max_order": order, "rtol": rtol, "atol": atol,
            "atol_v": VELOCITY_RATIO[2 if order <= 2 else 5] * atol}


def chosen_settings(scene, integrator: str | None = None) -> dict:
    """The keys of :data:`CHOSEN_KEYS` that ``scene``'s ``[solver]`` leaves unset (None), with
    the values chosen for them at its ``accuracy`` (m) on its beam, and ``integrator`` when the
    scene leaves it out (:func:`integrator_for`); ``{}`` when the scene sets them all. With
    adaptive Bathe the tolerances are :func:`bathe_settings`', else :func:`settings_for`'s (a
    BDF order the scene sets is kept and the tolerances are that order's). A scene that sets
    ``atol`` and not ``atol_v`` gets ``atol_v = 0`` (the velocities at its atol).
    ``integrator``: the integrator the caller must use (sensitivities: ``"ida"``), chosen
    over the accuracy's when the scene leaves it out."""
    solver = scene.solver
    chosen = {}
    if solver.integrator is None:
        chosen["integrator"] = integrator or integrator_for(scene)
    used = solver.integrator or chosen["integrator"]
    unset = [k for k in CHOSEN_KEYS if getattr(solver, k) is None]
    if not unset:
        return chosen
    if used == "bathe" and solver.step is None:
        settings = bathe_settings(solver.accuracy, scene.beam.length, solver.t_end)
        if "max_order" not in unset:
            settings["max_order"] = solver.max_order
    else:
        fixed_order = None if "max_order" in unset else solver.max_order
        settings = settings_for(solver.accuracy, scene.beam.length,
                                fastest_frequency(scene.beam, scene.material), fixed_order)
        if solver.step is not None:  # a one-step integrator's fixed step
            settings["atol_v"] = settings["atol"] / (BATHE_VELOCITY_STEPS * solver.step)
    if "atol_v" in unset and "atol" not in unset:
        settings["atol_v"] = 0.0  # the velocities at the user's atol
    return {**chosen, **{k: settings[k] for k in unset}}


def report(scene, options) -> dict:
    """For run.json (``solver.accuracy``): the accuracy ``scene`` asks for (m), the keys chosen
    from it (:func:`chosen_settings`) and the ones the scene set, whether the run used the
    chosen values (``options``, the :class:`ancf_core.engine.options.SolverOptions` that ran)
    and, when the BDF order or the integrator was chosen, the fastest mode (rad/s,
    :func:`fastest_frequency`) it was chosen on."""
    chosen = chosen_settings(scene)
    out = {"requested_m": scene.solver.accuracy,
           "chosen": chosen,
           "set_by_scene": [k for k in CHOSEN_KEYS if k not in chosen],
           "run_as_chosen": all(getattr(options, k) == v for k, v in chosen.items())}
    if "max_order" in chosen or "integrator" in chosen:
        out["fastest_mode_rad_s"] = fastest_frequency(scene.beam, scene.material)
    return out


def check_settings(scene, options, factor: float):
    """The options of an a-posteriori check run ``factor`` times more accurate than ``options``
    (a run of ``scene``): the mapping at ``solver.accuracy / factor`` for the keys chosen from
    the accuracy (so the order can rise with it; the integrator stays the run's), the run's
    tolerances divided by ``factor`` for the keys the scene set, and a fixed step (s, a one-step integrator's) divided by
    sqrt(``factor``): both one-step integrators are of second order, so their error falls by
    about ``factor`` (left as it was, the check would rerun the same steps and find no error)."""
    chosen = chosen_settings(scene)
    tighter = {}
    if chosen:  # the mapping at the tighter accuracy, for the integrator that ran
        solver = dataclasses.replace(scene.solver, accuracy=scene.solver.accuracy / factor)
        tighter = chosen_settings(dataclasses.replace(scene, solver=solver), options.integrator)
    changes = {}
    for k in ("rtol", "atol", "atol_v"):
        changes[k] = tighter[k] if k in chosen and k in tighter else getattr(options, k) / factor
    if "max_order" in chosen:
        changes["max_order"] = tighter["max_order"]
    if options.step is not None:
        changes["step"] = options.step / math.sqrt(factor)
    return options.but(**changes)
