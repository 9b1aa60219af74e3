"""``simulate(scene, model=...)``: a prebuilt model runs with the settings of the scene passed.

The paper's pendulum (Omar & Shabana 2001, section 6), 6 cable elements, over 0.05 s::

    pin  o=====================================o  tip     released from rest, horizontal
"""

import dataclasses

import pytest

from ancf_core.model.build import build_model
from ancf_core.scene import load_scene
from ancf_core.run.simulation import simulate

SHORT = ["solver.t_end=0.05", "beam.element=cable", "beam.elements=6", "outputs.ry_norm_at=[]"]


@pytest.fixture(scope="module")
def base():
    scene = load_scene(None, overrides=SHORT)
    return scene, build_model(scene)


def test_a_prebuilt_model_takes_the_solver_of_the_scene_passed(base):
    scene, model = base
    tight = dataclasses.replace(scene, solver=dataclasses.replace(scene.solver, rtol=1e-9, atol=1e-11))
    loose = simulate(scene, model=model, progress=False)
    fine = simulate(tight, model=model, progress=False)
    assert fine.scene.solver.rtol == 1e-9
    # A tighter rtol must take more steps; with the model's own settings the counts would be equal.
    assert fine.stats["nsteps"] > loose.stats["nsteps"]
    same = simulate(tight, model=build_model(tight), progress=False)
    assert same.stats["nsteps"] == fine.stats["nsteps"]


def test_a_model_of_another_beam_is_refused(base):
    scene, model = base
    other = load_scene(None, overrides=[*SHORT, "beam.elements=4"])
    with pytest.raises(ValueError, match="'beam'"):
        simulate(other, model=model, progress=False)


def test_a_run_that_would_exhaust_memory_is_refused_before_the_build(monkeypatch):
    """2000 interpreted elements (the most a scene may have): dense Newton matrices of about
    4.84 GB (1.05 copies of 8 n^2 bytes, n = 24014 unknowns); refused on an 8 GB machine with the estimate
    and the key to change. 12 elements (7e5 bytes) pass. More than 2000 elements are refused
    when the scene is loaded (tests/unit/test_hostile_scenes.py)."""
    from ancf_core.run import simulation as simulate_module
    from ancf_core.scene.messages import SceneError

    monkeypatch.setattr(simulate_module, "physical_memory", lambda: 8e9)
    huge = load_scene(None, overrides=["beam.elements=2000", "solver.compiled=false"])
    with pytest.raises(SceneError, match=r"beam.elements = 2000.*about 4.84 GB"):
        simulate_module.check_memory(huge)
    simulate_module.check_memory(load_scene(None, overrides=["solver.compiled=false"]))


@pytest.mark.expected_warning("a loose run parts from its check: the horizon warning is tested")
def test_the_check_estimates_the_error_and_finds_where_the_runs_part(caplog):
    """The cable pendulum (6 elements): at the defaults (rtol 1e-5, 0.5 s) the check run at 1e-7
    stays within 1e-5 m (measured 7e-7 m); at rtol = atol = 1e-2 over 1 s (measured: 1.7 mm, past
    1 mm from 0.73 s) the runs part before the end, which is told."""
    from ancf_core.run.check import HORIZON_DISTANCE, check_accuracy

    base = ["beam.element=cable", "beam.elements=6", "outputs.ry_norm_at=[]"]
    scene = load_scene(None, overrides=[*base, "solver.t_end=0.5"])
    good = check_accuracy(scene, simulate(scene, progress=False))
    assert good.horizon is None and good.error_max < 1e-5
    loose = load_scene(None, overrides=[*base, "solver.rtol=1e-2", "solver.atol=1e-2"])
    bad = check_accuracy(loose, simulate(loose, progress=False))
    assert bad.error_max > HORIZON_DISTANCE and 0 < bad.horizon < 1.0
    assert bad.position_error[bad.t < bad.horizon].max() <= HORIZON_DISTANCE
    assert "differ by more than 1 mm" in caplog.text
    assert bad.reference.rtol == pytest.approx(1e-4)


SIGNAL_BASE = ["beam.element=cable", "beam.elements=4", "outputs.ry_norm_at=[]",
               "solver.t_end=0.3", "solver.rtol=1e-8", "solver.atol=1e-10"]


def test_a_constant_signal_is_the_constant_input():
    """[[inputs]] root_torque = 2 N m from t = 0 against the model with the input root_torque
    held at 2 N m: the same equations, so the same motion (measured: equal to the last digit;
    the bound 1e-6 m admits another step sequence, a missing torque is 0.42 m off)."""
    import numpy as np

    from ancf_core.engine.integrate import integrate, output_times
    from ancf_core.run.simulation import evaluate_outputs
    from ancf_core.engine.options import SolverOptions

    signal = load_scene(None, overrides=[*SIGNAL_BASE,
                                         "inputs=[{name='root_torque', t=[0.0], value=[2.0]}]"])
    a = simulate(signal, progress=False)
    held = load_scene(None, overrides=[*SIGNAL_BASE, "fmu.inputs=['root_torque']"])
    model = build_model(held)
    u = model.default_u()
    u[0] = 2.0
    traj = integrate(model, SolverOptions.of(held), output_times(held.solver), u=u,
                     progress=False)
    b = evaluate_outputs(model, traj.t, traj.e, traj.v, u=u)
    assert np.abs(a["tip_x"] - b["tip_x"]).max() < 1e-6
    assert np.abs(a["tip_y"] - b["tip_y"]).max() < 1e-6
    assert np.abs(a["tip_y"]).max() > 1e-2  # the torque moved the beam


def test_a_ramp_signal_matches_fine_steps_of_held_values():
    """A torque ramp 0 -> 3 -> 0 N m over 0.2 s against 2000 steps of 0.1 ms holding its
    midpoint values (error O(h^2) of the hold, measured 1.1e-8 m of a 0.21 m tip motion;
    bound 1e-6 m)."""
    import numpy as np

    from ancf_core.engine.options import SolverOptions
    from ancf_core.engine.stepper import Stepper

    ramp = "inputs=[{name='root_torque', t=[0.0, 0.1, 0.2], value=[0.0, 3.0, 0.0]}]"
    a = simulate(load_scene(None, overrides=[*SIGNAL_BASE, ramp, "solver.t_end=0.2"]),
                 progress=False)
    held = load_scene(None, overrides=[*SIGNAL_BASE, "fmu.inputs=['root_torque']"])
    model = build_model(held)
    stepper = Stepper(model, SolverOptions.of(held))
    h = 1e-4
    for k in range(2000):
        t = (k + 0.5) * h
        stepper.step(h, [np.interp(t, [0.0, 0.1, 0.2], [0.0, 3.0, 0.0])])
    tip = stepper.outputs()[list(model.output_names).index("tip_y")]
    assert abs(a["tip_y"][-1] - tip) < 1e-6


def test_signal_mistakes_are_scene_errors():
    from ancf_core.scene.messages import SceneError

    cases = {
        "inputs=[{name='root_torque', t=[0.0, 0.1], value=[1.0]}]": "1 values for 2 times",
        "inputs=[{name='root_torque', t=[0.2, 0.1], value=[1.0, 2.0]}]": "must be increasing",
        "inputs=[{name='pivot_ax', t=[0.0], value=[1.0]}]": "unknown input",
        "inputs=[{name='root_torqe', t=[0.0], value=[1.0]}]": "did you mean 'root_torque'",
    }
    for override, message in cases.items():
        with pytest.raises(SceneError, match=message):
            load_scene(None, overrides=[override])
    with pytest.raises(SceneError, match="also an FMU input"):
        load_scene(None, overrides=["inputs=[{name='root_torque', t=[0.0], value=[1.0]}]",
                                    "fmu.inputs=['root_torque']"])


def test_a_stop_requested_during_a_run_ends_it_at_the_next_output_as_interrupted():
    """What a signal handler asks for (the run's ``stop`` event, set by
    ancf_core.run.failures.StopSignals), without the KeyboardInterrupt it also raises: the run
    ends after the output at which the stop came and keeps every output before it."""
    import threading

    from ancf_core.engine.integrate import INTERRUPTED, IntegrationError

    scene = load_scene(None, overrides=["beam.elements=4", "solver.t_end=0.1",
                                        "outputs.ry_norm_at=[]", "solver.compiled=false"])
    stop = threading.Event()

    def stop_at_five_hundredths(t, e, v):
        if t >= 0.05 - 1e-12:
            stop.set()

    with pytest.raises(IntegrationError) as err:
        simulate(scene, progress=False, on_output=stop_at_five_hundredths, stop=stop)
    assert err.value.reason == INTERRUPTED
    assert err.value.results["time"][-1] == pytest.approx(0.05)
    # the request belongs to that run: another run (no stop passed) goes to its end
    assert simulate(scene, progress=False)["time"][-1] == pytest.approx(0.1)


UNKNOWN_SCENES = {  # every joint kind and element: pin, clamp, crank + slider; shear, cable
    "pendulum": [], "cable": ["beam.element=cable", "outputs.ry_norm_at=[]"],
    "clamp": "examples/scenes/cantilever_tip_force.toml",
    "slider_crank": "examples/scenes/slider_crank.toml",
}


@pytest.mark.parametrize("name", sorted(UNKNOWN_SCENES))
def test_the_memory_estimate_counts_the_unknowns_of_the_built_dae(name):
    """``unknowns`` counts before any build what the built implicit DAE holds: exactly for
    index1 and ggl, an upper bound for eliminate (its free coordinates)."""
    from pathlib import Path

    from casadi_models.implicit import implicit_dae
    from ancf_core.run.simulation import unknowns

    given = UNKNOWN_SCENES[name]
    if isinstance(given, str):
        scene = load_scene(Path(__file__).resolve().parents[2] / given,
                           overrides=["beam.elements=3"])
    else:
        scene = load_scene(None, overrides=[*given, "beam.elements=3"])
    system = build_model(scene).system
    for method in ("index1", "ggl"):
        assert unknowns(scene, method) == implicit_dae(system, method).size, method
    if all(j.kind in ("pin", "clamp") for j in scene.joints):  # eliminate needs linear joints
        assert implicit_dae(system, "eliminate").size < unknowns(scene, "eliminate")
