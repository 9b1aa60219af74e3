"""The fastest vibration a mesh can carry, bounded from one element.

The integrator's step is limited by the beam's fastest modes wherever the BDF order is above 2
(docs/performance.md, "Accuracy"), so the accuracy mapping needs their frequency before any
model is built. The element eigenvalue theorem gives it cheaply: the assembled stiffness and mass
are sums of element matrices (both positive semi-definite, the mass definite), and joints only
remove coordinates, so every natural frequency of the mesh is at most the largest of the
free element's ``omega^2 = eig(K_e, M_e)``, at the straight, stress-free reference state.
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from casadi_models.elements.base import ElementType
from casadi_models.material import Material
from casadi_models.section import Section


@lru_cache(maxsize=256)
def element_frequency_bound(element: ElementType, l: float, section: Section,
                            material: Material) -> float:
    """Largest natural frequency (rad/s) of one free, straight, unstressed element of length
    ``l`` (m): an upper bound of every natural frequency of a mesh of such elements, whatever its
    joints. Undamped; cached, since a scene's every copy asks for it."""
    l = float(l)
    e0 = element._straight_e0(l)
    ref = element.strain_reference(e0, l, section)
    e = ca.SX.sym("e", element.n_coords)
    energy = element.energy_function(l, section, material)
    hessian = ca.Function("K_e", [e], [ca.hessian(energy(e, ref), e)[0]])
    K = np.array(hessian(e0), dtype=float)
    M = element.mass_matrix(e0, l, section, material.rho)
    # K phi = omega^2 M phi as a standard symmetric problem through M = C C'
    C = np.linalg.cholesky(M)
    A = np.linalg.solve(C, np.linalg.solve(C, 0.5 * (K + K.T)).T)
    omega2 = np.linalg.eigvalsh(0.5 * (A + A.T))
    return float(np.sqrt(max(omega2.max(), 0.0)))
