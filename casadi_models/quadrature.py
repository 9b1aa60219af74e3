"""Gauss-Legendre quadrature rules on an interval."""

from __future__ import annotations

import numpy as np


def gauss_legendre(n: int, a: float, b: float) -> tuple[np.ndarray, np.ndarray]:
    """Points and weights of the ``n``-point Gauss-Legendre rule on ``[a, b]``.

    The rule integrates polynomials of degree ``2 n - 1`` exactly.

    Parameters
    ----------
    n : int
        Number of points (>= 1).
    a, b : float
        Interval ends (any unit; the weights carry the interval's unit).

    Returns
    -------
    points, weights : numpy.ndarray
        Arrays of length ``n``.
    """
    if n < 1:
        raise ValueError(f"quadrature order n={n!r} must be >= 1")
    xi, w = np.polynomial.legendre.leggauss(n)
    half = 0.5 * (b - a)
    return a + half * (xi + 1.0), half * w

