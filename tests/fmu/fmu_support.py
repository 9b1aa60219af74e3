"""Shared pieces of the FMU tests: building, an fmpy master for one instance, direct references.

The FMU tests drive FMUs with the project's fmpy master (:mod:`fmu.master`). Each test module
builds its FMUs once (module-scoped fixtures into ``tmp_path_factory``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ancf_core.scene import load_scene
from ancf_core.run.simulation import simulate
from fmu.build import build_fmu
from fmu.master import Instance, Unpacked  # noqa: F401 - the tests' master

REPO = Path(__file__).resolve().parents[2]
SCENES = REPO / "examples" / "scenes"
PENDULUM_6EL = SCENES / "pendulum_6el.toml"
CANTILEVER = SCENES / "cantilever_tip_force.toml"


PINNED = ("solver.rtol=1e-6", "solver.atol=1e-8")
"""The integrator tolerances every measured constant in tests/fmu refers to. Pinned here, so
that a change of the scenes' default tolerances does not silently move what they mean."""


def scene_of(scene=None, overrides=()):
    """The scene as the FMU tests use it: :data:`PINNED` tolerances, then ``overrides``."""
    return load_scene(scene, overrides=[*PINNED, *overrides])


def build(tmp_path_factory, name: str, scene=None, overrides=()) -> Path:
    """Build the FMU of a scene file (None: the embedded pendulum) into a fresh folder."""
    return build_fmu(scene, tmp_path_factory.mktemp(name) / f"{name}.fmu",
                     overrides=[*PINNED, *overrides])


def direct(scene=None, overrides=()):
    """The direct ``simulate()`` run of the same scene (outputs by name)."""
    return simulate(scene_of(scene, overrides), progress=False)


def unit_scales(results, names) -> dict[str, float]:
    """Largest |value| of the direct run per unit: the size of that kind of quantity.

    An output that is zero or conserved (the total energy) carries the integration error of
    the quantities it is computed from, so its tolerance scales with their size, not its own.
    """
    scales: dict[str, float] = {}
    for name in names:
        unit = results.units[name]
        scales[unit] = max(scales.get(unit, 0.0), float(np.max(np.abs(results[name]))))
    return scales


def refused(call, text: str, instance) -> None:
    """``call()`` fails with fmi2Error and ``instance`` (a :class:`fmu.master.Instance`) logged a
    message at fmi2Error holding ``text``: a refusal reaches the master with its reason."""
    import pytest
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import fmi2Error

    with pytest.raises(FMICallException) as failure:
        call()
    assert failure.value.status == fmi2Error, failure.value
    assert any(status == fmi2Error and text in message for status, message in instance.messages), \
        instance.messages



def rollback_pair(path, h: float, serialise: bool = False):
    """(continued, rolled back) outputs of the root-torque FMU at ``path``: 20 ms with the torque
    held at 0.5 N m (a one-step integrator then stands beyond the communication point), a state
    captured, 10 ms with the torque changed to -1 N m after 5 steps; then the state restored (through
    its serialised bytes when ``serialise``) and the same 10 ms again. ``h``: the step (s)."""
    fmu = Unpacked(path)
    try:
        beam = fmu.instance("beam", logging=False)
        beam.initialize()
        beam.run(0.02, h, inputs={"root_torque": 0.5})
        t1, state = beam.t, beam.slave.getFMUstate()
        def law(t, y):
            return {"root_torque": 0.5 if t < t1 + 5 * h else -1.0}
        first = beam.run(t1 + 0.01, h, controller=law)
        restored = (beam.slave.deSerializeFMUstate(beam.slave.serializeFMUstate(state))
                    if serialise else state)
        beam.slave.setFMUstate(restored)
        beam.t = t1
        again = beam.run(t1 + 0.01, h, controller=law)
        beam.slave.freeFMUstate(state)
        beam.free()
    finally:
        fmu.close()
    return first, again
