"""The standalone FMU's life cycle in C: parameters checked as the Python FMU checks them
(fmi2Error, the reason logged), structural parameters refused with the build that takes them,
tolerances chosen from ``accuracy`` as the engine chooses them, exact rollback through
get/set/serialised states, fmi2Reset, and instances that share nothing.

    pin  o=====================================o  tip     6 elements, released from rest
      ^  root_torque (input)                   ^ tip_force_y (input)
"""

import dataclasses
import re

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Discard, fmi2Error

from ancf_core.engine.options import SolverOptions
from fmu_support import PENDULUM_6EL, Unpacked, refused as _refused
from ancf_core.scene import load_scene
from fmu.standalone import build_standalone_fmu

pytestmark = pytest.mark.fmu

INPUTS = ["fmu.inputs=['root_torque', 'tip_force_y']"]  # tolerances left to solver.accuracy
IDA = ["solver.integrator='ida'"]  # the main FMU's; the small one's is the accuracy's choice
SMALL = [*INPUTS, "beam.elements=2", "solver.max_steps=50"]
FIXED = [*INPUTS, "beam.elements=2", "solver.integrator='bathe'", "solver.step=1e-3"]
H = 1e-3  # s
INTEGRATOR = re.compile(r"integrator (\w+): rtol = (\S+), atol = (\S+), atol_v = (\S+), "
                        r"max_order = (\d+)")


def law(t, y):
    """A PD law on the tip angle and a damper on the tip: the inputs change at every step (of
    the state only, not of the master's clock)."""
    return {"root_torque": -5.0 * (np.arctan2(y["tip_y"], y["tip_x"]) + 0.3) - y["tip_vy"],
            "tip_force_y": -2.0 * y["tip_vy"]}


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    path = build_standalone_fmu(PENDULUM_6EL, tmp_path_factory.mktemp("c") / "beam.fmu",
                                overrides=[*INPUTS, *IDA])
    unpacked = Unpacked(path)
    yield unpacked
    unpacked.close()


def test_a_bad_parameter_is_fmi2error_with_the_python_fmus_reason(fmu):
    bad = fmu.instance("bad", logging=False)  # errors reach the master without debug logging
    _refused(lambda: bad.initialize(E=-1.0), "initialisation failed (FMU parameter(s) E): "
             "  - material.E = -1.0: must lie in (0, 1e+15] Pa", bad)
    _refused(lambda: bad.slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=H),
             "doStep refused: initialisation failed", bad)
    bad.free()
    good = fmu.instance("good")
    good.initialize()
    assert good.run(2 * H, H)["tip_y"][-1] < 0.0  # the process goes on
    good.free()


def test_structural_parameters_are_refused_naming_the_build_that_takes_them(fmu):
    bad = fmu.instance("structural")
    _refused(lambda: bad.initialize(length=1.3, elements=0),
             "FMU parameter(s) length, elements)", bad)
    text = [m for s, m in bad.messages if s == fmi2Error][0]
    assert "beam.length = 1.3: shapes the compiled code" in text
    assert "--standalone --set beam.length=1.3" in text
    assert "beam.elements = 0: must be >= 1" in text  # the schema's range first
    bad.free()


def test_sets_the_fmi_standard_forbids_are_errors_and_nothing_is_set(fmu):
    beam = fmu.instance("sets", logging=False)
    beam.initialize()
    _refused(lambda: beam.set(tip_x=1.0), "tip_x is an output: it cannot be set", beam)
    _refused(lambda: beam.set(root_torque=float("nan")), "root_torque = nan: not a finite", beam)
    _refused(lambda: beam.set(E=2e6), "E is a fixed parameter: it can only be set before "
             "initialisation ends (now: stepping)", beam)
    assert beam.get(["E", "root_torque"]).tolist() == [load_scene(PENDULUM_6EL).material.E, 0.0]
    beam.free()


@pytest.fixture(scope="module")
def fixed(tmp_path_factory):
    """A standalone FMU (2 elements) with Bathe at a fixed step: the velocities' tolerance
    follows the step (accuracy.BATHE_VELOCITY_STEPS)."""
    path = build_standalone_fmu(PENDULUM_6EL, tmp_path_factory.mktemp("fixed") / "fixed.fmu",
                                overrides=FIXED)
    unpacked = Unpacked(path)
    yield unpacked
    unpacked.close()


@pytest.mark.parametrize("which", ["fmu", "small", "fixed"])
@pytest.mark.parametrize("start", [{}, {"accuracy": 1e-3}, {"accuracy": 1e-3, "E": 3e7},
                                   {"accuracy": 1e-6, "rtol": 1e-6}, {"atol": 1e-9}])
def test_the_tolerances_are_those_the_engine_chooses_for_the_parameters(which, start, request):
    """IDA's mapping (the main FMU), the accuracy's own choice of integrator (the small one,
    with inputs: adaptive Bathe's mapping) and Bathe at a fixed step (IDA's mapping, the
    velocities at atol / (10 h)), the integrator kept from the build as the Python FMU keeps
    it, whatever the parameters would choose."""
    beam = request.getfixturevalue(which).instance("tolerances")
    beam.initialize(**start)
    logged = [INTEGRATOR.search(m) for _, m in beam.messages]
    integrator, rtol, atol, atol_v, order = [m for m in logged if m][-1].groups()
    beam.free()
    built = load_scene(PENDULUM_6EL, overrides={"fmu": [*INPUTS, *IDA], "small": SMALL,
                                                "fixed": FIXED}[which])
    solver = dataclasses.replace(built.solver, **{k: v for k, v in start.items()
                                                  if k in ("accuracy", "rtol", "atol")})
    material = dataclasses.replace(built.material, E=start.get("E", built.material.E))
    expected = SolverOptions.of(dataclasses.replace(built, solver=solver, material=material),
                                integrator=SolverOptions.of(built).integrator)
    assert (integrator, float(rtol), float(atol), float(atol_v), int(order)) == (
        expected.integrator, expected.rtol, expected.atol, expected.atol_v, expected.max_order)


def test_rollback_through_states_and_serialised_states_is_exact(fmu):
    beam = fmu.instance("rollback")
    beam.initialize()
    beam.run(0.02, H, controller=law)
    state = beam.slave.getFMUstate()
    ahead = beam.run(0.04, H, controller=law)
    beam.slave.setFMUstate(state)
    beam.t = 0.02
    again = beam.run(0.04, H, controller=law)
    other = fmu.instance("other")
    other.initialize(E=2e6)  # another beam, then this one's state
    other.slave.setFMUstate(other.slave.deSerializeFMUstate(beam.slave.serializeFMUstate(state)))
    other.t = 0.02
    moved = other.run(0.04, H, controller=law)
    # a state is a restart point: the same steps after it (the master's own clock, a sum of
    # steps, differs in the last bit from the restored 0.02; the FMU steps by the same h)
    for name in ahead.dtype.names[1:]:
        assert np.array_equal(ahead[name], again[name]), name
        assert np.array_equal(ahead[name], moved[name]), name
    beam.slave.freeFMUstate(state)
    beam.free()
    other.free()


def test_reset_and_interleaved_instances_reproduce_a_lone_run(fmu):
    lone = fmu.instance("lone")
    lone.initialize(E=2e6)
    reference = lone.run(0.02, H, controller=law)
    lone.slave.reset()
    lone.initialize(E=2e6)
    after_reset = lone.run(0.02, H, controller=law)
    a, b = fmu.instance("a"), fmu.instance("b")
    a.initialize(E=2e6)
    b.initialize()
    rows_a, rows_b = [], []
    for k in range(20):  # one step each in turn
        rows_a.append(a.run((k + 1) * H, H, controller=law)[-1])
        rows_b.append(b.run((k + 1) * H, H, controller=law)[-1])
    for name in reference.dtype.names:
        assert np.array_equal(after_reset[name], reference[name]), name
        assert np.array_equal([r[name] for r in rows_a], reference[name][1:]), name
    assert abs(rows_b[-1]["tip_y"] - rows_a[-1]["tip_y"]) > 1e-6  # b is another beam
    for instance in (lone, a, b):
        instance.free()


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """Another standalone FMU (2 elements) whose integrator (the accuracy's choice) may take 50
    steps per doStep."""
    path = build_standalone_fmu(PENDULUM_6EL, tmp_path_factory.mktemp("small") / "small.fmu",
                                overrides=SMALL)
    unpacked = Unpacked(path)
    yield unpacked
    unpacked.close()


def test_a_failed_step_is_discard_naming_the_call_and_a_shorter_one_goes_on(small):
    beam = small.instance("discard", logging=False)
    beam.initialize()
    with pytest.raises(FMICallException) as failure:  # 0.5 s: more than 50 steps
        beam.slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.5)
    assert failure.value.status == fmi2Discard
    driver = "ida" if SolverOptions.of(load_scene(PENDULUM_6EL, overrides=SMALL)).integrator \
        == "ida" else "onestep"
    assert any(status == fmi2Discard and "IDA_TOO_MUCH_WORK (flag -1 of ancf_"
               f"{driver}_solve)" in m for status, m in beam.messages), beam.messages
    out = beam.run(0.01, H)  # from t = 0, where it stayed
    assert out["tip_y"][-1] < 0.0
    beam.free()


def test_two_standalone_fmus_in_one_process_keep_to_their_own_code(fmu, small):
    """Each library binds its own symbols (hidden, -Bsymbolic): stepped in turn, each gives
    its lone run."""
    lone = {}
    for name, unpacked in (("six", fmu), ("two", small)):
        beam = unpacked.instance(name)
        beam.initialize()
        lone[name] = beam.run(0.01, H, controller=law)
        beam.free()
    six, two = fmu.instance("six"), small.instance("two")
    six.initialize()
    two.initialize()
    for k in range(10):
        six_row = six.run((k + 1) * H, H, controller=law)[-1]
        two_row = two.run((k + 1) * H, H, controller=law)[-1]
        assert six_row["tip_y"] == lone["six"]["tip_y"][k + 1]
        assert two_row["tip_y"] == lone["two"]["tip_y"][k + 1]
    assert lone["six"]["tip_y"][-1] != lone["two"]["tip_y"][-1]
    six.free()
    two.free()
