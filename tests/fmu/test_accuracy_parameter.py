"""The FMU's ``accuracy`` parameter chooses the integrator's settings as ``solver.accuracy``
does in a direct run, for the integrator chosen when the FMU was built (docs/fmu.md,
parameters): the 6-element pendulum at the default 1e-5 m gets IDA, which it keeps at 1e-2 m
where a direct run of that scene would get Bathe's scheme."""

import numpy as np
import pytest
from fmpy import simulate_fmu

from ancf_core.scene import load_scene
from ancf_core.run.simulation import simulate
from fmu.build import build_fmu
from fmu_support import PENDULUM_6EL

pytestmark = pytest.mark.fmu

STOP = 0.3  # s
BASE = ["outputs.ry_norm_at=[]", f"solver.t_end={STOP}"]


def _direct(accuracy):
    scene = load_scene(PENDULUM_6EL, overrides=[*BASE, f"solver.accuracy={accuracy}",
                                                "solver.integrator='ida'"])  # the FMU's
    return simulate(scene, progress=False)


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    """Built without pinned tolerances: rtol and atol start at what the accuracy chose."""
    return build_fmu(PENDULUM_6EL, tmp_path_factory.mktemp("acc") / "pendulum_6el.fmu",
                     overrides=BASE)


def test_the_accuracy_parameter_sets_the_fmu_integrator_as_in_a_direct_run(fmu):
    loose = simulate_fmu(str(fmu), stop_time=STOP, output_interval=0.01,
                         start_values={"accuracy": 1e-2})
    same, tight = _direct(1e-2), _direct(1e-6)
    tip = lambda r: np.column_stack([np.asarray(r["tip_x"]), np.asarray(r["tip_y"])])  # noqa: E731
    # within the accuracy of the converged motion, as asked for
    assert np.linalg.norm(tip(loose) - tip(tight), axis=1).max() <= 1e-2
    # the FMU ran the direct run's settings: the two loose runs agree far better than either
    # agrees with the tight run (the same steps, up to where the communication points fall)
    to_same = np.linalg.norm(tip(loose) - tip(same), axis=1).max()
    to_tight = np.linalg.norm(tip(loose) - tip(tight), axis=1).max()
    assert to_same < 0.1 * to_tight, (to_same, to_tight)
