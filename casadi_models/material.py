"""Constitutive laws of the planar continuum: Lame constants and strain-energy densities.

All strains are Green-Lagrange strains expressed in the beam's local frame (axis ``x`` along the
reference centreline, ``y`` across it), see ``docs/theory.md`` section "Elastic energy".
"""

from __future__ import annotations

from dataclasses import dataclass

from casadi_models.vocabulary import LAWS

@dataclass(frozen=True)
class Law:
    """What distinguishes one strain-energy law (facts, not name tests in the formulas).

    Attributes
    ----------
    shear_modulus_factor : float
        The factor of mu on the squared tensor shear strain E12^2: 2 (St. Venant-Kirchhoff,
        mu tr(E^2) has 2 mu E12^2) or 1 (eq. 13 as printed, half the shear energy).
    centreline_part : bool
        Whether the energy is split into a Poisson-free part, integrated with the element's full
        rule, and a Poisson part integrated on the centreline only
        (:func:`poisson_free_density`).
    """

    shear_modulus_factor: float
    centreline_part: bool


LAW_FACTS = {
    "svk": Law(shear_modulus_factor=2.0, centreline_part=False),
    "paper": Law(shear_modulus_factor=1.0, centreline_part=False),
    "svk_split": Law(shear_modulus_factor=2.0, centreline_part=True),
}
"""Every law of :data:`casadi_models.vocabulary.LAWS`, by name."""


@dataclass(frozen=True)
class Material:
    """An isotropic, homogeneous elastic material.

    Attributes
    ----------
    E : float
        Young's modulus (Pa).
    nu : float
        Poisson's ratio (-), in (-1, 0.5).
    rho : float
        Mass density (kg/m^3).
    law : str
        Strain-energy law: ``"svk"`` (St. Venant-Kirchhoff), ``"paper"`` (eq. 13 as printed) or
        ``"svk_split"`` (St. Venant-Kirchhoff with its Poisson part integrated on the centreline
        only, a remedy for Poisson locking; see :func:`poisson_free_density`).
    """

    E: float
    nu: float
    rho: float
    law: str = "svk"

    def __post_init__(self) -> None:
        problems = []
        if not self.E > 0:
            problems.append(f"E={self.E!r} must be > 0")
        if not -1.0 < self.nu < 0.5:
            problems.append(f"nu={self.nu!r} must lie in (-1, 0.5)")
        if not self.rho > 0:
            problems.append(f"rho={self.rho!r} must be > 0")
        if self.law not in LAWS:
            problems.append(f"law={self.law!r} must be one of {LAWS}")
        if problems:
            raise ValueError("invalid material: " + "; ".join(problems))


def lame_parameters(E: float, nu: float) -> tuple[float, float]:
    """Lame constants ``(lambda, mu)`` in Pa of the 3D (plane-strain) law used by eq. 13."""
    lam = E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
    mu = E / (2.0 * (1.0 + nu))
    return lam, mu


def energy_density(E11, E22, E12, material: Material):
    """Strain-energy density (J/m^3) of the Green-Lagrange strain components.

    ``E12`` is the *tensor* shear strain (eq. 10: eps3 = 1/2 e' S_c e).

    - ``svk``: lambda/2 tr(E)^2 + mu tr(E^2), i.e. 1/2 eps' D eps with D = eq. 13 but 4 mu on E12
      (the St. Venant-Kirchhoff energy, frame-invariant).
    - ``paper``: 1/2 eps' D eps with D exactly as printed in eq. 13 (2 mu on E12): the shear
      energy is half of the St. Venant-Kirchhoff value (ERRATA, "a choice the paper makes").
    - ``svk_split``: pointwise the ``svk`` density; it differs from ``svk`` only in how an element
      integrates its two parts (:func:`poisson_free_density`, :func:`poisson_density`).
    """
    lam, mu = lame_parameters(material.E, material.nu)
    normal = 0.5 * (lam + 2.0 * mu) * (E11**2 + E22**2) + lam * E11 * E22
    return normal + LAW_FACTS[material.law].shear_modulus_factor * mu * E12**2


def has_centreline_part(material: Material) -> bool:
    """Whether ``material.law`` puts part of its energy on the centreline (:class:`Law`)."""
    return LAW_FACTS[material.law].centreline_part


def poisson_free_density(E11, E22, E12, material: Material):
    """Poisson-free part psi_0 (J/m^3) of the split St. Venant-Kirchhoff density (``svk_split``).

    psi_0 = E/2 (E11^2 + E22^2) + 2 mu E12^2: Young's modulus on each normal strain, the shear
    modulus on the shear strain, no coupling of E11 and E22. It is the "D0" part of the split of
    the elasticity matrix D = D0 + Dv of the enhanced continuum mechanics approach (Nachbagauer,
    Gruber & Gerstmayr 2013), integrated with the element's full Gauss rule. Bending a
    cross-section that can only stretch uniformly then costs E I, not (lambda + 2 mu) I.
    """
    _, mu = lame_parameters(material.E, material.nu)
    return 0.5 * material.E * (E11**2 + E22**2) + 2.0 * mu * E12**2


def poisson_density(E11, E22, material: Material):
    """Poisson part psi_nu = psi_svk - psi_0 (J/m^3) of ``svk_split`` (the "Dv" part).

    psi_nu = lambda/2 (E11 + E22)^2 - nu mu (E11^2 + E22^2), using E/2 - nu mu = mu. The element
    evaluates it with the strains on the centreline (y = 0) only, weighted by the height, so that
    the linear-in-y bending strain never meets the Poisson coupling. psi_nu alone is indefinite;
    psi_0 + psi_nu is the (positive definite) svk density at every point.
    """
    lam, mu = lame_parameters(material.E, material.nu)
    return 0.5 * lam * (E11 + E22) ** 2 - material.nu * mu * (E11**2 + E22**2)
