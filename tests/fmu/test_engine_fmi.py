"""The FMU as a co-simulation component: its engine keeps IDA's memory between steps, its statuses
are FMI's (fmi2Error with the reason logged, never Fatal), its outputs feed through from the
inputs set since the last step, its rollback is exact, and 1 ms steps keep the direct run's
accuracy.

    pin  o=====================================o  tip     6 elements, released from rest;
      ^  root_torque (input)                              the default pendulum for accuracy
"""

import json

import numpy as np
import pytest

from ancf_core.engine.options import SolverOptions
from ancf_core.model.build import build_model
from ancf_core.run.simulation import simulate
from ancf_core.engine.stepper import Stepper
from fmu_support import PENDULUM_6EL, Unpacked, build, refused as _refused, scene_of

pytestmark = pytest.mark.fmu

INPUTS = ["fmu.inputs=['root_torque', 'tip_force_y']"]
H = 1e-3  # s
TORQUE = 3.0  # N m
KICK = 30.0  # N at the tip: its reaction at the pin is instantaneous through the consistent
# mass matrix (+0.0138 N of 1.26 N at t = 0, measured). A root torque's is zero for the shear
# element: it acts on the root's r_y, which M does not couple with any position (int y dA = 0)


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    unpacked = Unpacked(build(tmp_path_factory, "torque", PENDULUM_6EL, INPUTS))
    yield unpacked
    unpacked.close()


@pytest.fixture
def quiet(fmu):
    """An instance without debug logging: errors must reach the master anyway."""
    instance = fmu.instance("quiet", logging=False)
    instance.initialize()
    yield instance
    instance.free()


def test_set_on_an_output_is_an_error_and_the_instance_goes_on(quiet):
    _refused(lambda: quiet.set(tip_x=1.0), "tip_x is an output", quiet)
    out = quiet.run(2 * H, H)
    assert out["tip_y"][-1] < 0.0  # it falls, nothing was set


def test_set_on_a_fixed_parameter_after_initialisation_is_an_error(quiet):
    _refused(lambda: quiet.set(E=2e6), "E is a fixed parameter", quiet)


def test_a_non_finite_input_is_an_error(quiet):
    _refused(lambda: quiet.set(root_torque=float("nan")), "not a finite number", quiet)


def test_do_step_after_terminate_is_an_error_and_free_works(fmu):
    instance = fmu.instance("done", logging=False)
    instance.initialize()
    instance.run(H, H)
    instance.slave.terminate()
    _refused(lambda: instance.slave.doStep(currentCommunicationPoint=H, communicationStepSize=H),
             "terminated", instance)
    instance.slave.freeInstance()


def test_a_hundred_steps_with_constant_inputs_start_the_integrator_once(fmu):
    instance = fmu.instance("count")  # debug logging on: the restarts are logged
    instance.initialize(root_torque=TORQUE)
    instance.run(100 * H, H)
    restarts = [m for _, m in instance.messages if "integrator (re)started" in m]
    instance.set(root_torque=-TORQUE)  # an input change restarts it once more
    instance.run(110 * H, H)
    again = [m for _, m in instance.messages if "integrator (re)started" in m]
    instance.free()
    assert len(restarts) == 1 and len(again) == 2, again


def test_outputs_feed_through_from_the_inputs_at_t0_and_between_steps(fmu):
    """The pin reaction is algebraic in the tip force: it shows the force set in initialisation
    mode at t = 0 and a force set between steps before the next step."""
    model = build_model(scene_of(PENDULUM_6EL, INPUTS))
    stepper = Stepper(model, SolverOptions.of(model.scene))
    names = list(model.output_names)

    order = [d.name for d in model.inputs]

    def values(force):
        return [{"root_torque": 0.0, "tip_force_y": force}[n] for n in order]

    def reaction(force):
        stepper.set_inputs(values(force))
        return stepper.outputs()[names.index("pin_fy")]

    instance = fmu.instance("feed", logging=False)
    instance.slave.setupExperiment(startTime=0.0)
    instance.slave.enterInitializationMode()
    instance.set(tip_force_y=KICK)
    at_init = instance.get(["pin_fy"])[0]
    instance.slave.exitInitializationMode()
    assert at_init == pytest.approx(reaction(KICK), rel=1e-12)
    assert at_init != pytest.approx(reaction(0.0), rel=1e-3)
    instance.run(5 * H, H)
    stepper.set_inputs(values(KICK))
    for _ in range(5):
        stepper.step(H)  # the same steps as the FMU's
    before = instance.get(["pin_fy"])[0]
    instance.set(tip_force_y=-KICK)
    after = instance.get(["pin_fy"])[0]
    instance.free()
    assert before == pytest.approx(reaction(KICK), rel=1e-9)
    assert after == pytest.approx(reaction(-KICK), rel=1e-9)
    assert after != pytest.approx(before, rel=1e-3)


def test_model_description_declares_what_feeds_through(fmu):
    deps = {u.variable.name: [d.name for d in (u.dependencies or [])] for u in fmu.md.outputs}
    assert sorted(deps["pin_fy"]) == ["root_torque", "tip_force_y"]
    assert deps["tip_x"] == [] and deps["energy_total"] == []
    assert set(deps) == {v.name for v in fmu.md.modelVariables if v.causality == "output"}


def test_rollback_and_serialised_state_repeat_the_run_bit_for_bit(fmu):
    """A state capture is a restart point of the persistent engine, on both paths."""
    a = fmu.instance("a", logging=False)
    a.initialize(root_torque=TORQUE)
    a.run(20 * H, H)
    state = a.slave.getFMUstate()
    data = a.slave.serializeFMUstate(state)
    first = a.run(40 * H, H)
    a.slave.setFMUstate(state)
    a.t = 20 * H
    again = a.run(40 * H, H)
    a.slave.freeFMUstate(state)
    b = fmu.instance("b", logging=False)
    b.initialize()
    restored = b.slave.deSerializeFMUstate(data)
    b.slave.setFMUstate(restored)
    b.slave.freeFMUstate(restored)
    b.t = 20 * H
    elsewhere = b.run(40 * H, H)
    a.free()
    b.free()
    np.testing.assert_allclose(again["time"], first["time"], rtol=1e-12)  # the master's sums
    for name in first.dtype.names[1:]:
        np.testing.assert_array_equal(again[name], first[name])
        np.testing.assert_array_equal(elsewhere[name], first[name])


# The targets at 1 ms with the FMU's default settings (the scene's rtol 1e-5, atol
# 1e-7): tip within 1e-6 m and the pin force within 2e-4 m g of a run at rtol 1e-10; measured
# over 1 s of the default pendulum 1.5e-7 m and 1.4e-4 m g (benchmarks/fmu_overhead.py). Here
# over 0.3 s, where both are smaller.
TIP_TARGET = 1e-6  # m
PIN_TARGET = 2e-4  # m g


def test_one_millisecond_steps_keep_the_direct_runs_accuracy(tmp_path_factory):
    overrides = ["solver.t_end=0.3", "solver.dt_out=0.001"]
    path = build(tmp_path_factory, "pendulum", None, [])
    reference = simulate(scene_of(None, [*overrides, "solver.rtol=1e-10", "solver.atol=1e-12"]),
                         progress=False)
    scene = scene_of(None, overrides)
    weight = (scene.material.rho * scene.beam.width * scene.beam.height * scene.beam.length
              * scene.gravity.g)
    unpacked = Unpacked(path)
    try:
        beam = unpacked.instance("beam", logging=False)
        beam.initialize(rtol=1e-5, atol=1e-7)  # the default scene's settings
        out = beam.run(0.3, H)
        beam.free()
    finally:
        unpacked.close()
    tip = np.hypot(out["tip_x"] - reference["tip_x"], out["tip_y"] - reference["tip_y"])
    pin = np.hypot(out["pin_fx"] - reference["pin_fx"], out["pin_fy"] - reference["pin_fy"])
    assert tip.max() < TIP_TARGET, tip.max()
    assert pin.max() / weight < PIN_TARGET, pin.max() / weight


HOST_WITHOUT_CASADI = r"""
import sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name == "casadi" or name.startswith("casadi."):
            raise ModuleNotFoundError("No module named 'casadi'", name="casadi")
sys.meta_path.insert(0, Block())
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
md = read_model_description(sys.argv[1])
messages = []
callbacks = fmi2CallbackFunctions()
callbacks.logger = fmi2CallbackLoggerTYPE(lambda env, name, status, cat, msg: messages.append(msg.decode()))
slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(sys.argv[1]), instanceName="b",
                  modelIdentifier=md.coSimulation.modelIdentifier)
try:
    slave.instantiate(callbacks=callbacks, loggingOn=False)
except Exception:
    pass
print("\n".join(messages))
"""


def test_a_host_without_a_required_package_is_told_which_and_how_to_install_it(fmu):
    """One logged error, without debug logging, naming the package and the pip command."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", HOST_WITHOUT_CASADI, str(fmu.path)],
                         capture_output=True, text=True, timeout=120)
    assert "needs the package 'casadi'" in out.stdout, (out.stdout, out.stderr)
    assert "-m pip install -r" in out.stdout and "requirements.txt" in out.stdout


@pytest.mark.expected_warning("the shipped cantilevers' shear elements are slender: the locking warning is right")
def test_load_values_are_parameters_that_act_like_the_scene_key(tmp_path_factory):
    """``load0_fy`` of the cantilever's tip force, set before initialisation, gives the run of
    the scene with that load (a runtime number of the model: nothing is rebuilt differently)."""
    from fmu_support import CANTILEVER

    overrides = ["solver.t_end=0.005", "solver.dt_out=0.001"]
    unpacked = Unpacked(build(tmp_path_factory, "cantilever", CANTILEVER, overrides))
    try:
        names = {v.name: v for v in unpacked.md.modelVariables}
        assert names["load0_fy"].unit == "N" and names["load0_fy"].causality == "parameter"
        beam = unpacked.instance("beam", logging=False)
        beam.initialize(load0_fy=-350.0)
        out = beam.run(0.005, 0.001)
        beam.free()
    finally:
        unpacked.close()
    direct = simulate(scene_of(CANTILEVER, [*overrides, "loads[0].value=[0.0, -350.0]"]),
                      progress=False)
    # the same model and steps but the restarts' round-off: rtol-level agreement (1e-6)
    np.testing.assert_allclose(out["tip_y"], direct["tip_y"], rtol=1e-5, atol=1e-10)


HOST_WITH_ITS_OWN_ANCF = r"""
import json, sys
import ancf_core.scene as host_scene  # the host's own copy of the project
from fmu.master import Unpacked
fmu = Unpacked(sys.argv[1])
beam = fmu.instance("b", logging=False)
beam.initialize()
out = beam.run(0.005, 0.001)
same = sys.modules["ancf_core.scene"] is host_scene
bundled = [k for k in sys.modules if k.startswith("ancf_core.engine.stepper")]
beam.free()
fmu.close()
print(json.dumps({"tip_y": float(out["tip_y"][-1]), "host_kept": same, "stepper_leaked": bundled}))
"""


def test_the_bundle_runs_beside_the_hosts_own_copy_and_leaves_it_in_place(fmu):
    """Between callbacks the host's ``sys.modules`` holds its own ancf_core, not the bundle's
    (the bundle is put in place only while a callback runs, nested callbacks included)."""
    import json
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-c", HOST_WITH_ITS_OWN_ANCF, str(fmu.path)],
                          capture_output=True, text=True, timeout=300)
    result = json.loads(done.stdout.strip().splitlines()[-1])
    assert result["tip_y"] < 0.0 and result["host_kept"]
    assert result["stepper_leaked"] == []  # the host never imported it; the bundle's went back
