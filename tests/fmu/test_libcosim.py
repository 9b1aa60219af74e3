"""A real co-simulation engine runs the FMU: libcosim (Open Simulation Platform, C++, through
libcosimpy) couples the beam FMU to a second FMU, a PD controller (``pd_controller_fmu.py``),
and the beam's outputs equal those of an fmpy master loop doing the same coupling.

The 6-element cable pendulum with the controller's torque on its root::

    pin  o=====================================o  tip      released from rest, horizontal
      ^  root_torque = -k (phi - phi_target) - c phi_dot,   phi = atan2(tip_y, tip_x)

libcosim loads pythonfmu FMUs without any preloading: libcosimpy is a Python package, so
libpython is already in the process and the FMU's wrapper finds the interpreter running.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pythonfmu import FmuBuilder

from cosim_masters import DT, OBSERVED, STEPS, fmpy_run
from fmu_support import PENDULUM_6EL, build

pytestmark = pytest.mark.fmu

HERE = Path(__file__).resolve().parent
# max |y_libcosim - y_fmpy| / (largest |y| of its kind). Both masters step the same FMUs with the
# same inputs; libcosim's clock is integer nanoseconds, so times and step sizes differ in the last
# bits, and IDAS's step sequence after each restart follows them: the runs differ by up to the
# integration error. Measured (tip_vx, the worst): 3.7e-7 and, after round-off-level changes of
# the model code on 2026-12-17 (folded reference data, LU instead of QR), 4.1e-6 and 7.6e-6; the
# integration error itself, the fmpy run at the pinned rtol 1e-6 (fmu_support.PINNED) against
# the same coupling at rtol 1e-8, is 1.4e-5 in tip_vx, 1.0e-7 in tip_x, 3.0e-6 in pin_fy. The
# bound is 3.5x that error; any other coupling order (the torque of the tip at t_(k+1) instead of
# t_k) differs by O(1): 1.5 relative in pin_fx.
MASTERS_AGREE = 5e-5


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    beam = build(tmp_path_factory, "beam", PENDULUM_6EL,
                 ["fmu.inputs=['root_torque']", "beam.element=cable", "outputs.ry_norm_at=[]"])
    out = tmp_path_factory.mktemp("controller")
    controller = FmuBuilder.build_FMU(HERE / "pd_controller_fmu.py", dest=out)
    return str(beam), str(controller)


@pytest.fixture(scope="module")
def libcosim_result(fmus, tmp_path_factory):
    pytest.importorskip("libcosimpy", reason="libcosimpy is in the 'test' extra")
    # A separate process: libcosim ends its process on an FMU error. No PYTHONPATH and another
    # working directory: the FMU must run on its bundled code alone.
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    proc = subprocess.run([sys.executable, str(HERE / "cosim_masters.py"), *fmus],
                          capture_output=True, text=True, timeout=300, env=env,
                          cwd=tmp_path_factory.mktemp("libcosim_cwd"))
    assert proc.returncode == 0, proc.stderr[-3000:]
    return {k: np.array(v) for k, v in json.loads(proc.stdout.strip().splitlines()[-1]).items()}


def test_libcosim_runs_the_coupled_fmus_to_the_end(libcosim_result):
    np.testing.assert_allclose(libcosim_result["time"], DT * np.arange(1, STEPS + 1), atol=1e-12)
    # the controller acted: the tip has fallen and swings with the torque's help
    assert libcosim_result["tip_y"][-1] < -0.1


def test_libcosim_and_the_fmpy_master_give_the_same_beam_outputs(fmus, libcosim_result):
    ours = fmpy_run(*fmus)
    for unit_group in (("tip_x", "tip_y"), ("tip_vx", "tip_vy"), ("pin_fx", "pin_fy"),
                       ("energy_total",)):
        scale = max(np.max(np.abs(ours[n])) for n in unit_group)
        for n in unit_group:
            difference = np.max(np.abs(libcosim_result[n] - ours[n][1:]))
            assert difference < MASTERS_AGREE * scale, (n, difference / scale)
    assert set(OBSERVED) <= set(libcosim_result)


LIBCOSIM_BAD_PARAMETER = r"""
import sys
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimSlave import CosimLocalSlave
log_output_level(CosimLogLevel.ERROR)
ex = CosimExecution.from_step_size(10_000_000)
beam = ex.add_local_slave(CosimLocalSlave(sys.argv[1], "beam"))
vb = {v.name.decode(): v.reference for v in ex.slave_variables(beam)}
ex.real_initial_value(beam, vb["E"], -1.0)
ex.simulate_until(50_000_000)
"""


def test_libcosim_gets_fmi2error_with_the_reason_for_a_bad_parameter(fmus, tmp_path):
    """Through libcosim too a bad parameter is fmi2Error (not Fatal) with its reason logged, which
    libcosim prints. libcosim then ends its own process (an uncaught cosim::error in its worker
    thread, its behaviour for any FMU error): the reason is what this checks."""
    pytest.importorskip("libcosimpy", reason="libcosimpy is in the 'test' extra")
    proc = subprocess.run([sys.executable, "-c", LIBCOSIM_BAD_PARAMETER, fmus[0]],
                          capture_output=True, text=True, timeout=300, cwd=tmp_path)
    text = proc.stdout + proc.stderr
    assert "FMI status=error" in text and "FMI status=fatal" not in text, text[-2000:]
    assert "FMU parameter(s) E" in text and "material.E = -1.0" in text
