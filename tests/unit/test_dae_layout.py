"""The DAE forms' state layouts: ``Dae.split`` (NumPy slicing where it can) agrees with the
``coordinates`` Function, and ``state`` inverts both."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from ancf_core.model.build import build_model
from ancf_core.scene import default_scene
from casadi_models.dae import FORMS, build_dae


@pytest.fixture(scope="module")
def model():
    s = default_scene()
    return build_model(replace(s, beam=replace(s.beam, elements=10)))  # ry_norm at nodes 5, 9


@pytest.mark.parametrize("form", FORMS)
def test_split_is_the_coordinates_function_and_inverts_state(model, form):
    dae = build_dae(model.system, form, 0.0)
    rng = np.random.default_rng(7)
    n, N = model.system.n, 5
    free = np.ones(n, bool)
    free[model.beam.mesh.node_dofs(0)[:2]] = False  # the pin holds the root's position
    E = model.beam.e0[:, None] + 0.1 * rng.standard_normal((n, N)) * free[:, None]
    V = rng.standard_normal((n, N)) * free[:, None]
    X = np.column_stack([np.array(dae.state(E[:, k], V[:, k])).ravel() for k in range(N)])
    t, u = np.linspace(0.0, 1.0, N), model.default_u()
    e, v = dae.split(X, t, u)
    # the pin's constraint is linear: the eliminated form reconstructs e and v to round-off
    np.testing.assert_allclose(e, E.T, rtol=0, atol=1e-12)
    np.testing.assert_allclose(v, V.T, rtol=0, atol=1e-12)
    for k in range(N):
        ek, vk = dae.coordinates(X[:, k], t[k], u)
        assert np.array_equal(np.array(ek).ravel(), e[k]) and np.array_equal(np.array(vk).ravel(), v[k])
    assert (dae.rows is None) == (form == "eliminate")
