"""Stability on hard cases (docs/verification.md, "Stability on hard cases").

Stiff steel, the paper's g = 50 case, a long run, a fine mesh and a very slender beam must
integrate to the end without blowing up, with the energy and the constraints held to bounds that
are stated here and measured by ``benchmarks/stability.py``. Undamped, T + U + V is a first
integral, so its drift is integration error; the pin's constraint is linear, so every form keeps
it at rounding level (the eliminated ODE exactly). Horizons and meshes are cut from the
benchmark's so that the module runs in about a minute (interpreted); the numbers quoted below
are from those cut runs unless said otherwise.

    pin o=========================o tip     the pendulum (Omar & Shabana 2001, sec. 6), from rest
"""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from ancf_core.engine.options import SolverOptions
from ancf_core.model.build import build_model
from ancf_core.scene import load_scene
from ancf_core.run.simulation import simulate
from ancf_core.engine.stepper import Stepper

from .test_rigid_limit import pin_inertia, rigid_pendulum

pytestmark = pytest.mark.integration

SCENES = Path(__file__).resolve().parents[2] / "examples" / "scenes"
RESTART_STATE = Path(__file__).resolve().parent / "data" / "restart_state_t19.csv"
# m and m/s: measured 1e-24 - 2e-16 in every index-1 and eliminated run here, 5e-12 with GGL
# (C = 0 holds to IDA's Newton tolerance on mu); drift would be >= 1e-10
RESIDUAL = 2e-11
ATOL_PER_RTOL = 1e-2  # atol = 1e-2 rtol: states are O(0.1-1) (m, -, m/s), so rtol governs
# The tolerances the runs that rely on the scene defaults were measured at (the package defaults
# then); pinned so that a change of the defaults does not move what the bounds mean.
MEASURED_AT = ("solver.rtol=1e-6", "solver.atol=1e-8")

# Steel pendulum (E = 2.1e11 Pa), 12 elements, 1 s, the scene's settings (order 2, atol_v 1e-4,
# rtol 1e-8). Tip against the rigid pendulum: measured 2.0e-5 m (the resolved run at the default
# settings: 6.5e-6 m, the beam's own bending and vibration); allow 1e-4 m, 5x. The same settings
# at rtol 1e-6 end 1.7e-3 m off and fail this.
STEEL_TIP_TO_RIGID = 1e-4  # m
# max |E - E(0)| / max |V|: measured 1.9e-5 (0.0017 J of 88.7 J); allow 1e-4, 5x. At rtol 1e-6
# it is 1.9e-3.
STEEL_DRIFT_REL = 1e-4
# max ||r_y| - 1| at nodes 5 and 9: measured 3.1e-7 (the resolved run too), the thickness strain
# of the axial load; a cross-section mode that grew would show far above it. Allow 3x.
STEEL_STRETCH = 1e-6

# g = 50 m/s^2, 6 elements, 1 s. max |E - E(0)| / (rtol max |V|), measured: index1 0.73 and 1.9
# at rtol 1e-5 and 1e-7, eliminated 1.06 and 3.7 (12 elements, benchmark: 0.27-2.7 for every
# form and rtol 1e-4 .. 1e-7). Allow 10. drift(1e-5) / drift(1e-7) measured 38 (index1), 28
# (eliminated), i.e. drift ~ rtol^0.75; require 10 for the factor 100 in rtol.
G50_DRIFT_PER_RTOL = 10.0
G50_DRIFT_REDUCTION = 10.0
RTOL_LOOSE, RTOL_TIGHT = 1e-5, 1e-7
BAUMGARTE = 10.0  # 1/s, far below the step rates

# The default pendulum over 20 s, 4 elements. Its motion becomes irregular (the strain energy
# takes a third of the energy after a few seconds and stays there), and the drift per rtol is
# 100x that of the 1 s runs: measured max |E - E(0)| / (rtol max |V|) = 165 (rtol 1e-4) and
# 277 (1e-5). Allow 1000 (benchmark, 12 elements, every form: 28-630, the eliminated ODE at rtol
# 1e-7 highest). drift(1e-4) / drift(1e-5) measured 6.0; require 3.
LONG_RUN = ["solver.t_end=20", "beam.elements=4", "outputs.ry_norm_at=[]"]
LONG_DRIFT_PER_RTOL = 1000.0
LONG_DRIFT_REDUCTION = 3.0

# 96 elements against 24 and 48, t in [0, 0.15] s: (d24 / d48 - 1) = 2^p with d = max_t |tip_n -
# tip_96|; measured 7.1e-5 and 1.4e-5 m, p = 2.02 (0.2 s: 3.6e-4, 7.0e-5 m, p = 2.04; the shear
# element's second order, test_mesh_convergence.py). Require p > 1.5. Not shorter: at 0.1 s the
# mesh differences (1e-6 m) are down to the integration error (rtol L = 1.2e-6 m).
FINE_MESHES = (24, 48, 96)
FINE_T_END = 0.15  # s
FINE_MIN_ORDER = 1.5

# h/L = 1/500 (pendulum_slender.toml) against h/L = 1/15, same bending group, svk_split, 12
# elements, t in [0, 0.5] s. Shear against cable: measured 0.0756 m (1/500) and 0.0174 m (1/15).
# The models' own difference is O((h/L)^2), so at 1/500 it is the shear element's locking.
# Require the distance to grow by 2 (measured 4.3).
SLENDER_OVERRIDES = ["solver.t_end=0.5"]
LOCKING_GROWTH = 2.0
# What 12 cable elements reach at 1/500: 1.9e-3 m from 48 cable elements over 1 s (benchmark).
# The shear element should reach 5e-3 m to be called free of locking; it does not (xfail).
CABLE_LIKE = 5e-3  # m
# Drift of the slender runs, max |E - E(0)| / max |V|: measured 1.1e-7 (shear, order 2, atol_v
# 1e-4: the velocity tolerance, not rtol, sets it), 4e-7 (cable); allow 1e-6.
SLENDER_DRIFT_REL = 1e-6
# max ||r_y| - 1|: measured 3.1e-3, the thickness strain of curvature-thickness locking
# (-(kappa l)^2/8 per element, docs/verification.md); a growing cross-section mode would show as
# O(1). Allow 3x.
SLENDER_STRETCH = 1e-2
# shear_locking_free, same runs: max ||r_y| - 1| at x = 0.4 and 0.8 m (nodes) measured 4e-10:
# its section stretch is stiff (E A) and loaded only by the section's own inertia. Allow 1e-6.
NODAL_STRETCH = 1e-6


def _run(scene, form=None, **solver):
    s = dataclasses.replace(scene, solver=dataclasses.replace(scene.solver, **solver))
    r = simulate(s, SolverOptions.of(s, method=form, compiled=False), progress=False)
    assert r["time"][-1] == pytest.approx(s.solver.t_end)
    return r


def _drift_rel(r):
    """max |E - E(0)| / max |V| (-)."""
    E = r["energy_total"]
    return np.abs(E - E[0]).max() / np.abs(r["energy_potential"]).max()


def _stretch(r):
    return max(np.abs(r[n] - 1).max() for n in r.names if n.startswith("ry_norm_"))


def _distance(a, b):
    return np.hypot(a["tip_x"] - b["tip_x"], a["tip_y"] - b["tip_y"]).max()


def _assert_constraints_held(r):
    assert r["constraint_residual"].max() < RESIDUAL
    assert np.abs(r.v[:, :2]).max() < RESIDUAL  # the pin node's velocity


def test_steel_pendulum_follows_the_rigid_pendulum():
    scene = load_scene(SCENES / "pendulum_steel.toml")
    r = _run(scene)
    x, y, _ = rigid_pendulum(scene, r["time"], pin_inertia(scene))
    assert np.hypot(r["tip_x"] - x, r["tip_y"] - y).max() < STEEL_TIP_TO_RIGID
    assert _drift_rel(r) < STEEL_DRIFT_REL
    assert _stretch(r) < STEEL_STRETCH
    _assert_constraints_held(r)


@pytest.mark.parametrize("form, baumgarte", [("index1", 0.0), ("index1", BAUMGARTE),
                                             ("ggl", 0.0), ("eliminate", 0.0)],
                         ids=["index1", "baumgarte", "ggl", "eliminate"])
def test_g50_energy_drift_scales_with_rtol(form, baumgarte):
    scene = load_scene(SCENES / "pendulum_g50_6el.toml")
    drifts = {}
    for rtol in (RTOL_LOOSE, RTOL_TIGHT):
        r = _run(scene, form, rtol=rtol, atol=ATOL_PER_RTOL * rtol, baumgarte=baumgarte)
        drifts[rtol] = _drift_rel(r)
        assert drifts[rtol] < G50_DRIFT_PER_RTOL * rtol, (rtol, drifts[rtol])
        _assert_constraints_held(r)
        if form == "eliminate":  # the pin's coordinates are not states: C = 0 exactly
            assert r["constraint_residual"].max() == 0.0
    assert drifts[RTOL_LOOSE] > G50_DRIFT_REDUCTION * drifts[RTOL_TIGHT], drifts


def test_twenty_second_run_keeps_the_energy_within_its_bound():
    scene = load_scene(None, overrides=LONG_RUN)
    drifts = {}
    for rtol in (1e-4, 1e-5):
        r = _run(scene, rtol=rtol, atol=ATOL_PER_RTOL * rtol)
        drifts[rtol] = _drift_rel(r)
        assert drifts[rtol] < LONG_DRIFT_PER_RTOL * rtol, (rtol, drifts[rtol])
        _assert_constraints_held(r)
    assert drifts[1e-4] > LONG_DRIFT_REDUCTION * drifts[1e-5], drifts


def test_96_elements_converge_at_second_order():
    runs = {n: _run(load_scene(None, overrides=[f"beam.elements={n}", "outputs.ry_norm_at=[]",
                                                f"solver.t_end={FINE_T_END}", *MEASURED_AT]))
            for n in FINE_MESHES}
    coarse, fine = (_distance(runs[n], runs[96]) for n in FINE_MESHES[:2])
    order = np.log2(coarse / fine - 1.0)
    assert order > FINE_MIN_ORDER, (coarse, fine, order)
    assert _drift_rel(runs[96]) < G50_DRIFT_PER_RTOL * runs[96].scene.solver.rtol
    _assert_constraints_held(runs[96])


@pytest.fixture(scope="module")
def slender_runs():
    """(h/L, element) -> Results, 12 elements, 0.5 s; h/L = 1/15 is the default with svk_split."""
    slender = load_scene(SCENES / "pendulum_slender.toml", overrides=SLENDER_OVERRIDES)
    thick = load_scene(None, overrides=[*SLENDER_OVERRIDES, "material.law=svk_split",
                                        *MEASURED_AT])
    runs = {}
    for name, scene in (("1/500", slender), ("1/15", thick)):
        runs[name, "shear"] = _run(scene)
        cable = dataclasses.replace(scene, beam=dataclasses.replace(scene.beam, element="cable"),
                                    outputs=dataclasses.replace(scene.outputs, ry_norm_at=()))
        runs[name, "cable"] = _run(cable)
    free = dataclasses.replace(slender, beam=dataclasses.replace(slender.beam,
                                                                 element="shear_locking_free"))
    runs["1/500", "shear_locking_free"] = _run(free)
    return runs


@pytest.mark.expected_warning("the slender beam locks: the warning is part of what the study shows")
def test_slender_beam_integrates_with_bounded_energy_and_stretch(slender_runs):
    for element in ("shear", "cable"):
        r = slender_runs["1/500", element]
        assert _drift_rel(r) < SLENDER_DRIFT_REL, element
        _assert_constraints_held(r)
    assert _stretch(slender_runs["1/500", "shear"]) < SLENDER_STRETCH


def test_locking_of_the_shear_element_grows_with_slenderness(slender_runs):
    thick, slender = (_distance(slender_runs[h, "shear"], slender_runs[h, "cable"])
                      for h in ("1/15", "1/500"))
    assert slender > LOCKING_GROWTH * thick, (thick, slender)


@pytest.mark.xfail(strict=True, reason="curvature-thickness locking: 12 shear elements of the "
                   "h/L = 1/500 beam are 0.076 m from the cable at 0.5 s (docs/verification.md)")
def test_slender_shear_element_moves_like_the_cable(slender_runs):
    assert _distance(slender_runs["1/500", "shear"], slender_runs["1/500", "cable"]) < CABLE_LIKE


def test_slender_locking_free_element_moves_like_the_cable(slender_runs):
    """What the shear element cannot (above): 12 shear_locking_free elements of the h/L = 1/500
    beam move with 12 cables (measured 9.0e-6 m at 0.5 s; over 1 s 1.87e-3 m from 48 cables,
    the 12 cables' 1.89e-3 m, benchmarks.stability "slender"), with the drift bound of the
    slender runs (measured 3.2e-7) and the nodal cross-section stretch at rounding (4e-10 at
    x = 0.4, 0.8 m, both nodes)."""
    r = slender_runs["1/500", "shear_locking_free"]
    assert _distance(r, slender_runs["1/500", "cable"]) < CABLE_LIKE
    assert _drift_rel(r) < SLENDER_DRIFT_REL
    _assert_constraints_held(r)
    assert _stretch(r) < NODAL_STRETCH


def test_a_restart_from_a_fast_state_starts():
    """The state at t = 19 s of the 20 s run (Baumgarte 10/s, rtol 1e-7), velocities up to
    290 1/s, where CasADi's IDACalcIC once failed at a restart. The engine restarts from exactly
    consistent values (KKT accelerations and multipliers), without IDACalcIC, and steps on."""
    e, v = np.loadtxt(RESTART_STATE, delimiter=",", comments="#", skiprows=5).T
    scene = load_scene(None, overrides=["solver.rtol=1e-7", "solver.atol=1e-9"])
    stepper = Stepper(build_model(scene), SolverOptions.of(scene, compiled=False))
    stepper.set_state({"t": 19.0, "e": e, "v": v, "u": stepper.model.default_u(), "steps": 0})
    stepper.step(0.01)
    assert stepper.t == pytest.approx(19.01) and stepper.restarts == 1
