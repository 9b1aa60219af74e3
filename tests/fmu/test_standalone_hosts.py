"""Hosts that are not fmpy run the standalone FMU: a plain C program (``c_host.c``) with no
Python anywhere in its environment, and libcosim coupling it to a PD controller FMU as
``test_libcosim.py`` couples the Python FMU; ``ancf fmu build --standalone`` builds it.

    pin  o=====================================o  tip      released from rest, horizontal
      ^  root_torque = -k (phi - phi_target) - c phi_dot   (libcosim's coupling)
"""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from pythonfmu import FmuBuilder

from cosim_masters import DT, OBSERVED, STEPS, fmpy_run
from fmu_support import PENDULUM_6EL, PINNED, Unpacked
from fmu.standalone import build_standalone_fmu

pytestmark = pytest.mark.fmu

HERE = Path(__file__).resolve().parent
C_STEPS, C_H = 20, 0.01
# The same library and calls under both hosts (fmpy through fmu.master: constant steps, as the C
# host; simulate_fmu's steps differ in their last bits, and IDA's landings follow them):
# measured identical (2026-12-25).
SAME = 1e-12  # m
# libcosim's clock is integer nanoseconds: its step sizes differ from fmpy's in the last bits,
# and IDA's steps after each restart follow them (test_libcosim.MASTERS_AGREE, measured 7.6e-6
# there for the Python FMU); the standalone FMU runs the same integrator on the same code.
MASTERS_AGREE = 5e-5
CABLE = ["fmu.inputs=['root_torque']", "beam.element=cable", "outputs.ry_norm_at=[]"]


@pytest.fixture(scope="module")
def beam(tmp_path_factory):
    return build_standalone_fmu(PENDULUM_6EL, tmp_path_factory.mktemp("c") / "beam.fmu",
                                overrides=[*PINNED, *CABLE])


def test_a_c_host_without_python_runs_it_as_fmpy_does(beam, tmp_path):
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler to build the C host")
    exe = tmp_path / "c_host"
    subprocess.run([cc, "-O1", "-o", str(exe), str(HERE / "c_host.c"), "-ldl"], check=True)
    folder = Path(extract(str(beam), str(tmp_path / "fmu")))
    md = read_model_description(str(beam))
    vr = {v.name: v.valueReference for v in md.modelVariables}["tip_y"]
    library = folder / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    env = {"PATH": "/usr/bin:/bin"}  # no PYTHONHOME, PYTHONPATH, LD_PRELOAD, LD_LIBRARY_PATH
    proc = subprocess.run([str(exe), str(library), (folder / "resources").as_uri(), md.guid,
                           str(C_STEPS), str(C_H), str(vr)], capture_output=True, text=True,
                          timeout=120, env=env, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    values = np.array([[float(v) for v in line.split()] for line in proc.stdout.splitlines()])
    fmpy_host = Unpacked(beam)
    try:
        instance = fmpy_host.instance("beam")
        instance.initialize()
        reference = instance.run(C_STEPS * C_H, C_H)
        instance.free()
    finally:
        fmpy_host.close()
    assert np.max(np.abs(values[:, 1] - reference["tip_y"][1:])) < SAME
    assert values[-1, 1] < -1e-3  # the tip falls


def test_libcosim_runs_it_coupled_as_the_fmpy_master(beam, tmp_path):
    pytest.importorskip("libcosimpy", reason="libcosimpy is in the 'test' extra")
    controller = FmuBuilder.build_FMU(HERE / "pd_controller_fmu.py", dest=tmp_path)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    proc = subprocess.run([sys.executable, str(HERE / "cosim_masters.py"), str(beam),
                           str(controller)], capture_output=True, text=True, timeout=300,
                          env=env, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    ours = {k: np.array(v) for k, v in json.loads(proc.stdout.strip().splitlines()[-1]).items()}
    np.testing.assert_allclose(ours["time"], DT * np.arange(1, STEPS + 1), atol=1e-12)
    reference = fmpy_run(str(beam), str(controller))
    for group in (("tip_x", "tip_y"), ("tip_vx", "tip_vy"), ("pin_fx", "pin_fy"),
                  ("energy_total",)):
        scale = max(np.max(np.abs(reference[n])) for n in group)
        for n in group:
            assert np.max(np.abs(ours[n] - reference[n][1:])) < MASTERS_AGREE * scale, n
    assert set(OBSERVED) <= set(ours) and ours["tip_y"][-1] < -0.1


def test_the_command_line_builds_it(tmp_path, capsys):
    from ancf_core.cli import main

    out = tmp_path / "cli.fmu"
    assert main(["fmu", "build", "--standalone", "--set", "beam.elements=2", "--out",
                 str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    md = read_model_description(str(out))
    assert md.coSimulation.needsExecutionTool is False
    assert {v.name: v.start for v in md.modelVariables}["elements"] == "2"
