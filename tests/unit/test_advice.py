"""The run-start advice on the shear element's locking (ancf_core/run/advice.py) fires where
docs/verification.md measures locking, and only there.

    pin o=====o=====o tip     the default pendulum (h/L = 1/15) and its slender variant (1/500)
"""

import pytest

from ancf_core.run.advice import SLENDER_ELEMENT, locking_advice
from ancf_core.scene import load_scene

pytestmark = pytest.mark.unit


def test_the_slender_pendulum_is_warned_of_locking_and_told_the_cable():
    warnings, _ = locking_advice(load_scene("examples/scenes/pendulum_slender.toml"))
    assert len(warnings) == 1 and "'shear_locking_free'" in warnings[0] and "'cable'" in warnings[0]


@pytest.mark.parametrize("elements, warned", [(16, True), (32, False)])
def test_the_threshold_lies_between_the_measured_element_slendernesses(elements, warned):
    """h/L = 1/100: l/h = 6.25 with 16 elements (quarter-circle error 9.4e-3), 3.1 with 32
    (6.3e-4)."""
    scene = load_scene("examples/scenes/cantilever_tip_moment.toml",
                       overrides=[f"beam.elements={elements}"])
    assert bool(locking_advice(scene)[0]) is warned
    assert 3.1 < SLENDER_ELEMENT < 6.25


def test_poisson_locking_is_a_note_with_the_stiffness_factor_and_the_cable_is_quiet():
    _, notes = locking_advice(load_scene(None))
    assert len(notes) == 1 and "1.346 E I" in notes[0] and "svk_split" in notes[0]
    assert locking_advice(load_scene("examples/scenes/pendulum_cable.toml")) == ([], [])
