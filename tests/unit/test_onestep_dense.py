"""Bathe's interpolant inside its last step (ancf_core/engine/onestep_dense.py) against the
polynomials it must reproduce exactly: the cubic Hermite of the differential unknowns, the
quadratic through the three stage values of the algebraic ones."""

import numpy as np
import pytest

from ancf_core.engine.onestep import BATHE_GAMMA
from ancf_core.engine.onestep_dense import dense

TS, T1 = 0.3, 0.3 + 2.5e-3  # s: a step of 2.5 ms, Bathe's size at 1e-3 m on the pendulum


def _cubic(t):
    """Two differential unknowns and one algebraic one: a cubic and its derivative, and a
    quadratic (units arbitrary)."""
    x = t - TS
    y = np.array([1.0 - 2.0 * x + 30.0 * x**2 - 4e3 * x**3, 0.5 + 7.0 * x**3, 3.0 - x + 80.0 * x**2])
    yp = np.array([-2.0 + 60.0 * x - 1.2e4 * x**2, 21.0 * x**2, 0.0])
    return y, yp


ALG = np.array([False, False, True])


@pytest.mark.parametrize("s", [0.0, 0.1, BATHE_GAMMA, 0.75, 1.0])
def test_the_interpolant_reproduces_a_cubic_and_the_multipliers_quadratic(s):
    ys, yps = _cubic(TS)
    y1, yp1 = _cubic(T1)
    yg = _cubic(TS + BATHE_GAMMA * (T1 - TS))[0]
    t = TS + s * (T1 - TS)
    y, yp = dense(t, TS, ys, yps, T1, y1, yp1, yg, BATHE_GAMMA, ALG)
    want, want_p = _cubic(t)
    # exact polynomials: only the rounding of a few products of O(1) numbers remains
    np.testing.assert_allclose(y, want, rtol=0, atol=1e-13)
    np.testing.assert_allclose(yp, want_p, rtol=0, atol=1e-10)  # / H = 400 amplifies rounding
    assert yp[2] == 0.0  # the multipliers have no y' (as after any stage)


def test_the_interpolant_of_a_smooth_motion_is_fourth_order():
    """sin over steps H and H/2: the error at mid-step falls 16x (the cubic Hermite's H^4)."""
    def err(H):
        ts, t1, t = 0.05, 0.05 + H, 0.05 + 0.5 * H  # 30 t near pi/2: y'''' far from 0
        y = lambda tt: np.array([np.sin(30.0 * tt)])  # noqa: E731
        yp = lambda tt: np.array([30.0 * np.cos(30.0 * tt)])  # noqa: E731
        out, _ = dense(t, ts, y(ts), yp(ts), t1, y(t1), yp(t1), y(ts + BATHE_GAMMA * H),
                       BATHE_GAMMA, np.array([False]))
        return abs(out[0] - y(t)[0])
    ratio = err(1e-2) / err(5e-3)
    assert 15.0 < ratio < 17.0  # 16 up to the next term of the series (H^5, a few %)
