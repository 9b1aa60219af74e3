"""Constitutive laws of the planar continuum: Lame constants and strain-energy densities.

All strains are Green-Lagrange strains expressed in the beam's local frame (axis ``x`` along the
reference centreline, ``y`` across it), see ``docs/theory.md`` section "Elastic energy".
"""

from __future__ import annotations

from dataclasses import dataclass

LAWS = ("svk", "paper")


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
        Strain-energy law: ``"svk"`` (St. Venant-Kirchhoff) or ``"paper"`` (eq. 13 as printed).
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
    """
    lam, mu = lame_parameters(material.E, material.nu)
    normal = 0.5 * (lam + 2.0 * mu) * (E11**2 + E22**2) + lam * E11 * E22
    shear_factor = 2.0 * mu if material.law == "svk" else mu
    return normal + shear_factor * E12**2
