"""The one-step integrators' Newton solve with the positions eliminated
(``ancf_core/engine/onestep_reduced.py``): the same x as the full banded LU of J, on the Newton
matrices of the index-1 form (cable, damped shear), at the cj the integrators use; the GGL form
keeps the full matrix."""

import numpy as np
import pytest

from ancf_core.engine.backends import Settings
from ancf_core.engine.onestep_method import _BandLu
from ancf_core.engine.onestep_reduced import ReducedLu, newton_lu, reducible
from ancf_core.engine.options import SolverOptions
from ancf_core.model.build import build_model
from ancf_core.scene import load_scene
from casadi_models.implicit import implicit_dae

CASES = {  # R banded (J too), R dense (J too: the 6 elements' band is wide), damped
    "cable": ["beam.element=cable", "beam.elements=12", "outputs.ry_norm_at=[]"],
    "cable, dense": ["beam.element=cable", "beam.elements=6", "outputs.ry_norm_at=[]"],
    "damped shear": ["beam.elements=24", "material.damping=0.01"],
}
# cj = (2 + sqrt 2) / h of Bathe's steps from 3.4e-2 to 3.4e-5 s (the pendulums' range)
CJS = (1e2, 1e4, 1e5)
# J is condition ~1e7-1e11 on these meshes at a random state; both solves are backward stable,
# so they agree to about cond x eps relative to x: 1e-6 bounds what they measured (2e-9 at
# worst, 48 cable elements at cj = 3, far below the integrators' cj)
AGREE = 1e-6


def _newton(overrides, form="index1"):
    scene = load_scene(None, overrides=[*overrides, f"solver.method={form}"])
    model = build_model(scene)
    dae = implicit_dae(model.system, form)
    settings = Settings.of(SolverOptions.of(scene, integrator="bathe"), dae)
    rows, cols = dae.newton_matrix.sparsity_out(0).get_triplet()
    return dae, model, settings, np.asarray(rows), np.asarray(cols)


@pytest.mark.parametrize("case", CASES)
def test_the_reduced_solve_is_the_full_one(case):
    dae, model, settings, rows, cols = _newton(CASES[case])
    n = dae.residual.size1_in(1)
    assert reducible(n, rows, cols, settings.positions, settings.velocities)
    lu = newton_lu(n, rows, cols, settings)
    assert isinstance(lu, ReducedLu)
    # half the unknowns, and a narrower band (cable 12 elements: (7, 7) against (15, 13))
    assert len(lu._keep) == n - len(settings.positions)
    assert max(lu.band) < max(dae.band)
    rng = np.random.default_rng(1)
    y, yp = 0.1 * rng.normal(size=n), 0.1 * rng.normal(size=n)
    for cj in CJS:
        values = np.array(dae.newton_matrix(0.0, y, yp, model.default_u(), cj).nonzeros())
        full = _BandLu(n, rows, cols, settings.band)  # banded or dense, as the engine's
        assert full.factor(values) and lu.factor(values)
        b = rng.normal(size=n)
        x_full, x_red = full.solve(b), lu.solve(b)
        assert np.abs(x_red - x_full).max() <= AGREE * np.abs(x_full).max(), cj


def test_the_ggl_form_keeps_the_full_matrix():
    # its kinematic rows e' - v - C_e' mu hold the multipliers mu too
    dae, _, settings, rows, cols = _newton(CASES["cable"], form="ggl")
    n = dae.residual.size1_in(1)
    assert not reducible(n, rows, cols, settings.positions, settings.velocities)
    assert not isinstance(newton_lu(n, rows, cols, settings), ReducedLu)


def test_a_singular_matrix_is_refused():
    dae, _, settings, rows, cols = _newton(CASES["cable"])
    n = dae.residual.size1_in(1)
    lu = ReducedLu(n, rows, cols, settings.positions, settings.velocities)
    assert not lu.factor(np.zeros(len(rows)))  # a_i = 0: no elimination, as J is singular
    values = np.ones(len(rows))
    values[np.isin(rows, settings.positions) & (rows == cols)] = 1.0
    values[np.isin(rows, settings.velocities) | np.isin(rows, settings.algebraic)] = 0.0
    assert not lu.factor(values)  # every non-kinematic row zero: R is zero
