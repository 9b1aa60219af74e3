"""The element bound of a mesh's fastest natural frequency (casadi_models/spectrum.py), against
the generalised eigenvalues of the assembled, pinned mesh (K = -dQ/de at rest, M of eq. 7)."""

import pytest

from ancf_core.engine.accuracy import fastest_frequency
from ancf_core.model.build import build_model
from ancf_core.scene import load_scene
from casadi_models import CABLE, SHEAR, Material, Section
from casadi_models.spectrum import element_frequency_bound, rest_modes

# The bound is the largest eigenvalue of the free element; assembling shares nodes, which lowers
# the fastest mode by 20-40 % (measured: 1.28 on 6 shear elements, 1.37 on 96). Looser than
# 1.6 and the mapping's order switch would move by more than the scan's half decade.
TIGHTNESS = 1.6


def _assembled_fastest(scene) -> float:
    """Largest natural frequency (rad/s) of the scene's beam with its joints, at rest."""
    model = build_model(scene)
    u = model.default_u() if model.system.u.numel() else None
    omega, _, _ = rest_modes(model.system, model.beam.e0, u)
    return float(omega.max())


@pytest.mark.parametrize("element,elements", [("shear", 6), ("shear", 12), ("cable", 12),
                                              ("shear_locking_free", 6)])
def test_the_bound_holds_and_is_close(element, elements):
    scene = load_scene(None, overrides=[f"beam.element={element!r}".replace("'", '"'),
                                        f"beam.elements={elements}", "outputs.ry_norm_at=[]"])
    bound = fastest_frequency(scene.beam, scene.material)
    fastest = _assembled_fastest(scene)
    assert fastest <= bound * (1 + 1e-9)  # the element eigenvalue theorem, up to round-off
    assert bound <= TIGHTNESS * fastest


SECTION, SOFT = Section(0.02, 0.08), Material(0.7e6, 0.3, 5540.0, "svk")


@pytest.mark.parametrize("element", [CABLE, SHEAR])
def test_the_bound_scales_as_the_wave_speed(element):
    """Linear elasticity at rest: K is proportional to E, M to rho, so omega to sqrt(E / rho)."""
    base = element_frequency_bound(element, 0.1, SECTION, SOFT)
    stiff = Material(4 * 0.7e6, 0.3, 5540.0, "svk")
    heavy = Material(0.7e6, 0.3, 4 * 5540.0, "svk")
    assert element_frequency_bound(element, 0.1, SECTION, stiff) == pytest.approx(2 * base)
    assert element_frequency_bound(element, 0.1, SECTION, heavy) == pytest.approx(base / 2)


def test_the_cable_bound_is_axial_on_long_elements_and_bending_on_short_ones():
    """Axial modes go as c / l, bending ones as c r / l^2 (r the radius of gyration): halving a
    long element doubles the bound, halving a short one (l ~ h) quadruples it."""
    def ratio(l):
        return element_frequency_bound(CABLE, l / 2, SECTION, SOFT) / \
            element_frequency_bound(CABLE, l, SECTION, SOFT)
    assert ratio(2.0) == pytest.approx(2.0, rel=1e-6)
    assert ratio(0.1) == pytest.approx(4.0, rel=1e-6)


def test_the_shear_bound_of_long_elements_is_the_cross_section_mode():
    """The shear element's r_y stretches through the height h: a mode of frequency ~ c / h that
    does not depend on the element's length, so long elements share one bound (to 1 %), well
    above the cable's axial bound of the same element."""
    bounds = [element_frequency_bound(SHEAR, l, SECTION, SOFT) for l in (1.0, 2.0, 4.0)]
    assert max(bounds) / min(bounds) < 1.01
    assert min(bounds) > 3 * element_frequency_bound(CABLE, 1.0, SECTION, SOFT)
