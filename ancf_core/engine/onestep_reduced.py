"""The one-step integrators' Newton solve with the positions eliminated.

In the index-1 form (:mod:`casadi_models.implicit`) the row of each position e_i is its
kinematic equation e_i' - v_i = 0, so the Newton matrix J(cj) = dF/dy + cj dF/dy' has exactly
two nonzeros there, a_i = cj at e_i and b_i = -1 at v_i. A solve J x = r then needs only the
other unknowns (velocities and multipliers, U): with x_e,i = (r_e,i - b_i x_v,i) / a_i,

    R x_U = r_U - sum_i J[U, e_i] r_e,i / a_i,    R = J[U, U] - sum_i J[U, e_i] b_i / a_i e_{v_i}^T,

R being J[U, U] with each position column folded into its velocity's column: the effective
mass-damping-stiffness matrix cj M - dQ/dv - dQ/de / cj of structural dynamics, plus the
constraint rows. R has half the unknowns and, in the order of y (which the index-1 form takes
from R's own reverse Cuthill-McKee, ``casadi_models.implicit._reduced_banded_order``), a chain's
least band, half J's: 7 against (15, 13) on cable meshes, 11 against (23, 21) on shear meshes;
so its LU solve costs about a quarter of J's: on 48 cable elements SUNDIALS' band
solve of J was 34 % of a 1e-5 m run's CPU (perf). On meshes whose band is too wide for a band
LU both are dense: R's LU then costs an eighth of J's, its solves a quarter (6 cable elements:
30 unknowns against 58). R is singular exactly when J is (a_i = cj > 0).
The GGL form's kinematic rows also hold C_e' mu: it keeps the full matrix (:func:`newton_lu`).
``onestep_driver.c`` does the same (``red_alloc``, ``os_setup``, ``os_solve``), a banded R
factored by SUNDIALS' band LU and solved by its own ``band_solve`` (SUNDIALS' back-substitution
with the pivots' reciprocals: 7 % of a 96-element run's CPU; LAPACK's ``dgbtrs`` here).
"""

from __future__ import annotations

import numpy as np

from ancf_core.engine.backends import DENSE_SHARE
from ancf_core.engine.onestep_method import _BandLu


def reducible(n: int, rows, cols, positions, velocities) -> bool:
    """Whether the pattern (``rows``, ``cols``: the Newton matrix's triplets) has, in each
    position's row, nonzeros at that position and its velocity only (the index-1 form)."""
    pos, vel = np.asarray(positions, int), np.asarray(velocities, int)
    if not len(pos) or len(np.unique(pos)) != len(pos) or np.any(pos == vel):
        return False
    slot = np.full(n, -1)
    slot[pos] = np.arange(len(pos))
    rows, cols = np.asarray(rows), np.asarray(cols)
    in_kin = slot[rows] >= 0
    if np.count_nonzero(in_kin) != 2 * len(pos):
        return False
    i = slot[rows[in_kin]]
    c = cols[in_kin]
    return bool(np.all((c == pos[i]) | (c == vel[i])))


class ReducedLu:
    """The LU of R (module docstring) from J's nonzeros at (``rows``, ``cols``), with
    ``factor(values)`` and ``solve(rhs)`` as :class:`ancf_core.engine.onestep_method._BandLu`'s
    (``solve`` returns the whole x); ``band``: R's lower and upper half-bandwidths (R is
    factored dense, as J is, when they exceed ``DENSE_SHARE`` of its unknowns)."""

    def __init__(self, n: int, rows, cols, positions, velocities):
        rows, cols = np.asarray(rows), np.asarray(cols)
        self._pos, vel = np.asarray(positions, int), np.asarray(velocities, int)
        slot = np.full(n, -1)
        slot[self._pos] = np.arange(len(self._pos))
        self._keep = np.flatnonzero(slot < 0)  # U, in the banded order of y
        red = np.full(n, -1)
        red[self._keep] = np.arange(len(self._keep))
        self._vel_r = red[vel]
        kin = slot[rows] >= 0
        k = np.arange(len(rows))
        self._ka = np.empty(len(self._pos), int)
        self._kb = np.empty(len(self._pos), int)
        self._ka[slot[rows[kin & (cols == rows)]]] = k[kin & (cols == rows)]
        off = kin & (cols != rows)
        self._kb[slot[rows[off]]] = k[off]
        direct = ~kin & (slot[cols] < 0)
        fold = ~kin & (slot[cols] >= 0)  # J[U, e_i]: into v_i's column
        self._dk, self._ek, self._ei = k[direct], k[fold], slot[cols[fold]]
        self._er = red[rows[fold]]
        r_rows = np.concatenate([red[rows[direct]], self._er])
        r_cols = np.concatenate([red[cols[direct]], self._vel_r[self._ei]])
        nr = len(self._keep)
        # a velocity column gets J[U, v_i] and the folded J[U, e_i]: one nonzero of R for both
        unique, self._slot = np.unique(r_rows * nr + r_cols, return_inverse=True)
        u_rows, u_cols = unique // nr, unique % nr
        band = (max(0, int(np.max(u_rows - u_cols))), max(0, int(np.max(u_cols - u_rows))))
        self._nnz = len(unique)
        # a band wider than the engine's share is factored dense, as J is (backends.Settings)
        self._lu = _BandLu(nr, u_rows, u_cols,
                           band if band[0] + band[1] + 1 <= DENSE_SHARE * nr else None)
        self.band = band
        self._a = self._b = self._coef = None

    def factor(self, values: np.ndarray) -> bool:
        """Factor R of the Newton matrix with these nonzeros; False when it is singular."""
        values = np.asarray(values, float).ravel()
        self._a, self._b = values[self._ka], values[self._kb]
        with np.errstate(divide="ignore", invalid="ignore"):  # a_i = 0: refused below
            self._coef = values[self._ek] / self._a[self._ei]
        r_values = np.zeros(self._nnz)
        np.add.at(r_values, self._slot,
                  np.concatenate([values[self._dk], -self._coef * self._b[self._ei]]))
        if not np.all(np.isfinite(r_values)):
            return False
        return self._lu.factor(r_values)

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """x with J x = ``rhs``, from the factored R."""
        r_e = rhs[self._pos]
        r_u = rhs[self._keep].astype(float)
        np.subtract.at(r_u, self._er, self._coef * r_e[self._ei])
        x_u = self._lu.solve(r_u)
        x = np.empty(len(rhs))
        x[self._keep] = x_u
        x[self._pos] = (r_e - self._b * x_u[self._vel_r]) / self._a
        return x


def newton_lu(n: int, rows, cols, settings):
    """The Newton matrix's LU for a one-step integrator of ``settings`` (a
    :class:`ancf_core.engine.backends.Settings`: ``band``, ``positions``, ``velocities``):
    :class:`ReducedLu` when the matrix is :func:`reducible`, else :class:`_BandLu`."""
    pos, vel = settings.positions, settings.velocities
    if reducible(n, rows, cols, pos, vel):
        return ReducedLu(n, rows, cols, pos, vel)
    return _BandLu(n, rows, cols, settings.band)
