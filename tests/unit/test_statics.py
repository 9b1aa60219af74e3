"""Linear statics of a cantilever under a tip load: convergence and (absence of) slenderness locking.

K = d2U/de2 at rest, clamp as in test_frequencies (r = 0, r1_y = 0 for shear, r2_x = 0 for cable).
Reference: Timoshenko tip deflection P L^3 / (3 E I) + P L / (k G A), G = mu(nu = 0), k = 1 for
the St. Venant-Kirchhoff law and k = 1/2 for the paper's eq. 13 (half the shear energy); the
cable has no shear term.
"""

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from casadi_models import CABLE, SHEAR, Material, Mesh, Section, build_beam

E_MOD, RHO = 2.1e11, 7850.0  # Pa, kg/m^3
L_BEAM = 1.0  # m
P = 1.0  # N, tip load along +y
MESHES = (4, 8, 16)
SLENDERNESS = (20, 500)  # L / h

HERMITE_EXACT = 1e-8  # the cable's cubic Hermite contains the exact cubic deflection: rounding
SHEAR_ORDER = 1.9  # error O(h^2); measured 2.000 (errors -1.56e-2, -3.90e-3, -9.75e-4 at L/h = 20, svk)
SAME_ERROR = 1e-2  # relative spread of the error between L/h = 20 and 500; measured 1.2e-3 (svk), 2.5e-3 (paper)


def tip_deflection(element, n_elements, h, law="svk"):
    """Linear tip deflection (m) of the clamped beam under the tip load P."""
    model = build_beam(Mesh(element, n_elements, L_BEAM), Section(b=h, h=h), Material(E=E_MOD, nu=0.0, rho=RHO, law=law))
    e = ca.MX.sym("e", model.n)
    K = -np.array(ca.Function("K", [e], [ca.jacobian(model.elastic_force(e), e)])(model.e0))
    root, tip = model.mesh.node_dofs("root"), model.mesh.node_dofs("tip")
    free = np.setdiff1d(np.arange(model.n), [root[0], root[1], root[4] if element is SHEAR else root[3]])
    F = np.zeros(model.n)
    F[tip[1]] = P
    u = np.zeros(model.n)
    u[free] = np.linalg.solve(K[np.ix_(free, free)], F[free])
    return u[tip[1]]


def timoshenko_deflection(h, k):
    """P L^3 / (3 E I) + P L / (k G A) (m); k = inf gives Euler-Bernoulli."""
    G = E_MOD / 2  # mu at nu = 0
    A, I = h * h, h**4 / 12
    return P * L_BEAM**3 / (3 * E_MOD * I) + P * L_BEAM / (k * G * A)


@pytest.mark.parametrize("slenderness", SLENDERNESS)
def test_cable_tip_deflection_is_exact(slenderness):
    """The cable reproduces the Euler-Bernoulli cubic exactly on any mesh."""
    h = L_BEAM / slenderness
    for n in MESHES:
        assert tip_deflection(CABLE, n, h) == pytest.approx(timoshenko_deflection(h, np.inf), rel=HERMITE_EXACT)


@pytest.mark.parametrize("law, k", [("svk", 1.0), ("paper", 0.5)])
def test_shear_tip_deflection_converges_without_slenderness_locking(law, k):
    """Shear element: the error falls at O(h^2) and, at a given mesh, is the same for L/h = 20 and
    L/h = 500, i.e. it does not grow with slenderness (no shear locking at nu = 0)."""
    errors = np.array([[tip_deflection(SHEAR, n, L_BEAM / s, law) / timoshenko_deflection(L_BEAM / s, k) - 1
                        for n in MESHES] for s in SLENDERNESS])
    assert np.all(errors < 0)  # too stiff, as a displacement element should be
    assert np.all(np.log2(errors[:, :-1] / errors[:, 1:]) > SHEAR_ORDER)
    np.testing.assert_allclose(errors[1], errors[0], rtol=SAME_ERROR)


@pytest.mark.expected_warning("a coarse shear mesh, slender elements: the locking warning is right and beside the point")
def test_an_interrupt_keeps_the_converged_load_steps(monkeypatch):
    """Ctrl-C (or SIGTERM in the CLI) during the third increment: the two converged load steps
    come back in the StaticError, marked interrupted."""
    from ancf_core.run import statics
    from ancf_core.scene import load_scene

    calls, newton = [0], statics._newton

    def interrupted_third(*args, **kwargs):
        calls[0] += 1
        if calls[0] == 3:
            raise KeyboardInterrupt
        return newton(*args, **kwargs)

    monkeypatch.setattr(statics, "_newton", interrupted_third)
    scene = load_scene("examples/scenes/cantilever_tip_force.toml",
                       overrides=["beam.elements=2", "solver.compiled=false"])
    with pytest.raises(statics.StaticError) as err:
        statics.solve_static(scene, steps=4)
    assert err.value.interrupted and len(err.value.result.load_factors) == 2
    assert err.value.load_factor == pytest.approx(0.5)


def test_largest_strain_of_a_uniform_stretch_and_of_a_bent_arc():
    """A straight beam stretched by 5 %: 0.05 everywhere (r = 1.05 X, r_x = 1.05 e_x). A cable
    bent into an arc of curvature 1 / R with its exact nodal gradients: the outer fibre's
    kappa h / 2 (up to the cubic interpolation of the arc, 1e-4 relative at 16 elements)."""
    from ancf_core.model.build import build_beam_of
    from ancf_core.scene import load_scene

    beam = build_beam_of(load_scene(None, overrides=["beam.elements=4"]))
    e = np.array(beam.e0, float).reshape(-1, 6)
    e[:, :4] *= 1.05
    assert beam.largest_strain(e.ravel())[0] == pytest.approx(0.05, abs=1e-12)

    cable = build_beam_of(load_scene(None, overrides=["beam.elements=16", "beam.element=cable",
                                                      "outputs.ry_norm_at=[]"]))
    R, L, h = 2.0, cable.mesh.length, cable.section.h
    phi = np.linspace(0.0, L / R, 17)
    nodes = np.column_stack([R * np.sin(phi), R * (1 - np.cos(phi)), np.cos(phi), np.sin(phi)])
    assert cable.largest_strain(nodes.ravel())[0] == pytest.approx(h / (2 * R), rel=1e-3)


@pytest.mark.expected_warning("the strain-range warning is what is tested (the cantilever's shear mesh locks too)")
def test_a_static_result_beyond_the_laws_strain_range_says_so(caplog):
    """The steel cantilever under 1e9 N (5.7e6 times its elastica load) 'converges' with its
    tip 4.6 m below a 1 m beam: a warning, in the log and on the result. Its own 175 N give
    none (largest strain 0.44 %)."""
    from ancf_core.scene import load_scene
    from ancf_core.run.statics import solve_static

    scene = Path(__file__).resolve().parents[2] / "examples" / "scenes" / "cantilever_tip_force.toml"
    assert solve_static(load_scene(scene)).warnings == ()
    result = solve_static(load_scene(scene, overrides=["loads[0].value=[0, -1e9]"]))
    assert len(result.warnings) == 1 and "beyond the 10 %" in result.warnings[0]
    assert "beyond the 10 %" in caplog.text
