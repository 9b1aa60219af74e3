"""The flexible slider-crank (examples/scenes/slider_crank.toml) against closed-form mechanics.

::

    centre o--a--o==================o slider     a = 0.15 m, l = 0.30 m, 8 mm x 8 mm steel,
         (0, 0)  crank tip   rod     (y = 0)     crank 0 -> 150 rad/s in 0.05 s (1 - cos ramp)

Checked: the slider follows the rigid slider-crank kinematics as the rod gets stiff; the rod's
mid-span deflection follows the quasi-static Euler-Bernoulli estimate of its rigid-body inertia
(slider_crank_references.py); the crank's work is the change of T + U; the
shear element agrees with the cable; the index-1 and the eliminated forms agree, and the
eliminated form keeps the constraints exactly. Small meshes and short runs keep this file near
30 s; ``benchmarks/slider_crank.py`` runs the fine meshes (docs/verification.md).
"""

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid

from ancf_core.scene import load_scene
from ancf_core.run.simulation import simulate
from .slider_crank_references import crank_motion, quasi_static_midspan, rigid_slider_crank

pytestmark = pytest.mark.integration

SCENE = "examples/scenes/slider_crank.toml"
A, L, SPEED, RAMP = 0.15, 0.30, 150.0, 0.05  # m, m, rad/s, s (the scene's crank and rod)
FULL_SPEED = RAMP  # s

# Rigid limit, cable, 4 elements, t_end 0.1 s: max |x_B - x_rigid| measured 1.85e-5 m at E and
# 8.0e-8 m at 100 E (233x less: the shortening by bending, ~w^2/l, falls like 1/E^2, the axial
# strain like 1/E). Require the stiff rod within 2e-7 m (2.5x the measurement, 7e-7 l).
RIGID_STIFF_TOL = 2e-7  # m
STIFF = 100.0  # E factor
# Quasi-static estimate: measured max |w - w_qs| after the ramp 3.0 % of the peak |w_qs|
# (cable, 32 elements) and 3.0 % (cable, 4 elements); the estimate leaves out the axial force
# (up to 8 % of the rod's Euler load) and the dynamic amplification (~1.4 %). Require 5 %.
ESTIMATE_TOL = 0.05  # of the peak
# Crank work vs change of T + U, trapezoid rule at dt_out = 1e-4 s: measured 3.7e-3 J of a
# change of up to 42.5 J (8.8e-5); 0.093 J at dt_out = 5e-4 s: the O(dt^2) error of the rule,
# not of the simulation. Require 2.5e-4 of the largest change.
POWER_TOL = 2.5e-4  # of max |dE|
# Shear (8 elements, svk_split) vs cable (8) over the ramp and the first half turn: measured
# max |w_s - w_c| 1.2 % of the peak; the shear element's O(h^2) mesh error at 8 elements is
# ~1 % (benchmark) and its converged shear flexibility ~0.15 %. Require 2 %.
SHEAR_CABLE_TOL = 0.02  # of the peak
SHORT = 0.07  # s: the ramp and the first large deflection (0.06 s)
# Index-1 (IDAS, atol 1e-8 on e and v) vs eliminated (CVODES), cable, 2 elements, 0.03 s, rtol
# 1e-6: measured max |dw| 5.8e-5 of the peak and an index-1 drift of 7.6e-7 m (the index-1 form
# enforces only C'' = 0; with atol_v = 1e-4 the drift was 5.8e-6 m and dw 1.5e-3). Require dw
# below 2e-4 of the peak and a drift below 2e-6 m.
FORMS_TOL = 2e-4  # of the peak
DRIFT_TOL = 2e-6  # m
EXACT = 1e-14  # m: eliminated constraints hold up to rounding of O(0.5 m) coordinates


# The tolerances every bound above was measured at (the scene defaults until the defaults became
# rtol 1e-5 / atol 1e-7, docs/performance.md): the bounds resolve the mechanics, not the
# integrator, and at rtol 1e-5 the crank-work balance and the form agreement fail.
TOLERANCES = ("solver.rtol=1e-6", "solver.atol=1e-8")


def _run(*overrides):
    scene = load_scene(SCENE, overrides=["beam.element=cable", "beam.elements=4", *TOLERANCES,
                                         *overrides])
    return scene, simulate(scene, progress=False)


@pytest.fixture(scope="module")
def cable_run():
    """The whole scene on 4 cable elements, outputs every 0.1 ms."""
    return _run("solver.dt_out=1e-4")


def test_stiff_rod_moves_the_slider_like_the_rigid_mechanism():
    scene, res = _run(f"material.E={2e11 * STIFF}", "solver.t_end=0.1")
    x = rigid_slider_crank(res["time"], A, L, SPEED, RAMP)["B"][:, 0]
    assert np.abs(res["tip_x"] - x).max() < RIGID_STIFF_TOL


def test_midspan_deflection_follows_the_quasi_static_estimate(cable_run):
    scene, res = cable_run
    b, m = scene.beam, scene.material
    t, w = res["time"], res["midspan_deflection"]
    w_qs = quasi_static_midspan(t, A, L, SPEED, RAMP, m.E, b.width * b.height**3 / 12,
                                m.rho * b.width * b.height)
    late = t >= FULL_SPEED
    peak = np.abs(w_qs).max()
    assert np.abs(w - w_qs)[late].max() < ESTIMATE_TOL * peak
    assert peak == pytest.approx(1.55e-3, rel=0.02)  # m, the estimate's own peak, measured


def test_crank_work_is_the_change_of_kinetic_and_strain_energy(cable_run):
    _, res = cable_run
    t = res["time"]
    _, omega, _ = crank_motion(t, SPEED, RAMP)
    work = cumulative_trapezoid(res["crank_m"] * omega, t, initial=0.0)
    change = res["energy_total"] - res["energy_total"][0]
    assert np.abs(work - change).max() < POWER_TOL * np.abs(change).max()


def test_eliminated_constraints_hold_and_the_guide_pushes_across_its_line(cable_run):
    _, res = cable_run
    assert np.abs(res["constraint_residual"]).max() < EXACT
    assert np.abs(res["tip_y"]).max() < EXACT
    assert np.all(res["slider_fx"] == 0.0)  # the guide's force is along its normal (0, 1)
    assert np.abs(res["slider_fy"]).max() > 1.0  # N: and it does carry load


@pytest.mark.expected_warning("4 shear elements of the rod (l/h = 4.7): the locking warning is right; the cable is the reference")
def test_shear_element_agrees_with_the_cable():
    common = ("beam.elements=8", f"solver.t_end={SHORT}")
    _, shear = _run("beam.element=shear", *common)
    _, cable = _run(*common)
    ws, wc = shear["midspan_deflection"], cable["midspan_deflection"]
    assert np.abs(ws - wc).max() < SHEAR_CABLE_TOL * np.abs(wc).max()


def test_index1_form_agrees_with_the_eliminated_form():
    common = ("beam.elements=2", "solver.t_end=0.03", "solver.dt_out=0.001")
    _, elim = _run(*common)
    _, idx1 = _run(*common, "solver.method=index1", "solver.atol=1e-8")
    we, wi = elim["midspan_deflection"], idx1["midspan_deflection"]
    assert np.abs(we - wi).max() < FORMS_TOL * np.abs(we).max()
    assert idx1["constraint_residual"].max() < DRIFT_TOL
