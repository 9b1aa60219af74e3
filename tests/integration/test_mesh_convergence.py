"""Mesh convergence of the free-falling pendulum (Omar & Shabana 2001, sec. 6, Fig. 4: 6 and 12
elements): the tip path with 6 and 12 elements against 24.

If the tip error of an n-element mesh is C h^p (h = L/n), then
(e6 - e24) / (e12 - e24) = (4^p - 1) / (2^p - 1) = 2^p + 1, which gives the observed order p.

    pin o==|==|==|==|==|==o tip      default pendulum, undamped, t in [0, 1] s
"""

import numpy as np
import pytest

from ancf_core.engine.options import SolverOptions
from ancf_core.scene import load_scene
from ancf_core.run.simulation import simulate

pytestmark = pytest.mark.integration

MESHES = (6, 12, 24)  # elements; 24 is the reference (1.3-1.8 s per run)
# Observed order from max_t |tip_n - tip_24| over [0, 1] s: cable 2.52e-3 (6), 3.05e-4 (12) m,
# ratio 8.3, p = 2.9; shear 2.35e-2 (6), 4.96e-3 (12) m, ratio 4.7, p = 1.9. docs/theory.md ("Slow
# convergence"): r_y is linear along the element, so the shear element converges at second order;
# the cubic cable element faster (fourth order in statics). Require p > 2 (cable) and p > 1.5
# (shear): faster than the next lower order, not merely shrinking. Integration error (rtol 1e-6,
# ~1e-7 m between DAE forms) is far below these differences.
MIN_ORDER = {"cable": 2.0, "shear": 1.5}


def _tip_paths(element):
    paths = {}
    for n in MESHES:
        scene = load_scene(None, overrides=[f"beam.element={element}", f"beam.elements={n}",
                                            "outputs.ry_norm_at=[]"])
        r = simulate(scene, SolverOptions.of(scene, compiled=False), progress=False)
        paths[n] = np.column_stack([r["tip_x"], r["tip_y"]])
    return paths


@pytest.mark.parametrize("element", ["cable", "shear"])
def test_tip_path_converges_with_the_mesh(element):
    paths = _tip_paths(element)
    coarse, fine = (np.linalg.norm(paths[n] - paths[24], axis=1).max() for n in (6, 12))
    assert coarse > fine
    order = np.log2(coarse / fine - 1.0)
    assert order > MIN_ORDER[element], (coarse, fine, order)
