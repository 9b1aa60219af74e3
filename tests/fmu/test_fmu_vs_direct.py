"""FMU vs direct simulation: every output of the output table, on the same time grid.

The paper's pendulum (Omar & Shabana 2001, section 6), no inputs::

    pin  o=====================================o  tip     released from rest, horizontal
       root (0, 0)          L = 1.2 m                     g = 9.81 m/s^2

run through ``fmpy.simulate_fmu`` (communication step = the scene's dt_out = 0.01 s) and through
``simulate()``. The two are different integrations of the same model: the FMU restarts IDAS on
the index-1 DAE at every communication point (and projects onto the joints), ``simulate()`` runs
it in one go. Both have rtol = 1e-6 (``fmu_support.PINNED``), so they agree to a small multiple of rtol times
the size of each kind of quantity (:func:`fmu_support.unit_scales`), not bit for bit.
"""

import numpy as np
import pytest
from fmpy import simulate_fmu

from fmu_support import PENDULUM_6EL, build, direct, unit_scales

pytestmark = pytest.mark.fmu

STOP = 0.3  # s: a third of the paper's swing; the tip has fallen ~0.4 m and moves at ~3 m/s
# max |y_fmu - y_direct| / (rtol * scale of its unit) over all outputs and the four meshes,
# measured 2026-12-14 (t <= 0.3 s): 5.6 (pin_fx, 6 cable elements; the reactions are the
# touchiest outputs: axial stiffness times the position error); kinematics <= 1.6, energies
# <= 0.33, ry_norm <= 0.05. A factor 25 leaves 4x room; a wrong output or restart is off by
# orders of magnitude.
AGREEMENT = 25.0
MESHES = [("shear", 6), ("cable", 6), ("cable", 12), ("shear", 12), ("shear_locking_free", 6)]
NO_RY = ["outputs.ry_norm_at=[]"]  # the cable element has none


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    """The 6-element pendulum without stretch outputs (re-meshed and turned into cables through
    the structural parameters) and the default 12-element scene, whose output table has ry_norm
    at x = 0.4 m and 0.8 m as well."""
    return {"pendulum_6el": build(tmp_path_factory, "pendulum_6el", PENDULUM_6EL, NO_RY),
            "pendulum": build(tmp_path_factory, "pendulum"),
            # built with the locking-free element (``ancf fmu build`` of such a scene), not
            # switched to it by a start value
            "pendulum_6el_lf": build(tmp_path_factory, "pendulum_6el_lf", PENDULUM_6EL,
                                     [*NO_RY, "beam.element=shear_locking_free"])}


@pytest.mark.parametrize("element, elements", MESHES)
def test_every_output_agrees_with_the_direct_simulation(fmus, element, elements):
    default = element == "shear" and elements == 12
    scene = None if default else PENDULUM_6EL
    built = "pendulum" if default else ("pendulum_6el_lf" if element == "shear_locking_free"
                                        else "pendulum_6el")
    fmu = fmus[built]
    start = {} if default or built == "pendulum_6el_lf" else {"element": element,
                                                               "elements": elements}
    r = simulate_fmu(str(fmu), stop_time=STOP, output_interval=0.01, start_values=start)
    d = direct(scene, [*([] if default else NO_RY), f"solver.t_end={STOP}",
                       f"beam.element={element}", f"beam.elements={elements}"])
    names = d.names[1:]
    assert r.dtype.names == d.names  # the output table drives both
    np.testing.assert_allclose(r["time"], d["time"], rtol=0, atol=1e-12)
    rtol = d.scene.solver.rtol
    scales = unit_scales(d, names)
    ratios = {n: float(np.max(np.abs(np.asarray(r[n]) - d[n]))) / (rtol * scales[d.units[n]])
              for n in names}
    assert max(ratios.values()) < AGREEMENT, ratios
