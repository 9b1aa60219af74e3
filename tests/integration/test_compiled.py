"""The JIT-compiled model (C code through the system compiler) computes what the CasADi virtual
machine computes: compilation changes the speed, not the equations.

Skipped without a C compiler. Each compile takes ~6 s on 2 cores, so the model is small.

    pin o=====o=====o tip      the default pendulum with 2 shear elements, 0.1 s
"""

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from ancf_core.scene import load_scene
from ancf_core.simulate import simulate

pytestmark = [
    pytest.mark.integration,
    pytest.mark.skipif(not (shutil.which("gcc") or shutil.which("cc")), reason="no C compiler"),
]

ROOT = Path(__file__).resolve().parents[2]  # the repository: ancf_core for the compiler front end
OVERRIDES = ["beam.elements=2", "solver.t_end=0.1", "outputs.ry_norm_nodes=[]"]
# Same arithmetic: gcc -O1 on x86-64 gives bitwise equal results (measured difference 0 on every
# output, index1 and eliminated, identical step counts). A compiler that contracts a*b + c into
# FMA changes rounding and may shift the step sequence; that stays within the integration error:
# the bounds of test_methods_agree (positions 10 rtol L, reactions 100 rtol max|F|), tightened 10x.
TIP_PER_RTOL = 1.0
FORCE_PER_RTOL = 10.0


@pytest.mark.parametrize("form", ["index1", "eliminated"])  # IDAS and CVODES
def test_compiled_model_gives_the_same_results(tmp_path, monkeypatch, form):
    monkeypatch.chdir(tmp_path)  # whatever the compiler leaves behind stays out of the repository
    # The JIT compiler command is `python -m ancf_core.ccache`, run in a temporary folder: without
    # an installed package it finds ancf_core only through an absolute PYTHONPATH.
    path = os.environ.get("PYTHONPATH")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(ROOT)] + ([path] if path else [])))
    scene = load_scene(None, overrides=OVERRIDES)
    compiled = simulate(scene, form=form, compiled=True, progress=False)
    plain = simulate(scene, form=form, compiled=False, progress=False)
    assert compiled.stats["compiled"] is True and plain.stats["compiled"] is False
    assert compiled.names == plain.names
    rtol, L = scene.solver.rtol, scene.beam.length
    for name in ("tip_x", "tip_y"):
        assert np.abs(compiled[name] - plain[name]).max() < TIP_PER_RTOL * rtol * L, name
    for name in ("pin_fx", "pin_fy"):
        scale = np.abs(plain[name]).max()
        assert np.abs(compiled[name] - plain[name]).max() < FORCE_PER_RTOL * rtol * scale, name
    assert not list(tmp_path.glob("*.c"))
