"""The FMU with a one-step integrator (``solver.integrator = "bathe"``, fixed ``solver.step``)
driven by a torque that jumps at every communication step: second order kept across the jumps,
and an input change that costs no more than a step.

``examples/scenes/pendulum_root_torque.toml`` (6 cable elements, E = 1e8 Pa, Kelvin-Voigt
damping) built as FMUs at 1, 2 and 4 internal steps per 1 ms communication step, driven by fmpy
(:mod:`fmu.master`) with a zero-order-hold torque set before every step::

    pin  o=====================================o  tip      released from rest, horizontal
      ^  root_torque(t_k) = 3 sin(2 pi 5 t_k) + (-1)^k N m, held over [t_k, t_k + 1 ms)

The reference is the same loop on an FMU built with IDA at rtol 1e-10 (restarted at every
change): Bathe's scheme restarts from the consistent (y, y') at each jump and carries no history
across it (issue 30 measured generalized-alpha's pseudo-acceleration first order there).
"""

import math

import numpy as np
import pytest

from ancf_core.engine.options import SolverOptions
from ancf_core.engine.stepper import Stepper
from ancf_core.model.build import build_model
from fmu_support import SCENES, Unpacked, build, scene_of

pytestmark = pytest.mark.fmu

SCENE = SCENES / "pendulum_root_torque.toml"
H = 1e-3  # s, communication step
STOP = 0.1  # s: 100 jumps
STEPS = (1e-3, 5e-4, 2.5e-4)  # s, Bathe's fixed step: 1, 2, 4 per communication step
TIGHT = ["solver.integrator='ida'", "solver.rtol=1e-10", "solver.atol=1e-12",
         "solver.max_steps=1000000"]
# Halving the step divides the tip error by 4 (second order): measured 2.40e-7 / 6.24e-8 /
# 1.60e-8 m at 1 / 2 / 4 steps per ms (ratios 3.85, 3.90; the IDA FMU at rtol 1e-6 is 1.9e-12 m
# from the reference). log2 within 0.3 of 2: first order (issue 30's generalized-alpha across
# jumps, ratio 2) fails it, so does a jump that spoils the restart.
ORDER_SLACK = 0.3
TIP_AT_ONE_PER_MS = 5e-7  # m, 2x the measured 2.40e-7 m


def torque(t: float, k: int) -> float:
    """The root torque (N m) held over the k-th communication step, from t = k H (s)."""
    return 3.0 * math.sin(2 * math.pi * 5.0 * t) + (-1.0) ** k


def _loop(path) -> np.ndarray:
    """The tip (m) at STOP of the fmpy loop with the jumping torque."""
    fmu = Unpacked(path)
    try:
        beam = fmu.instance("beam", logging=False)
        beam.initialize()
        out = beam.run(STOP, H, controller=lambda t, y: {
            "root_torque": torque(t, int(round(t / H)))})
        beam.free()
    finally:
        fmu.close()
    return np.array([out["tip_x"][-1], out["tip_y"][-1]])


@pytest.fixture(scope="module")
def tips(tmp_path_factory):
    """Tip at STOP of the loop on the tight FMU and on Bathe's FMU at each of STEPS."""
    reference = _loop(build(tmp_path_factory, "tight", SCENE, TIGHT))
    bathe = [_loop(build(tmp_path_factory, f"bathe{i}", SCENE,
                         ["solver.integrator='bathe'", f"solver.step={h!r}"]))
             for i, h in enumerate(STEPS)]
    return reference, bathe


def test_bathe_fmu_stays_second_order_with_a_torque_that_jumps_every_step(tips):
    reference, bathe = tips
    errors = [float(np.linalg.norm(tip - reference)) for tip in bathe]
    assert errors[0] < TIP_AT_ONE_PER_MS, errors
    for coarse, fine in zip(errors, errors[1:]):
        assert abs(math.log2(coarse / fine) - 2.0) < ORDER_SLACK, errors


def _stepper_counts(changing: bool) -> dict:
    """The Stepper's counters over STOP at 1 ms steps, Bathe at 2.5e-4 s, the torque changed at
    every step (``changing``) or held at the value of the first step."""
    scene = scene_of(SCENE, ["solver.integrator='bathe'", "solver.step=2.5e-4"])
    stepper = Stepper(build_model(scene), SolverOptions.of(scene))
    n = round(STOP / H)
    for k in range(n):
        stepper.step(H, [torque(k * H, k) if changing else torque(0.0, 0)])
    return {**stepper.stats(), "n": n}


# An input change restarts the one-step integrator from consistent (y, y'): the restart computes
# the consistent values (a KKT solve outside the counters), refactors the Newton matrix and
# starts the stages' predictors afresh. Measured (engine 596a1b7) over 100 changes at 4 internal
# steps per 1 ms: 7.7 extra residuals and 0.96 extra factorisations per change, against 8.3
# residuals per communication step held (2.07 per internal step, 0.01 factorisations). The
# bound is the target: a change costs at most one communication step's residuals and one
# factorisation (an IDA restart took ~50 internal steps per change, issue 31).
def test_a_torque_change_costs_no_more_than_a_step():
    changing, held = _stepper_counts(True), _stepper_counts(False)
    n = held["n"]
    assert changing["nsteps"] == held["nsteps"] == 4 * n  # fixed steps: nothing is repeated
    assert changing["restarts"] == n and held["restarts"] == 1
    assert changing["netfails"] == changing["nncfails"] == 0
    per_communication_step = held["nfevals"] / n
    extra = (changing["nfevals"] - held["nfevals"]) / (n - 1)
    assert extra <= per_communication_step, (changing, held)
    assert (changing["nlinsetups"] - held["nlinsetups"]) / (n - 1) <= 1.0, (changing, held)
