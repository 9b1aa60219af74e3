"""The compiled model (C from the code cache) computes what the CasADi virtual machine computes:
compilation changes the speed, not the equations.

Skipped without a C compiler. The first compile of each structure takes 0.5-1 s here (2 shear
elements), so the models are small.

    pin o=====o=====o tip      the default pendulum with 2 shear elements, 0.1 s
"""


import numpy as np
import pytest

from ancf_core.engine.options import SolverOptions
from ancf_core.engine import codecache
from ancf_core.model.build import build_model
from ancf_core.scene import load_scene
from ancf_core.run.simulation import simulate
from ancf_core.engine.stepper import Stepper

pytestmark = [
    pytest.mark.integration,
    pytest.mark.skipif(codecache.compiler() is None, reason="no C compiler"),
]

OVERRIDES = ["beam.elements=2", "solver.t_end=0.1", "outputs.ry_norm_at=[0.6]"]
# Same arithmetic: gcc -O1 on x86-64 gives bitwise equal results (measured difference 0 on every
# output, index1 and eliminated, identical step counts). A compiler that contracts a*b + c into
# FMA changes rounding and may shift the step sequence; that stays within the integration error:
# the bounds of test_methods_agree (positions 10 rtol L, reactions 100 rtol max|F|), tightened 10x.
TIP_PER_RTOL = 1.0
FORCE_PER_RTOL = 10.0


def assert_same_outputs(compiled, plain, scene):
    assert compiled.names == plain.names
    rtol, L = SolverOptions.of(scene).rtol, scene.beam.length
    for name in ("tip_x", "tip_y"):
        assert np.abs(compiled[name] - plain[name]).max() < TIP_PER_RTOL * rtol * L, name
    for name in ("pin_fx", "pin_fy"):
        scale = np.abs(plain[name]).max()
        assert np.abs(compiled[name] - plain[name]).max() < FORCE_PER_RTOL * rtol * scale, name
    # energies and the cross-section stretch: the same expressions, evaluated in C
    for name in ("energy_total", "energy_strain", "ry_norm_600mm"):
        scale = np.abs(plain[name]).max()
        assert np.abs(compiled[name] - plain[name]).max() < FORCE_PER_RTOL * rtol * scale, name


@pytest.mark.expected_warning("a coarse shear mesh, slender elements: the locking warning is right and beside the point")
@pytest.mark.parametrize("form", ["index1", "eliminate"])  # IDAS and CVODES
def test_compiled_model_gives_the_same_results(tmp_path, monkeypatch, form):
    monkeypatch.chdir(tmp_path)  # nothing generated may land in the working directory
    scene = load_scene(None, overrides=OVERRIDES)
    compiled = simulate(scene, SolverOptions.of(scene, method=form, compiled=True),
                        progress=False)
    plain = simulate(scene, SolverOptions.of(scene, method=form, compiled=False),
                     progress=False)
    assert compiled.stats["compiled"] is True and plain.stats["compiled"] is False
    assert_same_outputs(compiled, plain, scene)
    assert not list(tmp_path.iterdir())


@pytest.mark.expected_warning("a coarse shear mesh, slender elements: the locking warning is right and beside the point")
def test_second_run_loads_the_library_without_compiling(monkeypatch):
    scene = load_scene(None, overrides=[*OVERRIDES, "solver.method=ggl"])
    first = simulate(scene, SolverOptions.of(scene, compiled=True), progress=False)

    def no_compiling(jobs):
        raise AssertionError(f"compiled again: {[r.key for r, _ in jobs]}")

    monkeypatch.setattr(codecache, "_compile_all", no_compiling)
    # other tolerances and end time: the same structure, the same libraries
    again = load_scene(None, overrides=[*OVERRIDES, "solver.method=ggl", "solver.rtol=1e-7",
                                        "solver.t_end=0.05"])
    second = simulate(again, SolverOptions.of(again, compiled=True), progress=False)
    assert second.stats["compiled"] is True
    n = len(second["time"])
    assert np.abs(second["tip_y"] - first["tip_y"][:n]).max() < 10 * SolverOptions.of(scene).rtol


def test_compiled_stepper_matches_the_interpreted_one():
    """The FMU's engine: the same steps, compiled and interpreted, give the same outputs."""
    model = build_model(load_scene(None, overrides=OVERRIDES))
    options = SolverOptions.of(model.scene)
    a, b = Stepper(model, options.but(compiled=True)), Stepper(model, options.but(compiled=False))
    assert a.compiled and not b.compiled
    for _ in range(5):
        a.step(0.02)
        b.step(0.02)
    ya, yb = a.outputs(), b.outputs()
    # the same equations and step sequence: agreement to rounding, far inside rtol 1e-5
    np.testing.assert_allclose(ya, yb, rtol=1e-9, atol=1e-12)
