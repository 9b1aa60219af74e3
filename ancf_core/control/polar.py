"""The free nodal vectors of a pinned or clamped beam as magnitude and angle: a parametrisation
of an OCP's coordinates (:func:`ancf_core.control.ocp.ocp_model`) for Newton-type solvers
(``docs/optimal_control.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ancf_core.control.ocp import OcpModel, scene_parameters


@dataclass(frozen=True)
class PolarCoordinates:
    """The coordinates q of a beam pinned or clamped at the root, in magnitude-angle form.

    Each free position r_i becomes the chord r_i - r_(i-1) to the previous node as (length / l,
    angle), each free gradient vector (r_x, r_y) as (length, angle); a vector with one component
    fixed by a clamp stays Cartesian. Stretches then are single variables and a rotation, of one
    vector or of the whole beam, changes angles only: a Newton step that turns the beam does not
    stretch it (in Cartesian coordinates the linearised rotation stretches by angle^2 / 2, which
    the axial stiffness turns into huge force residuals).

    Attributes
    ----------
    items : tuple
        Per variable pair: (kind, q index of the x component, base), kind ``"chord"`` (base: the
        previous node's position, a q index pair or a constant), ``"vector"`` or ``"cartesian"``.
    l : float
        Element length (m), the scale of chord lengths.
    """

    items: tuple
    l: float
    n_q: int

    @classmethod
    def of(cls, ocp: OcpModel) -> "PolarCoordinates":
        """The polar form of ``ocp``'s coordinates; the root position must be fixed by a joint."""
        beam = ocp.model.beam
        nq = ocp.x.numel() // 2
        where = -np.ones(beam.n, int)  # q index of every nodal coordinate, -1 if eliminated
        picked = np.array(ocp.state(np.arange(beam.n, dtype=float), np.zeros(beam.n))).ravel()
        where[picked[:nq].astype(int)] = np.arange(nq)
        # the joints' fixed coordinates, at x = 0 (any parameter values: they depend on none)
        e_fixed, _ = ocp.coordinates(np.zeros(ocp.x.numel()), np.zeros(ocp.u.numel()),
                                     *scene_parameters(ocp))
        e_fixed = np.array(e_fixed).ravel()
        items, previous = [], None
        for node in range(beam.mesh.n_nodes):
            dofs = beam.mesh.node_dofs(node)
            for k in range(0, len(dofs), 2):
                i, j = where[dofs[k]], where[dofs[k + 1]]
                if k == 0:
                    if node == 0 and (i >= 0 or j >= 0):
                        raise ValueError(
                            "polar coordinates need the root position fixed by a joint")
                    if node > 0:
                        items.append(("chord", int(i), previous))
                    previous = int(i) if node > 0 else tuple(e_fixed[dofs[:2]])
                elif i >= 0 and j >= 0:
                    items.append(("vector", int(i), None))
                else:
                    items.extend(("cartesian", int(m), None) for m in (i, j) if m >= 0)
        return cls(tuple(items), beam.mesh.element_length, nq)

    @property
    def size(self) -> int:
        """Number of variables (= n_q)."""
        return self.n_q

    def q(self, p):
        """Coordinates q (casadi expression) of the polar variables ``p`` (n_q x 1)."""
        q, k = [None] * self.n_q, 0
        for kind, i, base in self.items:
            if kind == "cartesian":
                q[i] = p[k]
                k += 1
                continue
            direction = ca.vertcat(ca.cos(p[k + 1]), ca.sin(p[k + 1]))
            r = (p[k] * direction if kind == "vector"
                 else self.l * p[k] * direction + self._base(q, base))
            q[i], q[i + 1] = r[0], r[1]
            k += 2
        return ca.vertcat(*q)

    def rates(self, p, qdot):
        """The rates p' (casadi expression) of the polar variables ``p`` moving with the
        coordinate rates ``qdot`` (n_q x 1): the inverse of dq = (dq/dp) dp, pair by pair. A
        chord or vector (rho, a) with d = (cos a, sin a), n = (-sin a, cos a) and its change
        dr (a chord's relative to its base node) has rho' = d . dr / s and a' = n . dr / (s rho),
        s = l for a chord, 1 for a vector."""
        dp, k = [], 0
        for kind, i, base in self.items:
            if kind == "cartesian":
                dp.append(qdot[i])
                k += 1
                continue
            c, s = ca.cos(p[k + 1]), ca.sin(p[k + 1])
            dr = ca.vertcat(qdot[i], qdot[i + 1])
            if kind == "chord" and not isinstance(base, tuple):
                dr = dr - ca.vertcat(qdot[base], qdot[base + 1])
            scale = self.l if kind == "chord" else 1.0
            dp.extend([(c * dr[0] + s * dr[1]) / scale,
                       (-s * dr[0] + c * dr[1]) / (scale * p[k])])
            k += 2
        return ca.vertcat(*dp)

    def of_q_symbolic(self, q):
        """Polar variables (casadi expression) of coordinates ``q``; angles in (-pi, pi]."""
        p = []
        for kind, i, base in self.items:
            if kind == "cartesian":
                p.append(q[i])
                continue
            r = ca.vertcat(q[i], q[i + 1])
            if kind == "chord":
                r = r - self._base(q, base)
            scale = self.l if kind == "chord" else 1.0
            p.extend([ca.norm_2(r) / scale, ca.atan2(r[1], r[0])])
        return ca.vertcat(*p)

    @property
    def angles(self) -> np.ndarray:
        """Mask of the angle variables."""
        mask = []
        for kind, _, _ in self.items:
            mask.extend([False] if kind == "cartesian" else [False, True])
        return np.array(mask)

    def of_q(self, q) -> np.ndarray:
        """Polar variables of coordinates ``q`` (numpy); angles in (-pi, pi] (unwrap in time)."""
        q = np.asarray(q, float)
        p = []
        for kind, i, base in self.items:
            if kind == "cartesian":
                p.append(q[i])
                continue
            r = q[i : i + 2] - (np.asarray(self._base(q, base), float) if kind == "chord" else 0.0)
            p.extend([np.hypot(*r) / (self.l if kind == "chord" else 1.0), np.arctan2(r[1], r[0])])
        return np.array(p)

    @staticmethod
    def _base(q, base):
        if isinstance(base, tuple):
            return ca.DM(base) if not isinstance(q, np.ndarray) else np.array(base)
        if isinstance(q, np.ndarray):
            return q[base : base + 2]
        return ca.vertcat(q[base], q[base + 1])
