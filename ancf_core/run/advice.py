"""Advice to the user, in one place: what a scene's numbers say about the element's known limits
(told when a run starts), and what to change in the scene when a run fails or goes wrong.

Measured in docs/verification.md: the shear-deformable element (Omar & Shabana 2001) locks in
two ways. Curvature-thickness locking grows with the element's slenderness l/h (its bending
error in a quarter circle at h/L = 1/100: 9.4e-3 with 16 elements, l/h = 6.3; 6.3e-4 with 32,
l/h = 3.1; the pendulum at h/L = 1/500 with 12 elements, l/h = 42, is 0.13 m off the cable).
Poisson locking: with nu > 0 and the plain laws it bends like a beam of stiffness
(lambda + 2 mu) I = (1 - nu) / ((1 + nu)(1 - 2 nu)) E I (1.346 E I at nu = 0.3; docs/theory.md,
section 14), as the paper's element does.

The engine reports what failed (SUNDIALS flag names, step counts); the run room adds what to
change when it catches that (:func:`with_flag_advice`, :func:`failure_cycle_advice`), since the
engine cannot import the run room. This module imports nothing of the package.
"""

from __future__ import annotations

import math

SLENDER_ELEMENT = 4.0
"""Element length over section height above which a run is warned of curvature-thickness
locking (between the measured 3.1, error 6e-4, and 6.3, error 1e-2)."""


def section_height(beam) -> float:
    """The in-plane height h (m) of the beam's section (of the equivalent rectangle when the
    scene gives area and second moment)."""
    if beam.height is not None:
        return float(beam.height)
    return math.sqrt(12.0 * beam.second_moment / beam.area)


def locking_advice(scene) -> tuple[list[str], list[str]]:
    """(warnings, notes) for a shear-element scene in a regime the verification measures as
    locking; empty for the cable and the locking-free element (docs/theory.md, section 16)."""
    if scene.beam.element != "shear":
        return [], []
    warnings, notes = [], []
    b = scene.beam
    ratio = b.length / b.elements / section_height(b)
    if ratio > SLENDER_ELEMENT:
        warnings.append(
            f"the shear element locks at this slenderness: element length / section height = "
            f"{ratio:.1f} (beam.length / beam.elements / beam.height), above "
            f"{SLENDER_ELEMENT:g}; large bending comes out too stiff (docs/verification.md: "
            f"1e-2 of the curvature at 6.3, 0.13 m at 42). Use beam.element = "
            f"'shear_locking_free' (or 'cable', without shear) for a slender beam, or more than "
            f"{math.ceil(b.length / (SLENDER_ELEMENT * section_height(b)))} elements")
    nu = scene.material.nu
    if nu != 0 and scene.material.law in ("svk", "paper"):
        stiffer = (1 - nu) / ((1 + nu) * (1 - 2 * nu))
        notes.append(
            f"material.law = '{scene.material.law}' with nu = {nu:g}: the shear element bends like "
            f"a beam of {stiffer:.3f} E I (Poisson locking, as the paper's element does; "
            f"docs/theory.md, section 14); law = 'svk_split' or beam.element = "
            f"'shear_locking_free' bends with E I")
    return warnings, notes


STRAIN_RANGE = 0.1
"""Largest strain (-) a result is trusted with under the project's laws (Saint Venant-Kirchhoff
and the paper's): they are meant for large rotations at small strain. At 10 % uniaxial strain
the SVK stress E (lambda^3 - lambda) / 2 is already 15 % above linear elasticity's and 27 %
above an incompressible neo-Hookean solid's of the same E; in compression it peaks at
lambda = 1/sqrt(3) and then softens, which no solid does."""


def strain_advice(strain: float, at: float, law: str) -> str | None:
    """A warning when the largest strain (-) of a result, at arc length ``at`` (m), exceeds
    :data:`STRAIN_RANGE`, else None."""
    if strain <= STRAIN_RANGE:
        return None
    return (f"the largest strain is {100 * strain:.3g} % (at x = {at:.4g} m from the root), "
            f"beyond the {100 * STRAIN_RANGE:g} % that material.law = '{law}' is meant for "
            f"(large rotations, small strains): the result is that law's, not a real "
            f"material's; check the loads (loads[k].value) and material.E")


# ----------------------------------------------------------------- the engine's failures
SINGULAR_NEWTON = ("the Newton matrix is singular: a mechanism too few joints hold (joints), or "
                   "solver.method = 'ggl'")
"""IDA_LSETUP_FAIL and IDA_LSOLVE_FAIL: the band or dense LU fails on a zero pivot, in the
factorisation or in the solve with it; both mean the same matrix, so the same advice."""

FLAG_ADVICE = {
    "IDA_TOO_MUCH_WORK": "more than solver.max_steps steps between two outputs: raise "
                         "solver.max_steps, or loosen solver.rtol / solver.atol (a stiff, damped "
                         "scene: set solver.atol_v)",
    "IDA_TOO_MUCH_ACC": "solver.rtol / solver.atol ask for more than double precision gives "
                        "here: loosen them",
    "IDA_ERR_FAIL": "the error test failed repeatedly: loosen solver.rtol / solver.atol, or set "
                    "solver.max_order = 2 and solver.atol_v for stiff modes",
    "IDA_CONV_FAIL": "Newton did not converge: set solver.max_order = 2, tighten solver.rtol, "
                     "or use more beam.elements",
    "IDA_LINIT_FAIL": "the linear solver could not start: the model is too large for memory "
                      "(beam.elements)",
    "IDA_LSETUP_FAIL": SINGULAR_NEWTON,
    "IDA_LSOLVE_FAIL": SINGULAR_NEWTON,
    "IDA_RES_FAIL": "the equations gave NaN or inf: the beam inverted or a number overflowed; "
                    "check material.E, gravity.g and loads[k].value, or tighten solver.rtol",
    "IDA_REP_RES_ERR": "the equations gave NaN or inf repeatedly: check material.E, gravity.g "
                       "and loads[k].value, or tighten solver.rtol",
    "IDA_FIRST_RES_FAIL": "the equations gave NaN or inf at the start: check material.E, "
                          "gravity.g and loads[k].value",
    "IDA_NO_RECOVERY": "the equations failed and IDA could not recover: tighten solver.rtol",
    "IDA_ILL_INPUT": "IDA refused its input: check solver.rtol, solver.atol and solver.t_end",
    "IDA_BAD_EWT": "an error weight became zero: raise solver.atol (and solver.atol_v)",
}
"""What to change in the scene for each SUNDIALS failure, by the flag names the engine reports
(:data:`ancf_core.engine.backends.IDA_FLAGS`). IDA_BAD_T has none: an output time behind the
integrator is a bug of ours, not the scene's."""


def with_flag_advice(reason: str | None) -> str | None:
    """An engine failure ``reason`` (a flag name, ``IDA_CONV_FAIL``) with what to change in the
    scene: ``IDA_CONV_FAIL (Newton did not converge: ...)``; unchanged when there is none."""
    advice = FLAG_ADVICE.get(reason) if reason else None
    return f"{reason} ({advice})" if advice else reason


FAILURE_CYCLE_SHARE = 0.25
"""Share of IDA steps that fail its error test above which a run is in a failure cycle: the
damped steel cantilevers at atol_v = atol failed 50-92 % of their steps (12x the cost of the
scenes' atol_v = 100 atol, up to 4e-6 m off at rtol 1e-8; docs/performance.md, "Velocity
tolerance on damped steel"), healthy runs measured 0-5 % (the default pendulum 0-2 %)."""


def failure_cycle_advice(stats: dict, solver) -> str | None:
    """A warning when IDA failed its error test on more than FAILURE_CYCLE_SHARE of its steps
    (at least 100 steps; ``stats`` of :func:`ancf_core.engine.integrate.integrate`), else None:
    the run was far dearer, and often less accurate, than its tolerances promise."""
    steps, fails = int(stats.get("nsteps", 0)), int(stats.get("netfails", 0))
    if steps < 100 or fails <= FAILURE_CYCLE_SHARE * steps:
        return None
    hint = ("set solver.atol_v (m/s) to about 100 atol for a stiff, damped scene"
            if getattr(solver, "atol_v", 0.0) <= 0 else "tighten rtol or loosen solver.atol_v")
    return (f"the integrator failed its error test on {fails} of {steps} steps "
            f"({100 * fails / steps:.0f} %): a failure cycle, usually fast damped modes whose "
            f"velocities are held to atol = {solver.atol:g}; {hint} (docs/performance.md, "
            f"\"Velocity tolerance on damped steel\")")


def start_failure(scene, err: RuntimeError) -> ValueError | None:
    """A ValueError naming the beam's keys for CasADi's failure to solve the consistent start
    (the KKT system [M -C_e'; C_e 0] of the initial accelerations), else None. Its linear solve
    refuses a matrix whose entries span about 1e15 (measured: a 4-element pendulum with
    beam.height = 1e-5 m or a 1 mm beam of 0.1 mm section), within what the scene checks pass."""
    text = str(err)
    if "Evaluation failed" not in text or "consistent" not in text:
        return None
    b, m = scene.beam, scene.material
    return ValueError(
        f"beam.length = {b.length!r} ({b.elements} elements), beam.height = {b.height!r}, "
        f"beam.width = {b.width!r}, material.rho = {m.rho!r}: CasADi could not solve for the "
        "start's accelerations (its mass matrix, in SI units, spans more decades than the "
        "solve resolves); use a unit of length near the beam's size, or a thicker section")


def memory_advice(scene, need: float, have: float) -> str | None:
    """The refusal of a run whose interpreted engine would hold ``need`` bytes, more than half
    the machine's ``have`` (it would swap or be killed without a word), else None."""
    if need <= 0.5 * have:
        return None
    return (f"beam.elements = {scene.beam.elements}: the interpreted engine (no C compiler, or "
            f"solver.compiled = false) would hold about {need / 1e9:.3g} GB of dense Newton "
            f"matrices, more than half this machine's {have / 1e9:.3g} GB; use fewer elements "
            f"or compiled code (a C compiler and solver.compiled = 'auto')")


ENERGY_DRIFT = 0.01
"""Share of the energy scale by which T + U + V may leave its start in a conservative scene
before a run says so: the default pendulum drifts 1e-6 of it at the default tolerances, steel at
rtol = atol = 1e-2 ended at 2x the scale and reported "ok" (measured)."""


def energy_drift_advice(results, scene, options) -> str | None:
    """A warning when a conservative scene's total energy drifted by more than ENERGY_DRIFT of
    its energy scale (the largest kinetic, strain or potential energy change), else None.
    Conservative: no damping, no driven joint (crank), no input signal (FMU inputs are zero in a
    direct run). ``options``: the run's SolverOptions (their tolerances are named)."""
    import numpy as np

    names = results.names
    if (scene.material.damping > 0 or any(j.kind == "crank" for j in scene.joints) or scene.inputs
            or "energy_total" not in names or len(results.data) < 2):
        return None
    E = results["energy_total"]
    V = results["energy_potential"]
    scale = max(np.abs(results["energy_kinetic"]).max(), np.abs(results["energy_strain"]).max(),
                np.abs(V - V[0]).max())
    drift = float(np.abs(E - E[0]).max())
    if scale <= 0 or drift <= ENERGY_DRIFT * scale:
        return None
    return (f"the total energy drifted by {drift:.3g} J, {100 * drift / scale:.0f} % of the "
            f"energy scale {scale:.3g} J, in a scene that conserves it: the integration error is "
            f"large; tighten solver.rtol and solver.atol (now {options.rtol:g}, "
            f"{options.atol:g})")


NO_EQUILIBRIUM = ("no load factor converged: do the joints hold every rigid motion of the "
                  "beam? (a pinned pendulum under gravity has no equilibrium near its reference)")
"""What a static solution that failed at its first load step says about the scene."""
