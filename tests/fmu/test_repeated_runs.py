"""Several ``fmpy.simulate_fmu`` runs in one importer process, as a user's script does them.

fmpy extracts the FMU into a new temporary folder for every run and deletes it afterwards;
pythonfmu imports the slave module once per process. Each run must nevertheless use the code
and the compiled libraries of its own extraction, and two FMUs of different scenes must not mix
their models: every run here must equal, bit for bit, the same FMU's run in another order.

Run with compilation on and an empty code cache, so that each run has to find its model's
libraries in its own ``resources/lib`` (a run that looked in a deleted extraction would
compile, read the deleted ``ida_driver.c`` and fail; that was the bug), and no bundle outlives
the instances that used it::

    pin o=====o=====o tip      the 6-element pendulum scene with 2 elements, 0.1 s
    clamp |=====o=====o tip    the cantilever with a tip force, 2 elements, 0.1 s
"""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from ancf_core.engine import codecache
from fmu_support import CANTILEVER, PENDULUM_6EL, build

pytestmark = [pytest.mark.fmu,
              pytest.mark.skipif(codecache.compiler() is None, reason="no C compiler")]

OVERRIDES = ["beam.elements=2", "solver.t_end=0.1"]
RUNS = """
import gc, json, sys
import numpy as np
from fmpy import simulate_fmu

fmus, out = json.loads(sys.argv[1]), sys.argv[2]
runs = [simulate_fmu(path, output_interval=0.01) for path in fmus]
gc.collect()  # the freed instances are in cycles (their variables' getters hold them)
loaders = len(sys.modules["ancf_beam_fmu"]._LOADERS)
np.savez(out, loaders=loaders, **{f"run{k}": run for k, run in enumerate(runs)})
"""
"""An importer process: runs the FMUs given, in that order, and saves every result and how
many bundle loaders (``ancf_beam_fmu.bundle_of``) are still alive after the runs."""


def run_in_fresh_process(fmus, out, env) -> list[np.ndarray]:
    done = subprocess.run([sys.executable, "-c", RUNS, json.dumps([str(f) for f in fmus]),
                           str(out)], env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    with np.load(out) as saved:
        # fmpy freed every instance: no loader, hence no bundle of a deleted extraction, stays
        assert int(saved["loaders"]) == 0
        return [saved[f"run{k}"] for k in range(len(fmus))]


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    """Both FMUs built with a compiler: they ship their libraries in resources/lib."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ANCF_CACHE_DIR", str(tmp_path_factory.mktemp("build_cache")))
        mp.setenv("ANCF_DISABLE_COMPILE", "0")
        return (build(tmp_path_factory, "pendulum", PENDULUM_6EL, OVERRIDES),
                build(tmp_path_factory, "cantilever", CANTILEVER, OVERRIDES))


def test_runs_in_one_process_repeat_exactly_and_two_fmus_stay_separate(fmus, tmp_path,
                                                                       monkeypatch):
    pendulum, cantilever = fmus
    cache = tmp_path / "cache"
    cache.mkdir()
    monkeypatch.setenv("ANCF_CACHE_DIR", str(cache))
    monkeypatch.setenv("ANCF_DISABLE_COMPILE", "0")
    env = dict(os.environ)
    first, again, cantilever_second = run_in_fresh_process(
        [pendulum, pendulum, cantilever], tmp_path / "a.npz", env)
    cantilever_first, pendulum_second = run_in_fresh_process(
        [cantilever, pendulum], tmp_path / "b.npz", env)

    assert abs(first["tip_y"][-1]) > 1e-3  # the pendulum moved
    assert first.dtype == again.dtype == pendulum_second.dtype
    for name in first.dtype.names:
        assert np.array_equal(first[name], again[name]), name
        assert np.array_equal(first[name], pendulum_second[name]), name
    assert "clamp_m" in cantilever_first.dtype.names  # the cantilever's own outputs
    assert cantilever_first.dtype == cantilever_second.dtype
    for name in cantilever_first.dtype.names:
        assert np.array_equal(cantilever_first[name], cantilever_second[name]), name
    assert not list(cache.glob("*.so"))  # every run loaded its own resources/lib
