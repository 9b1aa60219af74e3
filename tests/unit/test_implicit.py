"""The implicit DAE forms the engine integrates (casadi_models/implicit.py): consistent values
solve the residual, the Newton matrix is the residual's derivative, the band holds its pattern.

    pin  o=====o=====o  tip      the pendulum of Omar & Shabana (2001), 2 elements
    crank o~~~~~~~~~~~[] slider  the flexible slider-crank (rheonomic joints at both ends)
"""

import numpy as np
import pytest

from ancf_core.model.build import build_model
from ancf_core.scene import load_scene
from casadi_models.implicit import MULTIPLIER, implicit_dae

pytestmark = pytest.mark.unit

SCENES = [(None, ["beam.elements=2", "outputs.ry_norm_at=[]"]),
          ("examples/scenes/slider_crank.toml",
           ["beam.elements=2", "outputs.midspan_deflection=false"])]
FORMS = ["index1", "ggl", "eliminate"]
# Exact consistency leaves round-off only: ~1e-14 relative to the forces the residual balances
# (up to 1e7 N in the slider-crank's stiff rows; measured 2.5e-7 N absolute there)
ROUNDOFF = 1e-12
# Central differences with step 1e-6 in coordinates of size O(1): truncation ~1e-12 relative,
# cancellation ~1e-10 relative to the entries (up to 1e7 in the stiff rows)
FD_REL = 1e-6


@pytest.fixture(scope="module", params=SCENES, ids=["pendulum", "slider_crank"])
def model(request):
    scene, overrides = request.param
    return build_model(load_scene(scene, overrides=overrides))


def _state(model, t):
    rng = np.random.default_rng(3)
    e, v = model.beam.e0.copy(), 0.1 * rng.standard_normal(model.system.n)
    return model.system.projection_function()(e, v, t, model.default_u())


@pytest.mark.parametrize("form", FORMS)
def test_consistent_values_solve_the_residual(model, form):
    dae, u, t = implicit_dae(model.system, form), model.default_u(), 0.03
    e, v = (np.array(x).ravel() for x in _state(model, t))
    y, yp = dae.consistent(e, v, t, u)
    args = (t, y, yp, u) if not dae.explicit else None
    if dae.explicit:  # x' = f(x): the consistent x' is f itself
        np.testing.assert_allclose(np.array(dae.residual(t, y, u)), np.array(yp), rtol=1e-12)
    else:
        forces = np.abs(np.array(dae.residual(t, y, 0 * np.array(yp), u))).max()
        assert np.abs(np.array(dae.residual(*args))).max() < ROUNDOFF * forces
    e2, v2 = dae.coordinates(y, t, u)
    np.testing.assert_allclose(np.array(e2).ravel(), e, atol=1e-12)
    np.testing.assert_allclose(np.array(v2).ravel(), v, atol=1e-12)


@pytest.mark.parametrize("form", FORMS)
def test_newton_matrix_is_the_residuals_derivative_within_the_band(model, form):
    dae, u, t = implicit_dae(model.system, form), model.default_u(), 0.03
    y, yp = (np.array(x).ravel() for x in dae.consistent(*_state(model, t), t, u))
    cj, h, N = 250.0, 1e-6, dae.size
    if dae.explicit:
        J = np.array(dae.newton_matrix(t, y, u))
        F = lambda dy: np.array(dae.residual(t, y + dy, u)).ravel()  # noqa: E731
    else:
        J = np.array(dae.newton_matrix(t, y, yp, u, cj))
        F = lambda dy: np.array(dae.residual(t, y + dy, yp + cj * dy, u)).ravel()  # noqa: E731
    fd = np.column_stack([(F(h * np.eye(N)[j]) - F(-h * np.eye(N)[j])) / (2 * h)
                          for j in range(N)])
    assert np.abs(J - fd).max() <= FD_REL * np.abs(J).max()
    rows, cols = np.nonzero(J)
    lower, upper = dae.band
    assert (rows - cols).max() <= lower and (cols - rows).max() <= upper


def test_only_the_multipliers_are_algebraic(model):
    dae = implicit_dae(model.system, "index1")
    assert set(dae.algebraic) == set(np.flatnonzero(dae.kinds == MULTIPLIER))
    assert len(dae.algebraic) == model.system.m


def test_each_form_is_built_once_per_system_and_kept_by_the_system():
    """The forms are cached in the system's own memo (not in a frozen dataclass's __dict__, not
    in the process): asked twice, one object; a second system of the same scene builds its own."""
    scene = load_scene(None, overrides=["beam.elements=1", "outputs.ry_norm_at=[]"])
    first, second = build_model(scene).system, build_model(scene).system
    dae = implicit_dae(first, "index1", 5.0)
    assert implicit_dae(first, "index1", 5.0) is dae
    assert implicit_dae(first, "index1", 0.0) is not dae  # the rate is part of the code
    assert implicit_dae(second, "index1", 5.0) is not dae
    fields = {"e", "v", "t", "u", "M", "Q", "C", "memo"}
    assert set(vars(first)) == fields, "a cache written beside the fields"


@pytest.mark.parametrize("element, per_node", [("cable", 4), ("shear", 6)])
@pytest.mark.parametrize("joint", ["pin", "clamp"])
def test_the_index1_order_gives_the_reduced_matrix_a_chain_s_least_band(element, per_node, joint):
    """R (the one-step Newton matrix, positions eliminated: ancf_core/engine/onestep_reduced.py)
    couples each node's per_node velocities with the next node's: a chain's least half-bandwidth
    is 2 per_node - 1 (7 cable, 11 shear), which the order reaches with the joint's multipliers
    in it; each position sits just before its velocity, so J's band is at most 2 R's + 1."""
    from ancf_core.engine.onestep_reduced import ReducedLu

    scene = load_scene(None, overrides=[f"beam.element={element}", "beam.elements=16",
                                        f"joints[0].kind={joint}", "outputs.ry_norm_at=[]"])
    dae = implicit_dae(build_model(scene).system, "index1")
    positions, velocities = dae.rows
    assert np.all(np.asarray(velocities) == np.asarray(positions) + 1)
    rows, cols = dae.newton_matrix.sparsity_out(0).get_triplet()
    band = ReducedLu(dae.size, rows, cols, positions, velocities).band
    assert band == (2 * per_node - 1, 2 * per_node - 1)
    assert max(dae.band) <= 2 * max(band) + 1


@pytest.mark.parametrize("form", FORMS)
def test_the_consistency_matrix_is_constant_in_the_index1_form_of_linear_joints(model, form):
    """Pin and the slider-crank's crank and slider are linear in e: C_e and M are constant, so
    dF/dz (z: y' of the differential unknowns, y of the multipliers) is the same at any state;
    the flag that lets the one-step drivers skip a confirming residual says so, and only
    there (the GGL form's matrix is singular, the eliminated form has no z)."""
    dae = implicit_dae(model.system, form)
    assert dae.z_exact == (form == "index1")
    if form != "index1":
        return
    rows, cols = dae.newton_matrix.sparsity_out(0).get_triplet()
    alg = np.isin(np.asarray(cols), dae.algebraic)
    u, rng = model.default_u(), np.random.default_rng(5)
    values = []
    for t in (0.0, 0.07):
        y, yp = rng.normal(size=dae.size), rng.normal(size=dae.size)
        j0 = np.array(dae.newton_matrix(t, y, yp, u, 0.0).nonzeros())
        j1 = np.array(dae.newton_matrix(t, y, yp, u, 1.0).nonzeros())
        values.append(np.where(alg, j0, j1 - j0))
    np.testing.assert_allclose(values[0], values[1], rtol=1e-12, atol=1e-9)
