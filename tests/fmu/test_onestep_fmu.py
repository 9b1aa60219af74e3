"""The FMU with a one-step integrator (``solver.integrator = "bathe"``, fixed ``solver.step``)
driven by a torque that jumps at every communication step: second order kept across the jumps,
and an input change that costs no more than a step.

``examples/scenes/pendulum_root_torque.toml`` (6 cable elements, E = 1e8 Pa, Kelvin-Voigt
damping) built as FMUs at 1, 2 and 4 internal steps per 1 ms communication step, driven by fmpy
(:mod:`fmu.master`) with a zero-order-hold torque set before every step::

    pin  o=====================================o  tip      released from rest, horizontal
      ^  root_torque(t_k) = 3 sin(2 pi 5 t_k) + (-1)^k N m, held over [t_k, t_k + 1 ms)

The reference is the same loop on an FMU built with IDA at rtol 1e-10 (restarted at every
change). Bathe's scheme carries no history across a jump but (y, y'): at each one its driver
makes y' and the multipliers consistent with the new torque, positions and velocities kept,
and goes on (issue 30 measured generalized-alpha's pseudo-acceleration first order there).
"""

import math

import numpy as np
import pytest

from ancf_core.engine import codecache
from ancf_core.engine.options import SolverOptions
from ancf_core.engine.stepper import Stepper
from ancf_core.model.build import build_model
from fmu_support import SCENES, Unpacked, build, rollback_pair, scene_of

pytestmark = pytest.mark.fmu

SCENE = SCENES / "pendulum_root_torque.toml"
H = 1e-3  # s, communication step
STOP = 0.1  # s: 100 jumps
STEPS = (1e-3, 5e-4, 2.5e-4)  # s, Bathe's fixed step: 1, 2, 4 per communication step
TIGHT = ["solver.integrator='ida'", "solver.rtol=1e-10", "solver.atol=1e-12",
         "solver.max_steps=1000000"]
# Halving the step divides the tip error by 4 (second order): measured 2.40e-7 / 6.24e-8 /
# 1.60e-8 m at 1 / 2 / 4 steps per ms (ratios 3.85, 3.90, the same to 3 digits whether an input
# change restarts the integrator or is made consistent in place; the IDA FMU at rtol 1e-6 is
# 1.9e-12 m from the reference). log2 within 0.3 of 2: first order (issue 30's generalized-alpha across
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


# An input change does not restart the one-step integrator: its driver makes y' and the
# multipliers consistent with the new torque (Newton on them with a consistency matrix factored
# once and reused while it contracts: two residuals per change) and goes on with its Newton
# matrix and predictors. Measured (this engine) over 100 changes at 4 internal steps per 1 ms:
# 17.2 extra residuals per change (2 of them the consistency solve, the rest Newton iterations
# of the stages: the jump excites fast modes the predictors cannot foresee, so stages take 2
# iterations instead of 1 for a few steps) and 1 factorisation in all, against 8.3 residuals
# per communication step held. A Newton matrix costs ~13 residuals (87 against 6.5 us
# compiled), so refactoring it at every change (then 9.8 extra residuals and 0.97
# factorisations per change) costs more; the previous engine's restart (7.7 residuals, 0.96
# factorisations and a KKT solve in CasADi per change) cost ~0.34 ms per change more.
EXTRA_RESIDUALS_PER_CHANGE = 18.0  # measured 17.2 (5 % margin): counts, not timings
FACTORISATIONS_PER_CHANGE = 0.05  # Newton and consistency matrices; measured 1 / 99


def test_a_torque_change_costs_two_residuals_and_the_stages_it_perturbs():
    changing, held = _stepper_counts(True), _stepper_counts(False)
    n = held["n"]
    assert changing["nsteps"] == held["nsteps"] == 4 * n  # fixed steps: nothing is repeated
    assert changing["restarts"] == held["restarts"] == 1  # no restart at a change
    assert changing["netfails"] == changing["nncfails"] == changing["retries"] == 0
    extra = (changing["nfevals"] - held["nfevals"]) / (n - 1)
    assert extra <= EXTRA_RESIDUALS_PER_CHANGE, (changing, held)
    setups = (changing["nlinsetups"] + changing["ncsetups"] - held["nlinsetups"]) / (n - 1)
    assert setups <= FACTORISATIONS_PER_CHANGE, (changing, held)


@pytest.mark.parametrize("compiled", [
    pytest.param(True, marks=pytest.mark.skipif(codecache.compiler() is None,
                                                reason="no C compiler")),
    False], ids=["c", "python"])
def test_the_driver_s_consistent_values_are_the_kkt_system_s(compiled):
    scene = scene_of(SCENE, ["solver.integrator='bathe'", "solver.step=2.5e-4",
                             f"solver.compiled={str(compiled).lower()}"])
    stepper = Stepper(build_model(scene), SolverOptions.of(scene))
    for k in range(20):
        stepper.step(H, [torque(k * H, k)])
    assert stepper.compiled == compiled
    y, yp = stepper._y.copy(), stepper._yp.copy()
    stepper.set_inputs([torque(20 * H, 20) + 5.0])
    e, v = stepper.coordinates()
    kkt_y, kkt_yp = (np.array(a).ravel() for a in stepper.dae.consistent(e, v, stepper.t,
                                                                         stepper._u))
    np.testing.assert_array_equal(stepper._y[stepper.dae.rows[0]], y[stepper.dae.rows[0]])
    np.testing.assert_array_equal(stepper._y[stepper.dae.rows[1]], y[stepper.dae.rows[1]])
    assert np.abs(stepper._yp - yp).max() > 1.0  # the torque jump moved the accelerations
    # Newton stops at 0.33 of the WRMS tolerance (rtol |z| + atol, 1e-7): the accelerations
    # and multipliers agree with the KKT solve to a few 1e-7 relative
    scale = 1e-7 * (np.abs(kkt_yp) + 1.0)
    assert np.all(np.abs(stepper._yp - kkt_yp) <= scale), np.abs(stepper._yp - kkt_yp) / scale
    alg = stepper.dae.algebraic
    assert np.all(np.abs(stepper._y[alg] - kkt_y[alg]) <= 1e-7 * (np.abs(kkt_y[alg]) + 1.0))


@pytest.mark.skipif(codecache.compiler() is None, reason="no C compiler")
def test_the_c_driver_makes_the_python_reference_s_consistent_values():
    runs = []
    for compiled in (True, False):
        scene = scene_of(SCENE, ["solver.integrator='bathe'", "solver.step=5e-4",
                                 f"solver.compiled={str(compiled).lower()}"])
        stepper = Stepper(build_model(scene), SolverOptions.of(scene))
        for k in range(30):
            stepper.step(H, [torque(k * H, k)])
        runs.append(stepper)
    assert runs[0].compiled and not runs[1].compiled
    # the same operations in the same order: round-off apart (measured ~2e-14 relative), and
    # the same decisions, counted
    scale = np.abs(runs[1].x).max()
    np.testing.assert_allclose(runs[0].x, runs[1].x, rtol=0, atol=1e-11 * scale)
    assert runs[0].stats() == runs[1].stats()
    assert runs[0].stats()["ncsetups"] >= 1


def _pd_loop_tip(in_place: bool) -> np.ndarray:
    """Tip (m) after 1 s of benchmarks.fmu_loop's PD law on the Stepper, Bathe at 1e-3 s, the
    torque changed at every 1 ms step, made consistent in place or restarted."""
    scene = scene_of(SCENE, ["solver.integrator='bathe'", "solver.step=1e-3"])
    model = build_model(scene)
    stepper = Stepper(model, SolverOptions.of(scene))
    stepper._jump_in_place = in_place  # the restart is the reference engine
    names = model.output_names
    for _ in range(1000):
        y = dict(zip(names, stepper.outputs()))
        phi = math.atan2(y["tip_y"], y["tip_x"])
        rate = ((y["tip_x"] * y["tip_vy"] - y["tip_y"] * y["tip_vx"])
                / (y["tip_x"] ** 2 + y["tip_y"] ** 2))
        stepper.step(H, [-10.0 * (phi + math.pi / 2) - 10.0 * rate])
    y = dict(zip(names, stepper.outputs()))
    return np.array([y["tip_x"], y["tip_y"]])


# In place and restarted differ by where Newton stops only: measured 1.9e-8 m (at the scene's
# own tolerances both are ~3.3e-7 m from IDA at rtol 1e-10, benchmarks.fmu_loop). Trusting the
# Newton rate of the smooth motion after a change (the first in-place engine) ended 4.1e-4 m
# off: stages stopped after one iteration 1e5 tolerances short.
IN_PLACE_AGAINST_RESTART = 1e-7  # m, 5x the measured gap


def test_the_pd_loop_made_consistent_in_place_ends_where_the_restarted_one_does():
    gap = np.linalg.norm(_pd_loop_tip(True) - _pd_loop_tip(False))
    assert gap < IN_PLACE_AGAINST_RESTART, gap


def test_a_state_captured_between_held_points_rolls_back_exactly(tmp_path_factory):
    """Adaptive Bathe with the torque held steps past the communication points and interpolates
    there; a state captured at such a point is a restart point (Stepper.get_state), so the run
    after a rollback repeats the continued one to the last bit, a torque change included (the
    rewind onto the integrator's path happens in both)."""
    path = build(tmp_path_factory, "adaptive", SCENE, ["solver.integrator='bathe'"])
    first, again = rollback_pair(path, H)
    for name in first.dtype.names:
        assert np.array_equal(first[name], again[name]), name
    assert np.ptp(first["tip_y"]) > 1e-4  # it moved
