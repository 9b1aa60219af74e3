"""Communication step sizes do not change the answer: the FMU is restarted at every doStep from
the state it keeps, so with constant inputs the outputs at common times agree to the
integrator's accuracy whatever the step.

The 6-element pendulum of Omar & Shabana (2001) with a constant counter-clockwise root torque::

    pin  o=====================================o  tip     released from rest, horizontal
      ^  root_torque = 5 N m                              g = 9.81 m/s^2

"The integrator's accuracy" is measured, not assumed: one uninterrupted integration at the
FMU's tolerances (rtol = 1e-6, atol = 1e-8) is compared with one at rtol = 1e-9 (the
reference), both direct runs of the FMU's form (the scene's method, index-1) with the same constant
torque. Each FMU run must be as close to the reference as that, up to :data:`RESTART_COST`.
"""

import numpy as np
import pytest

from ancf_core.engine.integrate import integrate, output_times
from ancf_core.engine.options import SolverOptions
from ancf_core.model.build import build_model
from ancf_core.run.simulation import evaluate_outputs
from fmu_support import PENDULUM_6EL, Unpacked, build, scene_of, unit_scales

pytestmark = pytest.mark.fmu

STEPS = (1e-3, 1e-2, 5e-2)  # s
STOP = 0.2  # s: 200 steps of 1e-3 s (the restarts, not the horizon, make small steps costly)
COMMON = 0.05  # s: the output times all runs share
INPUTS = ["fmu.inputs=['root_torque']"]
TORQUE = 5.0  # N m, held constant
# error(FMU run, h) / allowed, per output, against the rtol = 1e-9 reference, where allowed =
# max(error of one uninterrupted run at rtol = 1e-6, RTOL * size of the output's kind).
# Measured 2026-12-14 with the CVODES (eliminated) stepper against an eliminated uninterrupted
# run: at most 1.85 (pin_fy, h = 1e-3 s, 200 restarts). 2026-12-17, the stepper and the
# uninterrupted run both on the scene's index-1 DAE: at most 6.3 (tip_vy, h = 1e-3 s: 1.7e-5 m/s
# against 2.7e-6 m/s uninterrupted; the eliminated stepper is 1.1e-5 m/s off there, 3.9x the same
# yardstick: every restart starts IDAS at order 1, whatever the form). 10x leaves 1.6x room; a
# restart that lost part of the state would be off by the quantity itself (~1e5x).
RESTART_COST = 10.0
# The FMU's rtol (fmu_support.PINNED); also the floor of the error scale, so that an output
# the uninterrupted run happens to hit exactly (the constraint residual is at rounding level
# with the stepper's projection) is not held to 0.
RTOL = 1e-6


def direct(rtol):
    scene = scene_of(PENDULUM_6EL, [*INPUTS, f"solver.t_end={STOP}", f"solver.dt_out={COMMON}",
                                    f"solver.rtol={rtol}", f"solver.atol={rtol * 1e-2}"])
    model = build_model(scene)
    u = model.default_u()
    u[model.u_names.index("root_torque")] = TORQUE
    # the scene's options, as the FMU's stepper
    traj = integrate(model, SolverOptions.of(scene), output_times(scene.solver), u=u,
                     progress=False)
    return evaluate_outputs(model, traj.t, traj.e, traj.v, u=u)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    fmu = Unpacked(build(tmp_path_factory, "torque", PENDULUM_6EL, INPUTS))
    out = {}
    try:
        for h in STEPS:
            beam = fmu.instance()
            try:
                beam.initialize()
                out[h] = beam.run(STOP, h, {"root_torque": TORQUE})[:: int(round(COMMON / h))]
            finally:
                beam.free()
    finally:
        fmu.close()
    return out


@pytest.fixture(scope="module")
def references():
    return direct(RTOL), direct(1e-9)


@pytest.mark.parametrize("h", STEPS)
def test_outputs_at_common_times_are_as_accurate_as_one_uninterrupted_run(runs, references, h):
    single, reference = references
    run = runs[h]
    np.testing.assert_allclose(run["time"], reference["time"], rtol=0, atol=1e-9)
    assert abs(reference["tip_y"][-1]) > 0.05  # it moved: not a comparison of rest states
    names = reference.names[1:]
    scales = unit_scales(reference, names)
    ratios = {}
    for n in names:
        allowed = max(np.max(np.abs(single[n] - reference[n])), RTOL * scales[reference.units[n]])
        ratios[n] = float(np.max(np.abs(run[n] - reference[n])) / allowed)
    assert max(ratios.values()) < RESTART_COST, ratios


def test_step_sizes_agree_with_each_other(runs, references):
    """The pairwise form of the same statement: 1e-3 and 1e-2 s against 5e-2 s."""
    single, reference = references
    names = reference.names[1:]
    scales = unit_scales(reference, names)
    for h in STEPS[:-1]:
        for n in names:
            allowed = max(np.max(np.abs(single[n] - reference[n])), RTOL * scales[reference.units[n]])
            assert np.max(np.abs(runs[h][n] - runs[STEPS[-1]][n])) < 2 * RESTART_COST * allowed, (h, n)
