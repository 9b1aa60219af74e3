"""FMU life cycle through fmpy's FMU2Slave: state get/set and serialisation, several instances in
one process, fmi2Reset, and a bad parameter.

All on the 6-element pendulum of Omar & Shabana (2001)::

    pin  o=====================================o  tip     released from rest, horizontal
       root (0, 0)          L = 1.2 m                     g = 9.81 m/s^2
"""

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Discard, fmi2Error, fmi2Fatal

from fmu_support import PENDULUM_6EL, Unpacked, build, direct, unit_scales

pytestmark = pytest.mark.fmu

H = 0.01  # s, communication step
T1, T2 = 0.1, 0.2  # s: state saved at T1, runs go on to T2
# FMU vs direct simulate(), as in test_fmu_vs_direct.py: measured at most 5.6 rtol x the size
# of the output's kind over 0.3 s (2026-12-14); a factor 25 leaves 4x room.
AGREEMENT = 25.0
STIFFER_E = 1.4e6  # Pa, twice the paper's 0.7e6: a visibly different swing


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    unpacked = Unpacked(build(tmp_path_factory, "pendulum_6el", PENDULUM_6EL))
    yield unpacked
    unpacked.close()


@pytest.fixture
def beam(fmu):
    instance = fmu.instance()
    instance.initialize()
    yield instance
    instance.free()


def same(a, b) -> bool:
    return all(np.array_equal(a[n], b[n]) for n in a.dtype.names)


def test_get_state_step_set_state_step_gives_identical_outputs(beam):
    beam.run(T1, H)
    t1, state = beam.t, beam.slave.getFMUstate()
    first = beam.run(T2, H)
    beam.slave.setFMUstate(state)
    beam.t = t1
    assert beam.get(["tip_x"])[0] == first["tip_x"][0]  # the outputs came back with the state
    again = beam.run(T2, H)
    beam.slave.freeFMUstate(state)
    assert same(first, again)
    assert np.ptp(first["tip_y"]) > 0.05  # it moved between T1 and T2


def test_serialised_state_restores_in_the_same_and_in_another_instance(fmu, beam):
    beam.run(T1, H)
    t1, state = beam.t, beam.slave.getFMUstate()
    data = beam.slave.serializeFMUstate(state)
    beam.slave.freeFMUstate(state)
    assert isinstance(data, bytes) and len(data) > 0
    first = beam.run(T2, H)

    restored = beam.slave.deSerializeFMUstate(data)
    beam.slave.setFMUstate(restored)
    beam.slave.freeFMUstate(restored)
    beam.t = t1
    assert same(first, beam.run(T2, H))

    other = fmu.instance("other")
    try:
        other.initialize()
        state = other.slave.deSerializeFMUstate(data)
        other.slave.setFMUstate(state)
        other.slave.freeFMUstate(state)
        other.t = t1
        assert same(first, other.run(T2, H))
    finally:
        other.free()


def test_two_instances_with_different_E_each_match_their_own_direct_run(fmu):
    """Stepped in turn in one process, each instance keeps its own parameters and state."""
    soft, stiff = fmu.instance("soft"), fmu.instance("stiff")
    try:
        soft.initialize()
        stiff.initialize(E=STIFFER_E)
        rows = {soft.name: [], stiff.name: []}
        for _ in range(int(round(T2 / H))):
            for beam in (soft, stiff):
                rows[beam.name].append(beam.run(beam.t + H, H)[-1])
    finally:
        soft.free()
        stiff.free()
    for name, E in ((soft.name, 0.7e6), (stiff.name, STIFFER_E)):
        d = direct(PENDULUM_6EL, [f"solver.t_end={T2}", f"material.E={E}"])
        run = np.array(rows[name])
        scales = unit_scales(d, d.names[1:])
        for n in d.names[1:]:
            error = np.max(np.abs(run[n] - d[n][1:]))
            assert error < AGREEMENT * d.scene.solver.rtol * scales[d.units[n]], (name, n)
    a, b = np.array(rows[soft.name]), np.array(rows[stiff.name])
    assert np.max(np.abs(a["tip_y"] - b["tip_y"])) > 1e-3  # E made a difference


def test_reset_then_a_new_run_repeats_the_first(fmu):
    beam = fmu.instance()
    try:
        beam.initialize(E=STIFFER_E)
        first = beam.run(T1, H)
        beam.slave.reset()
        # fmi2Reset: back to the state after fmi2Instantiate, parameters at their start values
        assert beam.get(["E"])[0] == 0.7e6
        beam.initialize(E=STIFFER_E)
        assert same(first, beam.run(T1, H))
    finally:
        beam.free()


def test_bad_parameter_fails_initialisation_naming_it_and_the_process_goes_on(fmu):
    bad = fmu.instance("bad")
    with pytest.raises(FMICallException) as failure:
        bad.initialize(E=-1.0)
    # fmi2Error, not Fatal (pythonfmu alone gives Fatal: fmu/status_shim.c, docs/fmu.md "Errors")
    assert failure.value.function == "fmi2ExitInitializationMode"
    assert failure.value.status == fmi2Error
    assert any(status == fmi2Error and "FMU parameter(s) E" in text and "material.E = -1.0" in text
               for status, text in bad.messages), bad.messages
    with pytest.raises(FMICallException) as refused:  # and every step refuses, saying why
        bad.slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=H)
    assert refused.value.status == fmi2Error
    bad.free()  # an instance after fmi2Error can be freed
    good = fmu.instance("good")
    try:
        good.initialize()
        out = good.run(0.05, H)
    finally:
        good.free()
    assert out["tip_y"][-1] < -1e-3  # it falls


def test_a_state_carries_its_parameters_into_another_instance(fmu):
    """A state of an instance with E = 1.4e6 Pa, restored into one initialised with the scene's
    E, continues as the stiffer beam: the model is rebuilt from the state's parameters."""
    stiff, other = fmu.instance("stiff"), fmu.instance("other")
    try:
        stiff.initialize(E=STIFFER_E)
        stiff.run(T1, H)
        t1, state = stiff.t, stiff.slave.getFMUstate()
        data = stiff.slave.serializeFMUstate(state)
        stiff.slave.freeFMUstate(state)
        expected = stiff.run(T2, H)
        other.initialize()
        restored = other.slave.deSerializeFMUstate(data)
        other.slave.setFMUstate(restored)
        other.slave.freeFMUstate(restored)
        other.t = t1
        assert other.get(["E"])[0] == STIFFER_E
        assert same(expected, other.run(T2, H))
    finally:
        stiff.free()
        other.free()


@pytest.mark.parametrize("overrides, start, named", [
    # the default scene has ry_norm outputs, which the cable element cannot produce
    ((), {"element": "cable"}, "element"),
    # a second pin: its reactions are named after its node (pin_6_fx), which re-meshing moves
    (("joints[1].kind=pin", "joints[1].at=tip", "outputs.ry_norm_at=[]"), {"elements": 3},
     None),
])
def test_remeshing_that_would_change_the_outputs_fails_initialisation(
        tmp_path_factory, overrides, start, named):
    unpacked = Unpacked(build(tmp_path_factory, "remesh", PENDULUM_6EL if overrides else None,
                              overrides))
    try:
        bad = unpacked.instance("bad")
        with pytest.raises(FMICallException):
            bad.initialize(**start)
        text = " ".join(message for _, message in bad.messages)
        assert "initialisation failed" in text
        if named:
            assert f"FMU parameter(s) {named}" in text
        else:
            assert "build the FMU from a scene with that mesh" in text
        bad.free()
    finally:
        unpacked.close()


def test_a_step_from_the_wrong_time_is_refused_and_the_instance_goes_on(beam):
    """A doStep from the wrong time is refused with fmi2Error, not fmi2Fatal, the reason logged;
    the state stays where it was."""
    with pytest.raises(FMICallException) as failure:
        beam.slave.doStep(currentCommunicationPoint=0.5, communicationStepSize=H)
    assert failure.value.status == fmi2Error
    assert any(status == 3 and "doStep refused" in text and "= 0.5" in text
               for status, text in beam.messages), beam.messages
    out = beam.run(2 * H, H)  # from t = 0, as if nothing had happened
    assert out["tip_y"][0] == 0.0 and out["tip_y"][-1] < 0.0
