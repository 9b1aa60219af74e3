"""Hard cases with the one-step integrators (solver.integrator = "bathe" | "generalized_alpha")
at the fixed steps where they would be chosen (h = 2.5e-4 s meets ~1e-5 m on the default
pendulum, tests/integration/test_onestep_pendulum.py): the rigid limit, the energy of the
undamped pendulum over 20 s, the constraints at position level, the slider-crank's rheonomic
joints, g = 50 m/s^2, and second order at those steps. docs/verification.md, "The one-step
integrators' hard cases", has the numbers.

    pin  o=====o=====o=====o=====o  tip      pendulums: 4 elements (cable unless said)
    centre o--o=====o=====o=====o=====o slider   slider-crank: 4 cable elements, 0.1 s
"""

import casadi as ca
import numpy as np
import pytest

from ancf_core.engine.options import SolverOptions
from ancf_core.engine.stepper import Stepper
from ancf_core.model.build import build_model
from ancf_core.run.simulation import simulate
from ancf_core.scene import load_scene
from .slider_crank_references import rigid_slider_crank
from .test_rigid_limit import pin_inertia, rigid_pendulum

pytestmark = pytest.mark.integration

H = 2.5e-4  # s, the step that meets ~1e-5 m on the default pendulum
CABLE4 = ["beam.element=cable", "beam.elements=4", "outputs.ry_norm_at=[]"]
REFERENCE = dict(integrator="ida", rtol=1e-10, atol=1e-12, max_steps=10**6)
ORDER_SLACK = 0.3  # |log2(error ratio per halving) - 2|: first order (ratio 2) fails


def _stepper_run(scene, model, t_end, dt, **options):
    """(stepper, list of (e, outputs)) at every dt (s) up to t_end (s)."""
    stepper = Stepper(model, SolverOptions.of(scene).but(**options))
    rows = []
    for k in range(1, round(t_end / dt) + 1):
        stepper.advance(k * dt, land=True)
        rows.append((stepper.coordinates()[0], dict(zip(model.output_names, stepper.outputs()))))
    return stepper, rows


# --- rigid limit: E = 1e11 Pa --------------------------------------------------------------
# 4 cable elements, damping 2e-3 s, 0.5 s, Bathe at H against the rigid pendulum (the setting of
# test_rigid_limit.py, there at E <= 1e9 Pa: IDA took minutes at 1e11). The flexible beam is
# ~1/E off the rigid one: 1.10e-3 m at 1e9 Pa (test_rigid_limit), so ~1e-5 m at 1e11.
# Measured max |tip - rigid| 7.0e-6 m at the default tolerances, 6.4e-6 m with Newton tightened
# (rtol 1e-9): the flexibility, not the integrator; bound: test_rigid_limit's 1.5e-3 m at
# 1e9 Pa scaled by 1/100. (Before Newton's test was retuned with the error control it left
# 3.1e-3 m here: an error per step that accumulates on the stiff beam.)
RIGID_TIP = 1.5e-5  # m
RIGID = [*CABLE4, "material.E=1e11", "material.damping=2e-3", "solver.t_end=0.5"]


def test_bathe_reaches_the_rigid_pendulum_at_E_1e11():
    scene = load_scene(None, overrides=RIGID)
    r = simulate(scene, SolverOptions.of(scene).but(integrator="bathe", step=H), progress=False)
    x, y, _ = rigid_pendulum(scene, r["time"], pin_inertia(scene))
    assert np.hypot(r["tip_x"] - x, r["tip_y"] - y).max() < RIGID_TIP


# --- energy of the undamped pendulum over 20 s ---------------------------------------------
# 4 cable elements, E = 0.7 MPa, h = H, energy_total (T + U + V, 0 at rest); max |V| = 73.3 J.
# The swinging chain is chaotic: runs that differ by round-off only (interpreted or compiled
# code, the Newton solve on J or on R) follow the same path to 6 digits of the tip for 4-6 s,
# then part. Measured losses over the first 4 s (the same in all of them): generalized-alpha
# rho_inf = 1 0.006 J, 0.6 0.055 J, 0 1.09 J; Bathe 0.011 J. Over 20 s each path has its own
# folds, and the losses are those of its folds: Bathe 0.27-5.4 J (0.4-7 %), rho_inf = 0.6
# 0.25-0.66 J, 0 11-21 J (15-28 %); rho_inf = 1, which dissipates nothing, jumped by 0.4 J at a
# fold in one path and gained 11 J in jumps from 18.9 s in another (no numerical dissipation:
# nothing damps what the folds put into the stiff modes); IDA at rtol 1e-10: 2.0e-4 J. The
# test: over the span where the path is the method's, not round-off's, rho_inf orders the
# dissipation and rho_inf = 1 keeps the energy; over 20 s the dissipative schemes never gain,
# and rho_inf = 0 loses the most. Through the Stepper: simulate() would warn of the drift
# (which the suite's conftest turns into an error).
PREDICTABLE = 4.0  # s: the paths of runs differing by round-off agree to here
KEPT = 1e-3  # of max |V|: rho_inf = 1's energy error over PREDICTABLE (measured 8e-5)
RHO_ZERO_FACTOR = 10.0  # rho_inf = 0 loses at least this many times 0.6 over it (20x)


@pytest.fixture(scope="module")
def energy_losses():
    """({run: loss after 20 s (J)}, {run: loss after PREDICTABLE}, max |V| (J))."""
    scene = load_scene(None, overrides=CABLE4)
    model = build_model(scene)
    runs = {"bathe": dict(integrator="bathe", step=H)}
    runs.update({rho: dict(integrator="generalized_alpha", step=H, rho_inf=rho)
                 for rho in (1.0, 0.6, 0.0)})
    losses, early, scale = {}, {}, 0.0
    for name, options in runs.items():
        _, rows = _stepper_run(scene, model, 20.0, 0.01, **options)
        losses[name] = -rows[-1][1]["energy_total"]  # 0 at rest in the reference configuration
        early[name] = -rows[round(PREDICTABLE / 0.01) - 1][1]["energy_total"]
        scale = max(scale, max(abs(y["energy_potential"]) for _, y in rows))
    return losses, early, scale


def test_rho_inf_sets_how_much_energy_generalized_alpha_dissipates(energy_losses):
    losses, early, scale = energy_losses
    assert abs(early[1.0]) < KEPT * scale, early
    assert 0.0 < early[0.6] < early[0.0] / RHO_ZERO_FACTOR, early
    assert 0.0 < losses[0.6] < losses[0.0], losses


def test_bathe_dissipates_a_little_energy_and_never_gains(energy_losses):
    losses, early, scale = energy_losses
    assert 0.0 < early["bathe"] < early[0.0] / RHO_ZERO_FACTOR, early
    assert 0.0 < losses["bathe"] < losses[0.0], losses


# --- constraints at position level ----------------------------------------------------------
# The pin (C linear in e, no time): every stage is linear in (y, y'), so the index-1 form keeps
# C = 0 to rounding as IDA does (test_energy.py measured 3e-21 m); GGL solves C = 0 itself.
PIN_ROUNDING = 1e-12  # m


@pytest.mark.parametrize("integrator", ["bathe", "generalized_alpha"])
@pytest.mark.parametrize("method", ["index1", "ggl"])
def test_the_pin_holds_at_position_level(integrator, method):
    scene = load_scene(None, overrides=[*CABLE4, f"solver.method={method}"])
    model = build_model(scene)
    C = ca.Function("C", [model.system.e, model.system.t, model.system.u], [model.system.C])
    _, rows = _stepper_run(scene, model, 0.3, 0.01, integrator=integrator, step=H)
    drift = max(np.abs(np.array(C(e, 0.0, model.default_u()))).max() for e, _ in rows)
    assert drift < PIN_ROUNDING


# --- the slider-crank's rheonomic joints ----------------------------------------------------
# Crank and slider guide, both linear in e with a time-dependent right-hand side b(t); 4 cable
# elements, E = 100 x 2e11 Pa (the rigid-limit case of test_slider_crank.py), 0.1 s, Bathe,
# outputs every 0.5 ms. Measured: GGL max |C| 5e-18 m at h = 1e-4 and 5e-5 s and the slider
# 8.0e-8 m from the rigid mechanism (IDA: 8.0e-8 m, the rod's shortening by bending); index-1
# (C'' = b'' only) drifts 3.7e-6 m at 1e-4 s and 9.3e-7 m at 5e-5 s (second order).
SLIDER_CRANK = "examples/scenes/slider_crank.toml"
CRANK_STEPS = (1e-4, 5e-5)  # s: the rod's first bending mode is 1277 rad/s, h omega ~ 0.1
GGL_EXACT = 1e-12  # m: Newton's tolerance on C, against coordinates of O(0.5 m)
RIGID_CRANK = 2e-7  # m: test_slider_crank.py's RIGID_STIFF_TOL for the same case
A, L, SPEED, RAMP = 0.15, 0.30, 150.0, 0.05  # m, m, rad/s, s (the scene's crank and rod)


def _crank(method, h):
    scene = load_scene(SLIDER_CRANK, overrides=[
        "beam.element=cable", "beam.elements=4", f"material.E={2e11 * 100}", "solver.rtol=1e-6",
        "solver.atol=1e-8", f"solver.method={method}", "solver.max_order=5"])
    model = build_model(scene)
    s = model.system
    C = ca.Function("C", [s.e, s.t, s.u], [s.C])
    stepper, rows = _stepper_run(scene, model, 0.1, 5e-4, integrator="bathe", step=h)
    t = 5e-4 * np.arange(1, len(rows) + 1)
    drift = max(np.abs(np.array(C(e, tk, model.default_u()))).max() for tk, (e, _) in zip(t, rows))
    x = rigid_slider_crank(t, A, L, SPEED, RAMP)["B"][:, 0]
    slider = np.abs(np.array([y["tip_x"] for _, y in rows]) - x).max()
    return drift, slider


def test_ggl_keeps_the_rheonomic_joints_and_the_slider_follows_the_rigid_mechanism():
    for h in CRANK_STEPS:
        drift, slider = _crank("ggl", h)
        assert drift < GGL_EXACT and slider < RIGID_CRANK, (h, drift, slider)


def test_index1_drifts_from_the_rheonomic_joints_at_second_order():
    drifts = [_crank("index1", h)[0] for h in CRANK_STEPS]
    assert abs(np.log2(drifts[0] / drifts[1]) - 2.0) < ORDER_SLACK, drifts


# --- g = 50 m/s^2 and the order at the steps used -------------------------------------------
# examples/scenes/pendulum_g50.toml on 4 shear elements, 1 s, max over the 0.01 s outputs of the
# tip's distance to IDA at rtol 1e-10. Measured (Bathe / alpha): h = 2.5e-4 s 5.7e-4 / 1.5e-3 m,
# 1.25e-4 s 1.4e-4 / 3.4e-4 m (ratios 4.2 / 4.3), 6.25e-5 s 3.4e-5 / 8.3e-5 m: at g = 50 the
# step for 1e-5 m is ~3.5e-5 s (Bathe), 7x below the default pendulum's.
G50 = ["beam.elements=4", "outputs.ry_norm_at=[]"]
G50_STEPS = (2.5e-4, 1.25e-4)  # s
G50_BOUND = {"bathe": 2e-4, "generalized_alpha": 5e-4}  # m at 1.25e-4 s, ~1.5x measured


@pytest.fixture(scope="module")
def g50():
    scene = load_scene("examples/scenes/pendulum_g50.toml", overrides=G50)
    model = build_model(scene)
    return scene, model, _g50_tips(scene, model, **REFERENCE)


def _g50_tips(scene, model, **options):
    _, rows = _stepper_run(scene, model, 1.0, 0.01, **options)
    return np.array([[y["tip_x"], y["tip_y"]] for _, y in rows])


@pytest.mark.parametrize("integrator", ["bathe", "generalized_alpha"])
def test_second_order_at_g_50(g50, integrator):
    scene, model, reference = g50
    errors = [np.linalg.norm(_g50_tips(scene, model, integrator=integrator, step=h) - reference,
                             axis=1).max() for h in G50_STEPS]
    assert abs(np.log2(errors[0] / errors[1]) - 2.0) < ORDER_SLACK, errors
    assert errors[1] < G50_BOUND[integrator], errors
