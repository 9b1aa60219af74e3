"""The FMU runs its model as compiled C (``solver.compiled = "auto"``): built where a C compiler is,
it ships the engine's and the outputs' libraries, so an instantiation on a machine of the same
platform and versions compiles nothing; an FMU built without them compiles them into the cache at
its first instantiation and loads them later. The outputs are those of the interpreted FMU.

The rest of tests/fmu runs interpreted (tests/conftest.py sets ``ANCF_DISABLE_COMPILE=1``);
this test turns compilation on for its own runs. Skipped without a C compiler.

    pin o=====o=====o tip      the 6-element pendulum scene with 2 elements, 0.1 s
"""

import numpy as np
import pytest
from fmpy import simulate_fmu

from ancf_core.engine import codecache
from fmu_support import PENDULUM_6EL, build

pytestmark = [pytest.mark.fmu,
              pytest.mark.skipif(codecache.compiler() is None, reason="no C compiler")]

OVERRIDES = ["beam.elements=2", "solver.t_end=0.1"]
# Same equations, same step sequence: gcc -O1 on x86-64 gave bitwise equal outputs in
# tests/integration/test_compiled.py; 1e-9 of each output's size leaves room for a compiler
# that contracts a*b + c into FMA.
SAME = 1e-9


def test_fmu_compiles_its_model_once_and_matches_the_interpreted_fmu(tmp_path_factory,
                                                                     monkeypatch):
    cache = tmp_path_factory.mktemp("cache")
    fmu = str(build(tmp_path_factory, "compiled", PENDULUM_6EL, OVERRIDES))
    monkeypatch.setenv("ANCF_CACHE_DIR", str(cache))
    monkeypatch.setenv("ANCF_DISABLE_COMPILE", "0")
    compiled = simulate_fmu(fmu, stop_time=0.1, output_interval=0.01)
    libraries = sorted(p.name for p in cache.glob("ancf_*.so"))
    assert len(libraries) == 2  # the engine (residual, Newton matrix, driver), the outputs
    again = simulate_fmu(fmu, stop_time=0.1, output_interval=0.01)
    assert sorted(p.name for p in cache.glob("ancf_*.so")) == libraries  # loaded, not rebuilt
    monkeypatch.setenv("ANCF_DISABLE_COMPILE", "1")
    plain = simulate_fmu(fmu, stop_time=0.1, output_interval=0.01)
    assert abs(plain["tip_y"][-1]) > 1e-3  # it moved
    for name in ("tip_x", "tip_y", "tip_vx", "tip_vy", "pin_fx", "pin_fy", "energy_total"):
        scale = np.abs(plain[name]).max()
        assert np.abs(compiled[name] - plain[name]).max() <= SAME * scale, name
        assert np.array_equal(compiled[name], again[name]), name


def test_fmu_built_with_a_compiler_ships_its_libraries(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("ANCF_CACHE_DIR", str(tmp_path_factory.mktemp("build_cache")))
    monkeypatch.setenv("ANCF_DISABLE_COMPILE", "0")
    fmu = str(build(tmp_path_factory, "shipped", PENDULUM_6EL, OVERRIDES))
    fresh = tmp_path_factory.mktemp("fresh_cache")
    monkeypatch.setenv("ANCF_CACHE_DIR", str(fresh))
    out = simulate_fmu(fmu, stop_time=0.1, output_interval=0.01)
    assert abs(out["tip_y"][-1]) > 1e-3
    assert not list(fresh.glob("*.so"))  # nothing compiled: resources/lib served


def test_a_compile_at_the_importer_is_a_warning_to_the_master(tmp_path_factory):
    """An FMU without its libraries compiles them at its first instantiation (seconds), and an
    importer without a compiler runs it interpreted (5x): both reach the master's logger at the
    warning status, not only Python's logging (issue 31). In a fresh importer process, as users
    run it (this one has its libraries loaded already)."""
    import json
    import os
    import subprocess
    import sys

    fmu = build(tmp_path_factory, "unshipped", PENDULUM_6EL, OVERRIDES)
    host = ("import json, sys\nfrom fmu.master import Unpacked\n"
            "u = Unpacked(sys.argv[1]); b = u.instance('beam'); b.initialize(); b.free()\n"
            "u.close(); print(json.dumps(b.messages))")
    for path, expected in ((os.environ["PATH"], "compiling the model's C code"),
                           ("/nonexistent", "no C compiler")):  # no gcc, cc or $CC: interpreted
        env = {k: v for k, v in os.environ.items() if k != "CC"}
        env.update(ANCF_DISABLE_COMPILE="0", PATH=path,
                   ANCF_CACHE_DIR=str(tmp_path_factory.mktemp("importer_cache")))
        done = subprocess.run([sys.executable, "-c", host, str(fmu)], env=env, text=True,
                              capture_output=True, timeout=600)
        assert done.returncode == 0, done.stderr[-2000:]
        messages = json.loads(done.stdout.strip().splitlines()[-1])
        warnings = [m for status, m in messages if status == 1]  # fmi2Warning
        assert any(expected in m for m in warnings), messages
