"""Wald statistics of a least-squares fit and the checks that its answer is plausible.

The parameters of one fit can differ in scale by ten decades (E in Pa next to a damping time
in s), and so do the columns of the Jacobian J of the scaled residuals. Formed in SI units,
J'J then has a condition number of the square of that ratio, beyond double precision, and its
inverse is noise. :func:`wald_statistics` therefore scales each column of J to unit norm
(Jacobi scaling, the best diagonal scaling to within a factor sqrt(k), van der Sluis 1969),
takes the SVD of that well-conditioned matrix, and unscales the covariance: the same
s^2 (J'J)^-1 in exact arithmetic, computed where rounding leaves it accurate. A direction the
data do not determine is named, not pseudo-inverted away.

Imports numpy and scipy only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

RANK_RTOL = 1e-5
"""Singular values of the column-scaled Jacobian below this times the largest count as zero.
The sensitivities that make J agree with differences to 2.5e-6 of a tip column at the scene's
rtol (docs/sweeps.md); a singular value within that error of zero belongs to a direction the
Jacobian's own error can create, so the data do not determine it."""

NULL_COMPONENT = 1e-6
"""A parameter whose component in an undetermined direction (unit vector in the scaled
variables) is above this has no finite standard error; below it, the component is the SVD's
rounding (about the machine epsilon over the singular-value gap)."""

RMS_FACTOR = 10.0
"""A column's residual RMS above this times its sigma is implausible. With sigma the noise's
standard deviation the RMS of the scaled residuals is about 1; by chance alone (chi-squared)
it exceeds 10 with probability below 1e-20 even with one degree of freedom. A factor of 2 or 3
is common (unmodelled effects, a guessed sigma) and not worth a warning; 10 means the data's
units, the sigma or the model do not match the measurement."""

MOVE_FACTOR = 1e6
"""An estimate below 1/MOVE_FACTOR or above MOVE_FACTOR times its (non-zero) start is
implausible: no start guess of a physical parameter is six decades off; a fit that goes there
is chasing data the model cannot match (e.g. millimetres read as metres drive E towards 0)."""


@dataclass(frozen=True)
class WaldStatistics:
    """Standard errors, interval half-widths and correlations of least-squares estimates.

    Attributes
    ----------
    standard_errors, half_widths : numpy.ndarray
        (k,) in the parameters' units; ``inf`` for a parameter in an undetermined direction.
    correlation : numpy.ndarray
        (k, k); NaN in the rows and columns of parameters without a finite standard error.
    s2 : float
        |r|^2 / (m - k), the residual variance of the scaled residuals.
    rank : int
        Numerical rank of the column-scaled Jacobian (:data:`RANK_RTOL`).
    unidentifiable : tuple of str
        One message per undetermined direction, naming the parameter combination.
    """

    standard_errors: np.ndarray
    half_widths: np.ndarray
    correlation: np.ndarray
    s2: float
    rank: int
    unidentifiable: tuple[str, ...]


def wald_statistics(r, J, confidence: float, names=None, values=None) -> WaldStatistics:
    """Wald statistics Cov = s^2 (J'J)^-1, s^2 = |r|^2 / (m - k), intervals estimate +-
    t_(1 - alpha/2, m - k) se, from the residual ``r`` (m,) and its Jacobian ``J`` (m x k) in
    the parameters at the optimum.

    ``names`` (k parameter names) and ``values`` (k estimates, their units) word the message of
    an undetermined direction: as relative changes of the parameters whose value is not 0.
    """
    import scipy.stats

    r, J = np.asarray(r, float), np.asarray(J, float)
    m, k = J.shape
    dof = m - k
    if dof < 1:
        raise ValueError(f"J is {m} x {k}: need more residuals than parameters")
    names = list(names) if names is not None else [f"p{j}" for j in range(k)]
    norms = np.linalg.norm(J, axis=0)
    d = np.where(norms > 0, 1.0 / np.where(norms > 0, norms, 1.0), 1.0)
    _, S, Vt = np.linalg.svd(J * d[None, :], full_matrices=False)
    kept = S > RANK_RTOL * S[0] if S[0] > 0 else np.zeros(k, bool)
    s2 = float(r @ r) / dof
    # covariance of the scaled variables q = p / d, restricted to the determined directions
    V = Vt[kept].T
    cov = s2 * (d[:, None] * ((V / S[kept] ** 2) @ V.T) * d[None, :])
    null = Vt[~kept]
    undetermined = np.any(np.abs(null) > NULL_COMPONENT, axis=0) if len(null) else np.zeros(k, bool)
    se = np.where(undetermined, np.inf, np.sqrt(np.clip(np.diag(cov), 0.0, None)))
    half = scipy.stats.t.ppf(0.5 + confidence / 2, dof) * se
    finite = np.isfinite(se) & (se > 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(se, se)
    corr[~(finite[:, None] & finite[None, :])] = np.nan
    messages = tuple(_null_message(v * d, names, values, S_j / S[0] if S[0] > 0 else 0.0)
                     for v, S_j in zip(null, S[~kept]))
    return WaldStatistics(se, half, corr, s2, int(kept.sum()), messages)


def _null_message(step, names, values, ratio) -> str:
    """Words for the parameter step ``step`` (SI) that leaves the residuals unchanged."""
    rel = [values is not None and values[j] != 0 for j in range(len(step))]
    parts = [(step[j] / abs(values[j]) if rel[j] else step[j], names[j], rel[j])
             for j in range(len(step))]
    big = max(abs(c) for c, _, _ in parts) or 1.0
    terms = [f"{c / big:+.3g} {'d' + n + '/' + n if r else 'd' + n}" for c, n, r in parts
             if abs(c / big) > NULL_COMPONENT]
    return (f"the data do not determine the parameters separately: the change "
            f"{' '.join(terms)} leaves the residuals unchanged (singular value {ratio:.1e} of "
            f"the largest of the column-scaled Jacobian, below {RANK_RTOL:g}); its parameters "
            f"get no finite standard error")


def implausibilities(columns, rms, sigma, keys, start, estimates) -> list[str]:
    """Messages for a fit whose answer is implausible although the optimiser converged: a
    column's residual RMS (its units) above :data:`RMS_FACTOR` times its ``sigma``, or an
    estimate beyond :data:`MOVE_FACTOR` times its non-zero start. Dicts by column and key."""
    out = []
    for c in columns:
        if rms[c] > RMS_FACTOR * sigma[c]:
            out.append(f"column {c}: residual rms {rms[c]:.3g} is {rms[c] / sigma[c]:.3g} times "
                       f"its sigma {sigma[c]:g} (more than {RMS_FACTOR:g} is not noise): check "
                       f"the data's units (SI), the sigma and the scene")
    for k in keys:
        p0, p = start[k], estimates[k]
        if p0 != 0 and not 1 / MOVE_FACTOR <= abs(p / p0) <= MOVE_FACTOR:
            out.append(f"{k} moved from its start {p0:.6g} to {p:.6g}, {abs(p / p0):.2g} times "
                       f"(beyond {1 / MOVE_FACTOR:g} to {MOVE_FACTOR:g}): the fit ran off after "
                       f"data the model cannot match; check the data's units (SI)")
    return out
