"""Large-deflection statics (ancf_core.run.statics) against beam theory: circles, elastica, Timoshenko.

    clamp |==============================o tip   <- M: rolls up into an arc of angle M L/(E I)
    (0, 0)     steel, L = 1 m, h x h     |
                                         v P: elastica, P L^2/(E I) = 1, 3, 10

References in statics_references.py (closed forms, scipy solve_bvp, elliptic integrals); the
tables over 1-64 elements, both elements and all laws are in docs/verification.md
(statics_tables.py). Tolerances are measured errors of the stated mesh times a margin; where an
element cannot meet beam theory (Poisson locking) the test is xfail(strict=True).
"""

from functools import lru_cache

import numpy as np
import pytest

from ancf_core.cli import main as cli_main
from ancf_core.scene import dump_scene, load_scene
from ancf_core.run.statics import StaticError, solve_static
from casadi_models import lame_parameters

from .statics_references import (E_STEEL, LENGTH, MATTIASSON_1981, cantilever, circle_tip,
                                 elastica, elastica_elliptic, extensible_circle_tip,
                                 node_positions, section_rotations, timoshenko_tip)

pytestmark = pytest.mark.integration

QUARTER, HALF, FULL = np.pi / 2, np.pi, 2 * np.pi
H_OVER_L = 0.01  # the scenes' 10 mm square steel section on 1 m

# references
REFERENCE_AGREEMENT = 1e-9  # solve_bvp against the first integral: measured 3e-14
TABLE_DIGITS = 6e-6  # Mattiasson's five digits: half a unit of the last one, plus rounding
# cable, tip moment (32 elements)
CABLE_EXTENSIBLE = 2e-5  # |tip - extensible closed form| / L: O(h^4), measured 2.1e-8, 5.1e-7,
# 6.1e-6 for the quarter, half and full circle (docs/verification.md)
EXTENSIBLE_ROTATION = 1e-4  # tip rotation against phi lambda^2 (rad): measured 3.8e-8, 1.2e-6,
# 3.8e-5 (quarter, half, full circle)
EXTENSION_MARGIN = 1.5  # the cable lengthens by eps = phi^2 (h/L)^2/12 under pure bending: its tip
# lies about 2 eps L off the inextensible circle (measured 1.5, 2.1, 2.0 x eps for the quarter,
# half, full circle; |tip| = 6.5e-4 L after the full circle) and turns 2 phi eps = 4.1e-3 rad too
# far (full circle); the tests allow EXTENSION_MARGIN times that
# shear element, tip moment
SHEAR_QUARTER_32 = 1e-3  # |tip - circle| / L at 32 elements: measured 6.3e-4 (svk), 7.0e-4
# (svk_split, nu = 0.3); the error falls 15-20 x per doubling between 16 and 64 elements
SHEAR_FULL_64 = 1e-3  # full circle, 64 elements, svk_split nu = 0.3: |tip| = 6.1e-4 L measured,
# nodes within 5.7e-4 R of the radius, midpoint 3.2e-4 L from the top of the circle
SHEAR_FULL_ROTATION = 1e-2  # rad: tip rotation 2 pi - 3.8e-3 measured at 64 elements
# elastica
CABLE_ELASTICA = 2e-4  # |tip - elastica| / L at 16 elements: measured 5.6e-6, 2.9e-5, 6.8e-5
# (alpha = 1, 3, 10); the extensible cable's own plateau is 6e-6, 4e-5, 1.2e-4 (32-64 elements)
SHEAR_ELASTICA_32 = 3e-4  # alpha = 1, 32 elements: measured 1.05e-4 (svk and svk_split), 8.5e-5
# (paper)
RESIDUAL_FORCE = 1e-8  # reactions against the loads, relative: Newton stops at 1e-10 of the load
# scale; measured 1.4e-11 (cable), 1.6e-14 (shear) on the clamp moment
# small deflections (tip force P L^2/(E I) = 1e-4, h/L = 1/10)
LINEAR_LOAD, LINEAR_H = 1e-4, 0.1
RICHARDSON = 1e-7  # (4 w_16 - w_8)/3 against Timoshenko: the O(h^2) error is removed (rate 2.000
# measured); what remains is the geometric nonlinearity, -1.1e-9 measured (-5.8e-10 for the locked
# beam). A wrong shear coefficient (5/6 instead of 1) would change w by 1e-3
CABLE_EXACT = 1e-8  # cubic Hermite contains the cubic deflection; measured 1.1e-9 (nonlinearity)
LOCKING_FACTOR_TOL = 1e-3  # tip rotation of the locked shear element against phi / factor,
# 32 elements, quarter circle: measured -3.7e-4 (svk), -3.3e-4 (paper) relative; -5.8e-3 at 16


def _lengthening(phi):
    """Axial strain of the extensible cable under the tip moment phi E I / L (rectangle)."""
    return phi**2 * H_OVER_L**2 / 12


def _tip(result):
    return np.array([result["tip_x"][-1], result["tip_y"][-1]]) / LENGTH


@lru_cache(maxsize=None)
def _solve(element, n, law="svk", nu=0.0, load="moment", value=QUARTER, h_over_L=H_OVER_L,
           steps=None):
    return solve_static(cantilever(element, n, law=law, nu=nu, load=load, value=value,
                                   h_over_L=h_over_L), steps=steps)


# --- references -----------------------------------------------------------------------------------

@pytest.mark.parametrize("alpha", sorted(MATTIASSON_1981))
def test_elastica_reference_agrees_with_elliptic_integrals_and_the_literature(alpha):
    x, y, theta = elastica(alpha)
    x_e, theta_e = elastica_elliptic(alpha)
    assert x == pytest.approx(x_e, abs=REFERENCE_AGREEMENT)
    assert theta == pytest.approx(theta_e, abs=REFERENCE_AGREEMENT)
    u, w = MATTIASSON_1981[alpha]
    assert 1 - x == pytest.approx(u, abs=TABLE_DIGITS)
    assert -y == pytest.approx(w, abs=TABLE_DIGITS)


# --- tip moment: arcs and the full circle -------------------------------------------------------

@pytest.mark.parametrize("phi", [QUARTER, HALF, FULL])
def test_cable_tip_moment_bends_the_beam_into_an_arc(phi):
    """Cable, 32 elements: the tip follows the closed form of the extensible cable tightly and
    the inextensible circle (L sin(phi)/phi, L (1 - cos(phi))/phi) within the lengthening."""
    r = _solve("cable", 32, value=phi)
    tip, theta = extensible_circle_tip(phi, H_OVER_L)
    assert np.linalg.norm(_tip(r) - tip) < CABLE_EXTENSIBLE
    assert section_rotations(r)[-1] == pytest.approx(theta, abs=EXTENSIBLE_ROTATION)
    assert np.linalg.norm(_tip(r) - circle_tip(phi)) < EXTENSION_MARGIN * 2 * _lengthening(phi)


def _circle_checks(r, position_tol, rotation_tol):
    """Full circle: tip back at the root, tip section turned by 2 pi, every node on the circle of
    radius R = L/(2 pi) about (0, R), the midpoint at its top (0, 2 R); positions within
    position_tol L, the rotation within rotation_tol (rad)."""
    R = LENGTH / FULL
    nodes = node_positions(r)
    assert np.linalg.norm(nodes[-1]) < position_tol * LENGTH
    assert section_rotations(r)[-1] == pytest.approx(FULL, abs=rotation_tol)
    assert np.abs(np.linalg.norm(nodes - [0.0, R], axis=1) - R).max() < position_tol * LENGTH
    assert np.linalg.norm(nodes[len(nodes) // 2] - [0.0, 2 * R]) < position_tol * LENGTH


def test_cable_rolls_up_into_a_full_circle():
    r = _solve("cable", 32, value=FULL)
    eps = _lengthening(FULL)
    _circle_checks(r, EXTENSION_MARGIN * 2 * eps, EXTENSION_MARGIN * 2 * FULL * eps)
    assert r.cuts > 0 and r.load_factors[-1] == 1.0  # the full load at once fails: steps were cut
    assert np.all(np.diff(r.load_factors) > 0)


def test_shear_element_with_the_split_law_rolls_up_into_a_full_circle():
    """The locking remedy at nu = 0.3 on the hardest case: 64 shear elements, 2 pi."""
    _circle_checks(_solve("shear", 64, law="svk_split", nu=0.3, value=FULL), SHEAR_FULL_64,
                   SHEAR_FULL_ROTATION)


@pytest.mark.parametrize("law, nu", [("svk", 0.0), ("svk_split", 0.3)])
def test_shear_element_quarter_circle(law, nu):
    assert np.linalg.norm(_tip(_solve("shear", 32, law=law, nu=nu)) - circle_tip(QUARTER)) \
        < SHEAR_QUARTER_32


@pytest.mark.xfail(strict=True, reason="Poisson locking: svk with plane-strain constants and r_y "
                   "constant across the height bends with (lambda + 2 mu) I = 1.346 E I at nu = 0.3")
def test_shear_element_with_poisson_ratio_bends_into_the_circle():
    assert np.linalg.norm(_tip(_solve("shear", 32, nu=0.3)) - circle_tip(QUARTER)) \
        < SHEAR_QUARTER_32


@pytest.mark.parametrize("law", ["svk", "paper"])
def test_poisson_locking_factor_under_large_rotation(law):
    """nu = 0.3: the tip turns by phi E/(lambda + 2 mu) = phi (1 + nu)(1 - 2 nu)/(1 - nu)."""
    lam, mu = lame_parameters(E_STEEL, 0.3)
    rotation = section_rotations(_solve("shear", 32, law=law, nu=0.3))[-1]
    assert rotation == pytest.approx(QUARTER * E_STEEL / (lam + 2 * mu), rel=LOCKING_FACTOR_TOL)


# --- tip force: the elastica ---------------------------------------------------------------------

@pytest.mark.parametrize("alpha", [1.0, 3.0, 10.0])
def test_cable_follows_the_elastica(alpha):
    x, y, _ = elastica(alpha)
    r = _solve("cable", 16, load="force", value=alpha)
    assert np.linalg.norm(_tip(r) - [x, y]) < CABLE_ELASTICA


@pytest.mark.parametrize("law, nu", [("svk", 0.0), ("paper", 0.0), ("svk_split", 0.3)])
def test_shear_element_follows_the_elastica(law, nu):
    x, y, _ = elastica(1.0)
    r = _solve("shear", 32, law=law, nu=nu, load="force", value=1.0)
    assert np.linalg.norm(_tip(r) - [x, y]) < SHEAR_ELASTICA_32


@pytest.mark.expected_warning("the shipped cantilevers' shear elements are slender: the locking warning is right")
@pytest.mark.parametrize("element", ["cable", "shear"])
def test_reactions_balance_the_tip_force(element):
    """Global equilibrium of the deformed beam: the clamp's force and moment (the multipliers)
    cancel the tip force and its moment about the root, P x_tip."""
    alpha = 3.0
    r = _solve(element, 8, load="force", value=alpha)
    P = alpha * E_STEEL * (H_OVER_L * LENGTH) ** 4 / 12 / LENGTH**2
    assert r["clamp_fx"][-1] == pytest.approx(0.0, abs=RESIDUAL_FORCE * P)
    assert r["clamp_fy"][-1] == pytest.approx(P, rel=RESIDUAL_FORCE)
    assert r["clamp_m"][-1] == pytest.approx(P * r["tip_x"][-1], rel=RESIDUAL_FORCE)


# --- small deflections: Timoshenko ---------------------------------------------------------------

def _linear_deflection(element, n, law, nu):
    return -_solve(element, n, law=law, nu=nu, load="force", value=LINEAR_LOAD,
                   h_over_L=LINEAR_H)["tip_y"][-1]


def _timoshenko(nu, k, bending_modulus=E_STEEL):
    h = LINEAR_H * LENGTH
    P = LINEAR_LOAD * E_STEEL * h**4 / 12 / LENGTH**2
    _, G = lame_parameters(E_STEEL, nu)
    return timoshenko_tip(P, LENGTH, bending_modulus, h**4 / 12, G, h * h, k)


def test_cable_small_deflection_is_euler_bernoulli():
    w = _linear_deflection("cable", 4, "svk", 0.0)
    assert w == pytest.approx(_timoshenko(0.0, np.inf), rel=CABLE_EXACT)


@pytest.mark.parametrize("law, nu, k", [("svk", 0.0, 1.0), ("paper", 0.0, 0.5),
                                        ("svk_split", 0.3, 1.0)])
def test_shear_small_deflection_converges_to_timoshenko(law, nu, k):
    """O(h^2) to P L^3/(3 E I) + P L/(k G A), G = mu: k = 1 (svk, svk_split), 1/2 (paper)."""
    w8, w16 = (_linear_deflection("shear", n, law, nu) for n in (8, 16))
    ref = _timoshenko(nu, k)
    assert w8 < w16 < ref  # too stiff, as a displacement element is
    assert np.log2((ref - w8) / (ref - w16)) == pytest.approx(2.0, abs=0.05)
    assert (4 * w16 - w8) / 3 == pytest.approx(ref, rel=RICHARDSON)


@pytest.mark.xfail(strict=True, reason="Poisson locking: at nu = 0.3 the svk shear element "
                   "converges to a beam of bending stiffness (lambda + 2 mu) I, not E I")
def test_shear_small_deflection_with_poisson_ratio_is_timoshenko():
    w8, w16 = (_linear_deflection("shear", n, "svk", 0.3) for n in (8, 16))
    assert (4 * w16 - w8) / 3 == pytest.approx(_timoshenko(0.3, 1.0), rel=RICHARDSON)


def test_shear_small_deflection_with_poisson_ratio_is_the_locked_beam():
    lam, mu = lame_parameters(E_STEEL, 0.3)
    w8, w16 = (_linear_deflection("shear", n, "svk", 0.3) for n in (8, 16))
    assert (4 * w16 - w8) / 3 == pytest.approx(_timoshenko(0.3, 1.0, lam + 2 * mu), rel=RICHARDSON)


# --- solver behaviour and command line -----------------------------------------------------------

def test_fixed_steps_land_on_the_grid():
    r = _solve("cable", 8, steps=4)
    np.testing.assert_allclose(r.load_factors, [0.25, 0.5, 0.75, 1.0])
    assert len(r["tip_x"]) == 4 and r.cuts == 0
    np.testing.assert_allclose(_tip(r), _tip(_solve("cable", 8)), atol=1e-9)


def test_a_mechanism_raises_a_clear_error():
    """The pinned pendulum under gravity has no equilibrium near its horizontal reference."""
    scene = load_scene(None, overrides=["beam.elements=2", "beam.element=cable",
                                        "outputs.ry_norm_at=[]"])
    with pytest.raises(StaticError, match="equilibrium reached up to load factor 0") as info:
        solve_static(scene)
    assert info.value.load_factor == 0.0 and len(info.value.result.load_factors) == 0


def test_cli_static_writes_one_row_per_load_step(tmp_path, capsys):
    path = tmp_path / "cantilever.toml"
    path.write_text(dump_scene(cantilever("cable", 4, load="moment", value=QUARTER)))
    status = cli_main(["static", str(path), "--set", "beam.elements=6", "--steps", "3",
                       "--out", str(tmp_path / "out")])
    assert status == 0
    lines = (tmp_path / "out" / "static.csv").read_text().splitlines()
    header = lines[0].split(",")
    assert header[:3] == ["load_factor", "tip_x", "tip_y"] and "clamp_m" in header
    assert len(lines) == 1 + 3
    last = dict(zip(header, map(float, lines[-1].split(","))))
    assert last["load_factor"] == 1.0
    assert np.hypot(last["tip_x"] - 2 / np.pi, last["tip_y"] - 2 / np.pi) < 1e-3
    assert "tip at (" in capsys.readouterr().out


def test_cli_static_rejects_a_bad_scene(tmp_path, capsys):
    assert cli_main(["static", "--set", "beam.elemnts=3", "--out", str(tmp_path)]) == 2
    assert "did you mean 'beam.elements'" in capsys.readouterr().err
