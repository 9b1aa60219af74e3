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


def rest_modes(system, e0, u=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The modes of a mechanical system (:class:`casadi_models.dae.MechanicalSystem`) linearised
    at rest at ``e0``: K = -dQ/de and M restricted to the joints' admissible motions (the null
    space of C_e), K phi = omega^2 M phi. Returns the frequencies (rad/s, ascending, rigid modes
    first at ~0), the mass-normalised shapes (n x modes, one column each) and Q(e0) (N, N m),
    the load at rest. ``u``: the inputs (default none)."""
    import scipy.linalg as sla

    s = system
    u = ca.DM() if u is None else u
    lin = ca.Function("lin", [s.e, s.v, s.t, s.u],
                      [ca.jacobian(s.Q, s.e), s.Q, ca.jacobian(s.C, s.e)])
    K, Q, Ce = (np.array(x) for x in lin(e0, 0, 0, u))
    M = np.array(ca.DM(s.M).full())
    N = sla.null_space(Ce) if Ce.size else np.eye(len(e0))
    omega2, psi = sla.eigh(N.T @ -K @ N, N.T @ M @ N)
    return np.sqrt(np.maximum(omega2, 0.0)), N @ psi, Q.ravel()
