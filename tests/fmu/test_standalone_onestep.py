"""The standalone FMU with a one-step integrator (``solver.integrator = "bathe"``,
``"generalized_alpha"``): an input change at every step is made consistent in C
(``ancf_onestep_consistent``), and the loop gives the Python FMU's tip (Bathe) and the engine's
(generalized-alpha); a scene a one-step integrator cannot run is refused before anything is
compiled, naming ``solver.integrator``.

``examples/scenes/pendulum_root_torque.toml`` (6 cable elements) with Bathe at a fixed 0.5 ms
step, a PD law recomputing the torque at every 1 ms step (fmpy, :mod:`fmu.master`)::

    pin  o=====================================o  tip      released from rest, horizontal
      ^  root_torque = -k (phi + 0.3) - c tip_vy
"""

import numpy as np
import pytest

from ancf_core.engine.options import SolverOptions
from ancf_core.engine.stepper import Stepper
from ancf_core.model.build import build_model
from ancf_core.scene import SceneError, load_scene
from fmu_support import PINNED, SCENES, Unpacked, build, rollback_pair
from fmu.standalone import build_standalone_fmu

pytestmark = pytest.mark.fmu

SCENE = SCENES / "pendulum_root_torque.toml"
BATHE = ["solver.integrator='bathe'", "solver.step=5e-4"]
H, STOP = 1e-3, 0.1  # s: 100 input changes
# The Python FMU runs the same C driver on the same generated code; its consistent values and
# outputs come from CasADi's virtual machine, the C's from CasADi's C: measured identical
# (2026-12-25). The bound is issue 31's 1e-8 m.
TIP_SAME = 1e-8  # m


def law(t, y):
    return {"root_torque": -20.0 * (np.arctan2(y["tip_y"], y["tip_x"]) + 0.3) - 2.0 * y["tip_vy"]}


def _loop(path) -> np.ndarray:
    fmu = Unpacked(path)
    try:
        beam = fmu.instance("beam", logging=False)
        beam.initialize()
        out = beam.run(STOP, H, controller=law)
        beam.free()
    finally:
        fmu.close()
    return out


def test_the_bathe_loop_equals_the_python_fmus(tmp_path_factory):
    standalone = build_standalone_fmu(SCENE, tmp_path_factory.mktemp("c") / "bathe.fmu",
                                      overrides=[*PINNED, *BATHE])
    python = build(tmp_path_factory, "bathe", SCENE, [*BATHE, "solver.compiled=true"])
    ours, reference = _loop(standalone), _loop(python)
    for name in ("tip_x", "tip_y"):
        assert np.max(np.abs(ours[name] - reference[name])) < TIP_SAME, name
    assert reference["tip_y"][-1] < -1e-3  # it moved


def test_a_form_a_one_step_integrator_cannot_run_is_refused_naming_the_key(tmp_path):
    out = tmp_path / "refused.fmu"
    with pytest.raises(SceneError, match=r"solver.integrator = 'bathe' integrates the implicit "
                                         r"DAE.*solver.method = 'eliminate'"):
        build_standalone_fmu(SCENE, out, overrides=[*BATHE, "solver.method='eliminate'"])
    assert not out.exists() and not list(tmp_path.iterdir())  # no partial file left


def test_the_generalized_alpha_loop_equals_the_engines(tmp_path):
    """generalized-alpha (fixed step, rho_inf 0.6) in the FMU against the engine's Stepper on
    its compiled library in this process, the same law and steps."""
    overrides = ["solver.integrator='generalized_alpha'", "solver.step=2.5e-4",
                 "solver.compiled=true"]
    path = build_standalone_fmu(SCENE, tmp_path / "alpha.fmu", overrides=[*PINNED, *overrides])
    ours = _loop(path)
    scene = load_scene(SCENE, overrides=[*PINNED, *overrides])
    stepper = Stepper(build_model(scene), SolverOptions.of(scene))
    names = stepper.model.output_names
    tips = [stepper.outputs()[[names.index("tip_x"), names.index("tip_y")]]]
    for _ in range(round(STOP / H)):
        y = dict(zip(names, stepper.outputs()))
        stepper.step(H, [law(None, y)["root_torque"]])
        tips.append(stepper.outputs()[[names.index("tip_x"), names.index("tip_y")]])
    tips = np.array(tips)
    assert stepper.compiled
    assert np.max(np.abs(ours["tip_x"] - tips[:, 0])) < TIP_SAME
    assert np.max(np.abs(ours["tip_y"] - tips[:, 1])) < TIP_SAME


def _sampled_law():
    """``law`` sampled every 5th step and held in between: Bathe steps past the held points and
    is taken back onto its own path at each change (ancf_onestep_rewind)."""
    held = {}

    def sampled(t, y):
        if round(t / H) % 5 == 0:
            held.update(law(t, y))
        return dict(held)
    return sampled


def test_adaptive_bathe_stepping_past_held_points_equals_the_python_fmus(tmp_path_factory):
    adaptive = ["solver.integrator='bathe'"]  # no step: the error-controlled one
    standalone = build_standalone_fmu(SCENE, tmp_path_factory.mktemp("c") / "adaptive.fmu",
                                      overrides=[*PINNED, *adaptive])
    python = build(tmp_path_factory, "adaptive", SCENE, [*adaptive, "solver.compiled=true"])
    runs = []
    for path in (standalone, python):
        fmu = Unpacked(path)
        try:
            beam = fmu.instance("beam", logging=False)
            beam.initialize()
            runs.append(beam.run(STOP, H, controller=_sampled_law()))
            beam.free()
        finally:
            fmu.close()
    ours, reference = runs
    for name in ("tip_x", "tip_y", "pin_fx", "pin_fy"):
        scale = max(1.0, np.max(np.abs(reference[name])))
        assert np.max(np.abs(ours[name] - reference[name])) < TIP_SAME * scale, name
    assert reference["tip_y"][-1] < -1e-3  # it moved


def test_adaptive_bathe_rolls_back_exactly_between_held_points(tmp_path):
    """The state carries the step Bathe plans next (what a restart keeps): a rollback to a
    point Bathe had stepped past repeats the continued run to the last bit, a torque change
    included (tests/fmu/test_onestep_fmu.py asks the same of the Python FMU)."""
    path = build_standalone_fmu(SCENE, tmp_path / "adaptive.fmu",
                                overrides=[*PINNED, "solver.integrator='bathe'"])
    first, again = rollback_pair(path, H, serialise=True)
    for name in first.dtype.names:
        assert np.array_equal(first[name], again[name]), name
    assert np.ptp(first["tip_y"]) > 1e-4  # it moved
