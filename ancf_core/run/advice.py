"""What a scene's numbers say about the shear element's known limits, told when a run starts.

Measured in docs/verification.md: the shear-deformable element (Omar & Shabana 2001) locks in
two ways. Curvature-thickness locking grows with the element's slenderness l/h (its bending
error in a quarter circle at h/L = 1/100: 9.4e-3 with 16 elements, l/h = 6.3; 6.3e-4 with 32,
l/h = 3.1; the pendulum at h/L = 1/500 with 12 elements, l/h = 42, is 0.13 m off the cable).
Poisson locking: with nu > 0 and the plain laws it bends like a beam of stiffness
(lambda + 2 mu) I = (1 - nu) / ((1 + nu)(1 - 2 nu)) E I (1.346 E I at nu = 0.3; docs/theory.md,
section 14), as the paper's element does.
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
