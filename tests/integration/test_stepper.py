"""The FMU's step engine (:class:`ancf_core.engine.stepper.Stepper`) at tight tolerances: it restarts
IDAS at every communication step, so IDACalcIC runs hundreds of times.

    pin  o=====================================o  tip     6 cable elements, released from rest
"""

import numpy as np
import pytest

from ancf_core.engine.options import SolverOptions
from ancf_core.model.build import build_model
from ancf_core.scene import load_scene
from ancf_core.run.simulation import simulate
from ancf_core.engine.stepper import Stepper

pytestmark = pytest.mark.integration

SCENE = "examples/scenes/pendulum_6el.toml"
TIGHT = ["beam.element=cable", "outputs.ry_norm_at=[]", "solver.rtol=1e-9", "solver.atol=1e-11", "solver.t_end=0.3",
         "solver.dt_out=0.01"]
H = 1e-3  # s, communication step: 300 restarts
# Before the index-1 z got an absolute floor in IDAS's Newton test (integrate.Z_ATOL_FLOOR),
# IDACalcIC's line search failed at the restart at t = 0.296 s (z is exact only to round-off,
# and atol 1e-11 asked for more). Bound: the integration error, ~rtol L = 1.2e-9 m, times the
# cost of restarting IDAS at order 1 every step (up to 10x, tests/fmu/test_step_size.py);
# measured 1.4e-10 m from the direct run of the same tolerances.
AGREE = 1.2e-8  # m


def test_stepper_restarts_hundreds_of_times_at_rtol_1e_9():
    scene = load_scene(SCENE, overrides=TIGHT)
    stepper = Stepper(build_model(scene), SolverOptions.of(scene, compiled=False))
    for _ in range(round(scene.solver.t_end / H)):
        stepper.step(H, [])
    assert stepper.t == pytest.approx(0.3)
    direct = simulate(scene, SolverOptions.of(scene, compiled=False), progress=False)
    y = dict(zip(stepper.model.output_names, stepper.outputs()))
    distance = np.hypot(y["tip_x"] - direct["tip_x"][-1], y["tip_y"] - direct["tip_y"][-1])
    assert distance < AGREE, distance


@pytest.mark.parametrize("integrator", ["ida", "bathe"])
def test_a_target_before_the_stepper_s_time_is_refused_naming_both(integrator):
    """IDA would interpolate backwards in its history and Bathe fail with ILL_INPUT: a time
    behind the stepper is a caller's mistake, said as such."""
    scene = load_scene(None, overrides=["beam.elements=2", "outputs.ry_norm_at=[]"])
    stepper = Stepper(build_model(scene), SolverOptions.of(scene).but(integrator=integrator))
    stepper.advance(0.01)
    for bad in (0.005, float("nan")):
        with pytest.raises(ValueError, match=r"t_target = .* before the stepper's t = 0.01"):
            stepper.advance(bad)
    stepper.advance(0.02)  # the stepper goes on
    assert stepper.t == 0.02
