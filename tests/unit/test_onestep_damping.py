"""Adaptive Bathe's weights of the damped modes (ancf_core/engine/onestep_damping.py) against
their derivation: on a mode of frequency omega with Kelvin-Voigt damping D = eta K, x = eta
omega, W = (4 + (eta / T) x^2) / (4 + x^2); the undamped and rigid modes keep their error."""

import numpy as np
import pytest
import scipy.linalg

from ancf_core.engine.onestep_damping import SHAPE, DampedModes


def _block(n, vel, values):
    """Rows, columns of a dense n x n Newton matrix and its nonzeros (column-major)."""
    cols, rows = np.meshgrid(np.arange(n), np.arange(n))
    return rows.T.ravel(), cols.T.ravel(), values.T.ravel()


def _weights(M, K, eta, horizon):
    """Modal W: (SHAPE + (eta / T) x^2) / (SHAPE + x^2), x = eta omega, omega^2 of (K, M)."""
    omega2, modes = scipy.linalg.eigh(K, M)
    x2 = eta**2 * np.clip(omega2, 0.0, None)
    T = max(1.0, horizon)
    return modes, (SHAPE + eta / T * x2) / (SHAPE + x2)


@pytest.mark.parametrize("horizon", [0.3, 1.0, 3.0])  # below 1 s: T = 1 s, as the accuracy's
def test_each_mode_s_error_is_weighted_as_derived(horizon):
    rng = np.random.default_rng(1)
    n, eta, cj = 5, 0.01, 3.0e3
    A = rng.normal(size=(n, n))
    M = A @ A.T + n * np.eye(n)  # symmetric positive definite, coupled
    B = rng.normal(size=(n, n - 1))
    K = B @ np.diag([1e1, 1e3, 1e5, 3e6]) @ B.T  # one rigid mode (rank n - 1)
    D = eta * K
    vel = np.arange(n)
    rows, cols, values = _block(n, vel, D + cj * M)
    w = DampedModes(rows, cols, vel, slot=0, horizon=horizon)
    assert w.needs_mass
    w.update(values, cj, _block(n, vel, D)[2])
    assert not w.needs_mass
    modes, expected = _weights(M, K, eta, horizon)
    for k in range(n):
        # a mode's shape is W's eigenvector: W e = w e, rigid (w = 1) to aperiodic (~eta / T)
        np.testing.assert_allclose(w.weigh(modes[:, k], np.array([eta])),
                                   expected[k] * modes[:, k], rtol=1e-9, atol=1e-12)
    # the case spans the range: a rigid mode (1) and an aperiodic one (x^2 ~ 24)
    assert expected.max() == pytest.approx(1.0) and expected.min() < 0.2


def test_an_undamped_beam_keeps_its_estimate():
    n, cj = 3, 1e3
    M, D = np.diag([1.0, 2.0, 3.0]), np.zeros((n, n))
    rows, cols, values = _block(n, np.arange(n), D + cj * M)
    w = DampedModes(rows, cols, np.arange(n), slot=1, horizon=1.0)
    w.update(values, cj, _block(n, np.arange(n), D)[2])
    e = np.array([1.0, -2.0, 0.5])
    np.testing.assert_array_equal(w.weigh(e, np.array([7.0, 0.0])), e)  # eta = p[1] = 0
    # D = 0 with eta > 0: W = (4M)^-1 4M
    np.testing.assert_allclose(w.weigh(e, np.array([7.0, 0.01])), e, rtol=1e-14)


def test_only_the_velocity_block_is_read():
    # the Newton matrix of y = (v, e): the block of the velocities' rows and columns is
    # D + cj M; the others (identity, stiffness) must not enter
    n, cj, eta = 2, 50.0, 0.02
    M, K = np.diag([2.0, 1.0]), np.diag([0.0, 4e4])
    J = np.block([[eta * K + cj * M, K], [-np.eye(n), cj * np.eye(n)]])
    J0 = np.block([[eta * K, K], [-np.eye(n), np.zeros((n, n))]])
    vel = np.array([0, 1])
    rows, cols, values = _block(2 * n, vel, J)
    w = DampedModes(rows, cols, vel, slot=0, horizon=1.0)
    w.update(values, cj, _block(2 * n, vel, J0)[2])
    x2 = eta**2 * 4e4  # the second mode: omega^2 = 4e4, x = 4
    got = w.weigh(np.array([1.0, 1.0]), np.array([eta]))
    np.testing.assert_allclose(got, [1.0, (SHAPE + eta * x2) / (SHAPE + x2)], rtol=1e-12)


def test_a_singular_weight_matrix_is_reported_not_used():
    # 4 M + eta D singular (M = 0 here, impossible for a beam): None, which the integrator
    # turns into LSETUP_FAIL as the C driver does
    n, cj = 2, 10.0
    rows, cols, values = _block(n, np.arange(n), np.zeros((n, n)))
    w = DampedModes(rows, cols, np.arange(n), slot=0, horizon=1.0)
    w.update(values, cj, values)
    assert w.weigh(np.ones(n), np.array([0.01])) is None
