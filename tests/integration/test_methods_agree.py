"""One problem, several methods (rockit's habit): the DAE forms, Baumgarte terms and scipy agree.

The index-1 form (IDAS, optionally with Baumgarte terms), the stabilised index-2 GGL form (IDAS)
and the eliminated ODE (CVODES through CasADi, and scipy's Radau through
:func:`tests.integration.scipy_baseline.simulate_scipy`) integrate the same mechanics; their motions and
reactions may differ only by integration error. Tolerances are multiples of the relative tolerance
times the scale of the quantity (length L for positions, the largest |value| for reactions).

    pin   o===================o          the default pendulum (12 elements; 4 for the clamp/scipy)
    clamp |===================o  F       examples/scenes/cantilever_tip_force.toml, 4 elements
"""

import numpy as np
import pytest

from ancf_core.engine.options import SolverOptions
from .scipy_baseline import simulate_scipy
from ancf_core.scene import load_scene
from ancf_core.run.simulation import simulate

pytestmark = pytest.mark.integration

CANTILEVER = "examples/scenes/cantilever_tip_force.toml"
FORMS = ("index1", "ggl", "eliminate")
BAUMGARTE = 10.0  # 1/s
# Tip positions: max |tip_form - tip_ref| / (rtol L), measured: pendulum 0.024-0.030 (shear),
# 0.041-0.059 (cable) at rtol 1e-6; clamped pendulum 0.003-0.020; cantilever 1.9 (shear), 1.3
# (cable) at rtol 1e-8; eliminated vs scipy Radau 0.007-0.026; scipy BDF vs Radau 0.007. The
# global error of the BDF/Radau runs is a few rtol: allow 10.
TIP_PER_RTOL = 10.0
# Reactions: max |F_form - F_ref| / (rtol max|F|), measured: pendulum 8-27, clamped pendulum
# 0.2-3.7, cantilever 4.8-96 (96: clamp_fx of the cable, its least loaded component), eliminated
# vs scipy 1.0-6.2, BDF vs Radau 29. They are KKT solutions of the states, so the states' error
# reaches them amplified by the stiffness: allow 100 for the soft pendulum (E = 0.7 MPa), 300 for
# the steel cantilever (E = 2.1e11 Pa).
FORCE_PER_RTOL = 100.0
CANTILEVER_FORCE_PER_RTOL = 300.0
# The steel cantilever at rtol 1e-8: at the default 1e-6 the index-1 cable run is 13 rtol L off
# (1.3e-5 m at t = 0.05 s, growing from 1e-7 m at 0.02 s) and does not improve at 1e-7 (8.4e-6 m);
# at 1e-8 it is 1.5e-9 m off a 1e-10 reference. dt_out = 1 ms because IDACalcIC fails at t = 0
# with the scene's 5 ms (see test_index1_starts_the_shipped_cantilever). atol_v = 0 for the
# reference: the eliminated form runs on CVODES, which has no per-component tolerances and
# refuses the scene's own atol_v.
# IDAS's runs (index-1, GGL) hold the velocities to 10 atol: at atol_v = atol the index-1
# cable run's cost is chaotic in round-off, 965 steps (20 error-test failures) before and 92595
# (85320) after a change of summation order alone (2026-12-17: x = [v; e], M without its
# round-off entries), then ending 3.9e-6 m off; with 1e-9 m/s 1160 steps, tips 0.4-1.0 rtol L
# and reactions 84-86 rtol max|F| off (index-1), GGL 0.01 and 24-54 (at 1e-8 m/s the
# damping-dependent reactions were 190-206 off; docs/performance.md, "Velocity tolerance").
IDAS_ATOL_V = "solver.atol_v=1e-9"
SLIDER_CRANK = "examples/scenes/slider_crank.toml"
CANTILEVER_RUN = ["beam.elements=4", "solver.t_end=0.05", "solver.dt_out=0.001",
                  "solver.rtol=1e-8", "solver.atol=1e-10", "solver.atol_v=0"]
SCIPY_RTOL, SCIPY_ATOL = 1e-8, 1e-10  # the reference: 100x tighter than the scene's 1e-6, 1e-8


PINNED = ["solver.rtol=1e-5", "solver.atol=1e-7"]
"""The tolerances the bounds per rtol were measured at (velocities at atol, BDF-5): fixed here,
not left to solver.accuracy, whose velocities are held looser."""


def _pendulum(element, *overrides):
    extra = [] if element == "shear" else ["beam.element=cable"]
    return load_scene(None, overrides=[*extra, *PINNED, "outputs.ry_norm_at=[]", *overrides])


def _run(scene, form):
    return simulate(scene, SolverOptions.of(scene, method=form, compiled=False),
                    progress=False)


def assert_same_motion(r, ref, scene, reactions, rtol=None, force_per_rtol=FORCE_PER_RTOL):
    """Tip positions within TIP_PER_RTOL rtol L, each reaction within force_per_rtol rtol max|F|.

    ``rtol`` is the looser of the two runs' relative tolerances (default: the scene's).
    """
    rtol = scene.solver.rtol if rtol is None else rtol
    assert r.names == ref.names
    for name in ("tip_x", "tip_y"):
        error = np.abs(r[name] - ref[name]).max() / (rtol * scene.beam.length)
        assert error < TIP_PER_RTOL, name
    for name in reactions:
        error = np.abs(r[name] - ref[name]).max() / (rtol * np.abs(ref[name]).max())
        assert error < force_per_rtol, name


@pytest.fixture(scope="module")
def pendulum_runs():
    """element -> {form: Results} of the 12-element pendulum, 1 s."""
    runs = {}
    for element in ("shear", "cable"):
        runs[element] = {form: _run(_pendulum(element), form) for form in FORMS}
        runs[element]["baumgarte"] = _run(_pendulum(element, f"solver.baumgarte={BAUMGARTE}"),
                                          "index1")
    return runs


@pytest.mark.parametrize("variant", ["index1", "ggl", "baumgarte"])
@pytest.mark.parametrize("element", ["shear", "cable"])
def test_pendulum_forms_agree(pendulum_runs, element, variant):
    runs = pendulum_runs[element]
    assert_same_motion(runs[variant], runs["eliminate"], _pendulum(element),
                       ("pin_fx", "pin_fy"))


@pytest.mark.parametrize("form", ["index1", "ggl"])
@pytest.mark.parametrize("element", ["shear", "cable"])
def test_clamped_pendulum_forms_agree(element, form):
    """The clamp (3 equations, reaction moment) on every form: a clamped soft beam under gravity."""
    scene = _pendulum(element, "joints[0].kind=clamp", "beam.elements=4", "solver.t_end=0.3")
    ref = _run(scene, "eliminate")
    assert ref["clamp_m"].max() > 0  # the ground holds the drooping beam up counter-clockwise
    assert_same_motion(_run(scene, form), ref, scene, ("clamp_fx", "clamp_fy", "clamp_m"))


@pytest.mark.expected_warning("the shipped cantilevers' shear elements are slender: the locking warning is right")
@pytest.mark.parametrize("element", ["shear", "cable"])
def test_cantilever_index1_agrees_with_eliminated(element):
    run = [*CANTILEVER_RUN, f"beam.element={element}"]
    scene = load_scene(CANTILEVER, overrides=run)
    assert scene.joints[0].kind == "clamp"
    ref = _run(scene, "eliminate")
    idas = load_scene(CANTILEVER, overrides=[*run, IDAS_ATOL_V])
    assert_same_motion(_run(idas, "index1"), ref, scene, ("clamp_fx", "clamp_fy", "clamp_m"),
                       force_per_rtol=CANTILEVER_FORCE_PER_RTOL)


@pytest.mark.expected_warning("the shipped cantilevers' shear elements are slender: the locking warning is right")
def test_index1_starts_the_shipped_cantilever():
    scene = load_scene(CANTILEVER, overrides=["beam.elements=4", "solver.t_end=0.01"])
    _run(scene, "index1")


# GGL failed at t = 0 on these two until its Newton matrix was factorised by LU (CSparse)
# instead of CasADi's default QR, which declares R singular below an absolute 1e-12 (min |R_ii|
# 3.6e-13 at IDACalcIC's first trial step on the 8-element slider-crank), and z got an absolute
# tolerance of its own in the Newton test (ancf_core/engine/integrate.py, Z_ATOL).
@pytest.mark.expected_warning("the shipped cantilevers' shear elements are slender: the locking warning is right")
@pytest.mark.parametrize("element", ["shear", "cable"])
def test_cantilever_ggl_agrees_with_eliminated(element):
    run = [*CANTILEVER_RUN, f"beam.element={element}", "solver.t_end=0.01"]
    scene = load_scene(CANTILEVER, overrides=run)
    ref = _run(scene, "eliminate")
    idas = load_scene(CANTILEVER, overrides=[*run, IDAS_ATOL_V])
    assert_same_motion(_run(idas, "ggl"), ref, scene, ("clamp_fx", "clamp_fy", "clamp_m"),
                       force_per_rtol=CANTILEVER_FORCE_PER_RTOL)


def test_ggl_starts_the_eight_element_slider_crank():
    scene = load_scene(SLIDER_CRANK, overrides=["beam.element=cable", "beam.elements=8",
                                                "solver.t_end=0.01"])
    ref = _run(scene, "eliminate")
    assert_same_motion(_run(scene, "ggl"), ref, scene, ())


@pytest.mark.parametrize("element", ["shear", "cable"])
def test_eliminated_form_agrees_with_scipy_radau(element):
    """The same eliminated ODE through CasADi's SUNDIALS interface and through scipy's Radau."""
    scene = _pendulum(element, "beam.elements=4", "solver.t_end=0.3")
    ref = simulate_scipy(scene, "Radau", rtol=SCIPY_RTOL, atol=SCIPY_ATOL)
    assert ref.stats["nfev"] > 0 and ref.stats["njev"] > 0 and ref.stats["cpu_time"] > 0
    assert ref["time"] == pytest.approx(np.linspace(0.0, 0.3, 31))
    assert_same_motion(_run(scene, "eliminate"), ref, scene, ("pin_fx", "pin_fy"))


def test_scipy_bdf_agrees_with_radau():
    scene = _pendulum("shear", "beam.elements=2", "solver.t_end=0.1")
    radau = simulate_scipy(scene, "Radau", rtol=SCIPY_RTOL, atol=SCIPY_ATOL)
    bdf = simulate_scipy(scene, "BDF", rtol=SCIPY_RTOL, atol=SCIPY_ATOL)
    assert bdf.stats["method"] == "BDF"
    assert_same_motion(bdf, radau, scene, ("pin_fx", "pin_fy"), rtol=SCIPY_RTOL)
