"""The standalone FMU (``ancf fmu build --standalone``) declares what the Python FMU declares,
runs in a Python that has nothing but fmpy, and gives the Python FMU's outputs.

The 6-element pendulum of Omar & Shabana (2001) with a root torque input::

    pin  o=====================================o  tip     released from rest, horizontal
      ^ root_torque
"""

import json
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest
from fmpy import extract, simulate_fmu
from fmpy.validation import validate_fmu

from fmu_support import PENDULUM_6EL, PINNED, build
from fmu.standalone import build_standalone_fmu

pytestmark = pytest.mark.fmu

OVERRIDES = ["fmu.inputs=['root_torque']"]
STOP, H = 0.2, 1e-3
# The same generated residual, Newton matrix and driver, the same calls: measured identical to
# the last bit (2026-12-25). The bounds are issue 31's: 1e-8 m on positions, 1e-6 relative on the
# pin's reaction (the consistent values and outputs are CasADi's C here, its virtual machine in
# the Python FMU, which may round differently).
TIP_SAME = 1e-8  # m
PIN_SAME = 1e-6  # relative to the largest |pin force| of the run
SECOND_E = 1.4e6  # Pa: the second run's Young's modulus (a runtime parameter of the C)

FMPY_ONLY = r"""
import importlib.util, json, sys
import numpy as np
from fmpy import simulate_fmu
absent = [m for m in ("casadi", "scipy", "sksundae", "pythonfmu", "ancf_core")
          if importlib.util.find_spec(m)]
assert not absent, absent
path, stop, h, e = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
signal = np.array([(0.0, 0.0), (0.05, 0.4), (stop, -0.3)],
                  dtype=[("time", float), ("root_torque", float)])
out = {}
for k, start in enumerate(({}, {"E": e})):  # two runs in one process
    r = simulate_fmu(path, stop_time=stop, output_interval=h, input=signal, start_values=start)
    out[str(k)] = {n: r[n].tolist() for n in ("time", "tip_x", "tip_y", "pin_fx", "pin_fy")}
print(json.dumps(out))
"""


def signal():
    return np.array([(0.0, 0.0), (0.05, 0.4), (STOP, -0.3)],
                    dtype=[("time", float), ("root_torque", float)])


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    out = tmp_path_factory.mktemp("standalone")
    standalone = build_standalone_fmu(PENDULUM_6EL, out / "standalone.fmu",
                                      overrides=[*PINNED, *OVERRIDES])
    # the Python FMU compiled (the suite runs "auto" interpreted): the same code as the C's
    python = build(tmp_path_factory, "python", PENDULUM_6EL, [*OVERRIDES, "solver.compiled=true"])
    return standalone, python


@pytest.fixture(scope="module")
def fmpy_only(tmp_path_factory):
    """A virtual environment with fmpy and its dependencies only (no project, no CasADi)."""
    folder = tmp_path_factory.mktemp("fmpy_only") / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(folder)], check=True)
    python = folder / "bin" / "python"
    proc = subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install",
                           "--quiet", "fmpy"], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return python


def _description(path):
    with zipfile.ZipFile(path) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


def _declared(root):
    variables = []
    for sv in root.find("ModelVariables"):
        kind = next(iter(sv))
        variables.append((sv.get("name"), sv.get("valueReference"), sv.get("causality"),
                          sv.get("variability"), sv.get("description"), kind.tag,
                          kind.get("unit"), kind.get("start")))
    structure = [(u.get("index"), u.get("dependencies")) for u in root.find("ModelStructure")
                 .iter("Unknown")]
    units = ET.tostring(root.find("UnitDefinitions"))
    return variables, structure, units


def test_the_model_description_is_the_python_fmus_declared_standalone(fmus):
    standalone, python = map(_description, fmus)
    assert _declared(standalone) == _declared(python)
    cosim = standalone.find("CoSimulation").attrib
    assert cosim["needsExecutionTool"] == "false"
    assert cosim["canGetAndSetFMUstate"] == cosim["canSerializeFMUstate"] == "true"
    assert cosim["canBeInstantiatedOnlyOncePerProcess"] == "false"
    assert validate_fmu(str(fmus[0])) == []


def test_the_licences_and_the_scene_are_shipped(fmus):
    with zipfile.ZipFile(fmus[0]) as z:
        names = z.namelist()
    assert {"documentation/licenses/SUNDIALS.txt", "documentation/licenses/CasADi.txt",
            "documentation/licenses/scikit-sundae/LICENSES_bundled",
            "resources/scene.toml", "binaries/linux64/ancf_beam.so"} <= set(names)
    assert any(n.startswith("binaries/linux64/libsundials_ida") for n in names)


def test_no_shipped_binary_links_libpython_and_all_resolve(fmus, tmp_path):
    folder = Path(extract(str(fmus[0]), str(tmp_path / "x")))
    binaries = sorted((folder / "binaries" / "linux64").iterdir())
    for path in binaries:
        needed = subprocess.run(["readelf", "-d", str(path)], capture_output=True, text=True,
                                check=True).stdout
        assert "NEEDED" in needed and "python" not in needed.lower(), (path.name, needed)
    ldd = subprocess.run(["ldd", str(folder / "binaries" / "linux64" / "ancf_beam.so")],
                         capture_output=True, text=True, check=True, env={"PATH": "/usr/bin:/bin"})
    assert "not found" not in ldd.stdout and "python" not in ldd.stdout.lower(), ldd.stdout
    shipped = [line for line in ldd.stdout.splitlines() if "libsundials" in line]
    assert len(shipped) == 8 and all(str(folder) in line for line in shipped), ldd.stdout


def test_an_fmpy_only_python_runs_it_twice_in_one_process_as_the_python_fmu(fmus, fmpy_only,
                                                                          tmp_path):
    proc = subprocess.run([str(fmpy_only), "-I", "-c", FMPY_ONLY, str(fmus[0]), str(STOP),
                           str(H), str(SECOND_E)], capture_output=True, text=True, timeout=300,
                          cwd=tmp_path, env={"PATH": "/usr/bin:/bin"})
    assert proc.returncode == 0, proc.stderr[-3000:]
    runs = json.loads(proc.stdout.strip().splitlines()[-1])
    for k, start in enumerate(({}, {"E": SECOND_E})):
        ours = runs[str(k)]
        reference = simulate_fmu(str(fmus[1]), stop_time=STOP, output_interval=H,
                                 input=signal(), start_values=start)
        np.testing.assert_allclose(ours["time"], reference["time"], rtol=0, atol=1e-12)
        for name in ("tip_x", "tip_y"):
            assert np.max(np.abs(np.array(ours[name]) - reference[name])) < TIP_SAME, name
        scale = max(np.max(np.abs(reference[n])) for n in ("pin_fx", "pin_fy"))
        for name in ("pin_fx", "pin_fy"):
            assert np.max(np.abs(np.array(ours[name]) - reference[name])) < PIN_SAME * scale
    # the second run is another beam: the parameter reached the C
    assert abs(runs["0"]["tip_y"][-1] - runs["1"]["tip_y"][-1]) > 1e-4
