"""The Python FMU's stepping callbacks import nothing, so they run without the bundle swap.

``ancf_beam_bundle.bundle_in_use`` puts the FMU's ~50 bundled modules into ``sys.modules`` for
a callback and takes them out afterwards, so that an ``import`` inside bundled code finds the
bundle and not the host's copy. It cost about a third of a held 1 ms step (docs/fmu.md), so
``do_step`` and the outputs' refresh go without it; that is right only while nothing they run
imports one of the bundled packages. Outside a swap those packages are not in the host's
``sys.modules``, so any such import goes through ``sys.meta_path``, where a recorder sees it::

    host: fmpy master  --doStep/getReal/setReal-->  FMU (2 cable elements, root torque)
          sys.meta_path[0] = recorder of imports of ancf_core.*, casadi_models.*

Both engines, since their input changes take different paths: adaptive Bathe (made consistent
in place) and IDA (a restart from the KKT system); a torque of 1e9 N m makes a step fail
(fmi2Discard) so that the failure path runs too.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from fmu_support import SCENES, build

pytestmark = pytest.mark.fmu

SCENE = SCENES / "pendulum_root_torque.toml"
# max_steps: the step with 1e9 N m then fails within 500 steps, in 0.1 s; uncapped it shrinks
# its steps for 30 s before giving up
OVERRIDES = ["beam.elements=2", "solver.t_end=0.05", "solver.max_steps=500"]

HOST = r"""
import json, sys
from fmu.master import Unpacked
from fmpy.fmi1 import FMICallException

seen = []


class Recorder:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("ancf_core", "casadi_models"):
            seen.append(name)
        return None


fmu = Unpacked(sys.argv[1])
beam = fmu.instance("b", logging=False)
beam.initialize()
sys.meta_path.insert(0, Recorder())
beam.run(0.02, 1e-3, controller=lambda t, y: {"root_torque": -10.0 * y["tip_vy"]})
beam.set(root_torque=1e9)
try:
    beam.slave.doStep(currentCommunicationPoint=beam.t, communicationStepSize=1e-3)
    failed = False
except FMICallException:
    failed = True
y = beam.get(["tip_x", "tip_y"])
sys.meta_path.pop(0)
beam.free()
fmu.close()
print(json.dumps({"seen": seen, "failed": failed, "host": [k for k in sys.modules
                                                           if k.startswith("ancf_core")]}))
"""


@pytest.fixture(scope="module", params=["bathe", "ida"])
def fmu_path(request, tmp_path_factory):
    integrator = [] if request.param == "bathe" else ["solver.integrator='ida'"]
    return build(tmp_path_factory, f"torque_{request.param}", SCENE, [*OVERRIDES, *integrator])


def test_stepping_and_reading_outputs_import_nothing_of_the_bundle(fmu_path):
    """A loop of doStep, setReal and getReal with a changing torque, then a failing step: no
    import of a bundled package is attempted, and the host's ``sys.modules`` has none left."""
    done = subprocess.run([sys.executable, "-c", HOST, str(fmu_path)], capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    result = json.loads(done.stdout.strip().splitlines()[-1])
    assert result["seen"] == []
    assert result["failed"]  # the failure path ran (fmi2Discard)
    assert result["host"] == []
