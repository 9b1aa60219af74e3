"""A non-Python host runs the FMU as docs/fmu.md says: ``c_host.c``, a plain C program, loads the
FMU's library, instantiates and steps it. It needs libpython preloaded (the FMU's library does
not link it), PYTHONHOME (the interpreter's prefix) and PYTHONPATH (where casadi, numpy, scipy,
tqdm and scikit-sundae are); then its outputs are those of the same FMU under fmpy.

The 6-element pendulum of Omar & Shabana (2001), tip_y over the first steps::

    pin  o=====================================o  tip     released from rest, horizontal
"""

import os
import shutil
import site
import subprocess
import sys
import sysconfig
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu

from fmu_support import PENDULUM_6EL, build

pytestmark = pytest.mark.fmu

HERE = Path(__file__).resolve().parent
STEPS, H = 3, 0.01
# Same library, same inputs, same calls: the C host and fmpy differ only in how the time is
# accumulated (k h here, fmpy's own sum); measured difference 0 (2026-12-14).
SAME = 1e-12  # m


def libpython() -> Path | None:
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return None
    path = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("INSTSONAME")
    return path if path.exists() else None


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler to build the C host")
    if libpython() is None:
        pytest.skip("this Python has no shared libpython to preload")
    out = tmp_path_factory.mktemp("c_host")
    exe = out / "c_host"
    subprocess.run([cc, "-O1", "-o", str(exe), str(HERE / "c_host.c"), "-ldl"], check=True)
    fmu = build(tmp_path_factory, "pendulum_6el", PENDULUM_6EL)
    folder = Path(extract(str(fmu)))
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}["tip_y"]
    library = folder / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    args = [str(exe), str(library), (folder / "resources").as_uri(), md.guid, str(STEPS),
            str(H), str(vr)]
    yield fmu, args
    shutil.rmtree(folder, ignore_errors=True)


def environment(preload: bool) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "LD_PRELOAD")}
    env["PYTHONHOME"] = sys.base_prefix
    env["PYTHONPATH"] = os.pathsep.join(site.getsitepackages())
    if preload:
        env["LD_PRELOAD"] = str(libpython())
    return env


def test_c_host_with_libpython_preloaded_runs_the_fmu_like_fmpy(host):
    fmu, args = host
    proc = subprocess.run(args, capture_output=True, text=True, timeout=120,
                          env=environment(preload=True))
    assert proc.returncode == 0, proc.stderr[-2000:]
    values = np.array([[float(v) for v in line.split()] for line in proc.stdout.splitlines()])
    reference = simulate_fmu(str(fmu), stop_time=STEPS * H, output_interval=H)
    np.testing.assert_allclose(values[:, 0], H * np.arange(1, STEPS + 1), atol=1e-15)
    assert np.max(np.abs(values[:, 1] - np.asarray(reference["tip_y"])[1:])) < SAME
    assert values[-1, 1] < -1e-3  # the tip falls


def test_c_host_without_libpython_cannot_load_the_library(host):
    _, args = host
    proc = subprocess.run(args, capture_output=True, text=True, timeout=60,
                          env=environment(preload=False))
    assert proc.returncode != 0
    assert "undefined symbol" in proc.stderr and "Py" in proc.stderr
