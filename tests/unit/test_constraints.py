"""Joint constraints: the rheonomic crank and the slider (C, C_t, C_tt), reactions, mid-span.

    centre o--a--o====================o slider         crank tip at a (cos theta, sin theta),
         (0, 0)  root      l            tip -->       theta(t) from crank_angle; the slider's
                                                      tip stays on the line through its start

C, C_t and C_tt are checked against the analytic crank kinematics and against central finite
differences in t; the index-1 right-hand side (the acceleration remainder C'' - C_e e'') is
checked through the KKT accelerations of a state moving with the crank.
"""

import casadi as ca
import numpy as np
import pytest

from casadi_models import CABLE, SHEAR, SHEAR_LOCKING_FREE, Material, Mesh, Section, build_beam
from casadi_models.constraints import (
    crank, crank_angle, crank_torque, slider, slider_normal,
)
from casadi_models.dae import MechanicalSystem

ELEMENTS = [SHEAR, CABLE, SHEAR_LOCKING_FREE]
A_CRANK, L_ROD = 0.15, 0.30  # m
SPEED, RAMP = 150.0, 0.05  # rad/s, s
SECTION = Section(b=0.008, h=0.008)  # m
MATERIAL = Material(E=2.0e11, nu=0.0, rho=7870.0)
TIMES = (0.0, 0.013, 0.05, 0.08)  # s: start, inside the ramp, its end, full speed

EXACT = 1e-12  # the same closed form evaluated two ways: rounding only
FD_STEP = 1e-6  # s, central differences in t
# central differences of smooth O(1) functions: O(h^2 f''') ~ 1e-12 * 150^3 truncation plus
# rounding eps |f| / h ~ 1e-10 relative to the derivative's scale (omega a ~ 22 m/s)
FD_TOL = 1e-7
# KKT accelerations (~3e3 m/s^2) from a solve whose matrix mixes mass (~1e-4) and unit entries
KKT_TOL = 1e-9


def _beam(element, n_elements=2, origin=(A_CRANK, 0.0)):
    mesh = Mesh(element, n_elements, L_ROD, origin=origin)
    return build_beam(mesh, SECTION, MATERIAL)


def _theta(t):
    return float(ca.evalf(crank_angle(ca.DM(t), 0.0, SPEED, RAMP)))


def _omega_alpha(t):
    """Analytic omega (rad/s) and alpha (rad/s^2) of the (1 - cos) ramp."""
    if t < RAMP:
        return (0.5 * SPEED * (1 - np.cos(np.pi * t / RAMP)),
                0.5 * SPEED * np.pi / RAMP * np.sin(np.pi * t / RAMP))
    return SPEED, 0.0


def test_crank_angle_starts_from_rest_and_joins_constant_speed_smoothly():
    t = ca.MX.sym("t")
    th = crank_angle(t, 0.3, SPEED, RAMP)
    f = ca.Function("th", [t], [th, ca.jacobian(th, t), ca.jacobian(ca.jacobian(th, t), t)])
    th0, w0, a0 = (float(x) for x in f(0.0))
    assert (th0, w0, a0) == pytest.approx((0.3, 0.0, 0.0), abs=EXACT)
    below, above = [[float(x) for x in f(RAMP + s)] for s in (-1e-12, 1e-12)]
    # theta, omega, alpha continuous at the end of the ramp (to the 2e-12 s step times the rate)
    assert below == pytest.approx(above, rel=1e-9, abs=1e-6)
    assert above[1] == pytest.approx(SPEED, rel=EXACT)
    for tk in TIMES:
        _, w, a = (float(x) for x in f(tk))
        assert (w, a) == pytest.approx(_omega_alpha(tk), rel=EXACT, abs=1e-9)


def _crank_system(element, n_elements=2):
    beam = _beam(element, n_elements)
    e, v, t = ca.MX.sym("e", beam.n), ca.MX.sym("v", beam.n), ca.MX.sym("t")
    joint = crank(beam, e, "root", t, (0.0, 0.0), A_CRANK, SPEED, RAMP)
    system = MechanicalSystem(e, v, t, ca.MX(0, 1), beam.M, beam.elastic_force(e), joint.C)
    return beam, joint, system


@pytest.mark.parametrize("element", ELEMENTS, ids=lambda el: el.name)
def test_crank_C_Ct_Ctt_are_the_crank_kinematics(element):
    beam, joint, s = _crank_system(element)
    _, Cd, Cdd_rest = s.constraint_derivatives()
    f = ca.Function("c", [s.e, s.v, s.t], [s.C, Cd, Cdd_rest])
    zero = np.zeros(beam.n)
    for t in TIMES:
        th = _theta(t)
        w, a = _omega_alpha(t)
        arm = A_CRANK * np.array([np.cos(th), np.sin(th)])
        arm_t = A_CRANK * w * np.array([-np.sin(th), np.cos(th)])
        arm_tt = A_CRANK * (a * np.array([-np.sin(th), np.cos(th)]) - w**2 * np.array(
            [np.cos(th), np.sin(th)]))
        C, Ct, Ctt = (np.array(x).ravel() for x in f(beam.e0, zero, t))
        # at rest (v = 0) C' = C_t and C'' - C_e e'' = C_tt
        assert C == pytest.approx(np.array([A_CRANK, 0.0]) - arm, abs=EXACT)
        assert Ct == pytest.approx(-arm_t, rel=1e-9, abs=EXACT * SPEED)
        assert Ctt == pytest.approx(-arm_tt, rel=1e-9, abs=EXACT * SPEED**2)
        # and both are the time derivatives of C (central differences)
        Cp, Cm = (np.array(f(beam.e0, zero, t + d)[0]).ravel() for d in (FD_STEP, -FD_STEP))
        scale = A_CRANK * SPEED
        assert (Cp - Cm) / (2 * FD_STEP) == pytest.approx(Ct, abs=FD_TOL * scale)
        Ctp, Ctm = (np.array(f(beam.e0, zero, t + d)[1]).ravel() for d in (FD_STEP, -FD_STEP))
        if t != RAMP:  # alpha has a kink there (jerk jumps), the difference straddles it
            assert (Ctp - Ctm) / (2 * FD_STEP) == pytest.approx(Ctt, abs=1e-5 * scale * SPEED)


@pytest.mark.parametrize("element", ELEMENTS, ids=lambda el: el.name)
def test_index1_accelerations_follow_the_crank(element):
    """A rigid translation riding on the crank: the root's KKT acceleration is the crank tip's."""
    beam, joint, s = _crank_system(element)
    accel = s.accelerations_function()
    root = beam.mesh.node_dofs(0)[:2]
    positions = np.concatenate([beam.mesh.node_dofs(i)[:2] for i in range(beam.mesh.n_nodes)])
    for t in TIMES[1:]:
        th = _theta(t)
        w, a = _omega_alpha(t)
        arm = A_CRANK * np.array([np.cos(th), np.sin(th)])
        e = beam.e0.copy()
        v = np.zeros(beam.n)
        e[positions] += np.tile(arm - [A_CRANK, 0.0], beam.mesh.n_nodes)
        v[positions] = np.tile(A_CRANK * w * np.array([-np.sin(th), np.cos(th)]), beam.mesh.n_nodes)
        acc, lam = (np.array(x).ravel() for x in accel(e, v, t, np.zeros(0)))
        tip_acc = a * np.array([-arm[1], arm[0]]) - w**2 * arm
        assert acc[root] == pytest.approx(tip_acc, rel=KKT_TOL, abs=KKT_TOL * A_CRANK * SPEED**2)
        # and lambda is the force that does it: M a = Q + C_e' lambda with C_e' = I at the root
        # (the beam is unstrained, Q = 0): the root rows of M a
        Ma = np.array(beam.M) @ acc
        assert lam == pytest.approx(Ma[root], rel=1e-9, abs=1e-9 * np.abs(Ma).max())


def test_crank_torque_power_is_the_power_into_the_beam():
    rng = np.random.default_rng(7)
    for _ in range(5):
        th, w = rng.uniform(-np.pi, np.pi), rng.uniform(-200, 200)
        lam = rng.normal(size=2) * 100
        arm = A_CRANK * np.array([np.cos(th), np.sin(th)])
        v_tip = w * np.array([-arm[1], arm[0]])
        M = float(crank_torque(ca.DM(arm), ca.DM(lam)))
        assert M * w == pytest.approx(float(lam @ v_tip), rel=EXACT)


def test_crank_refuses_a_node_off_its_tip():
    beam = _beam(SHEAR, origin=(0.2, 0.0))
    e, t = ca.MX.sym("e", beam.n), ca.MX.sym("t")
    with pytest.raises(ValueError, match="crank length"):
        crank(beam, e, "root", t, (0.0, 0.0), A_CRANK, SPEED, RAMP)


@pytest.mark.parametrize("element", ELEMENTS, ids=lambda el: el.name)
@pytest.mark.parametrize("direction", [(1.0, 0.0), (3.0, 4.0)])
def test_slider_keeps_the_node_on_its_line(element, direction):
    beam = _beam(element)
    e = ca.MX.sym("e", beam.n)
    joint = slider(beam, e, "tip", direction)
    f = ca.Function("C", [e], [joint.C, ca.jacobian(joint.C, e)])
    n = slider_normal(direction)
    assert n @ np.asarray(direction) == pytest.approx(0.0, abs=EXACT)
    assert np.hypot(*n) == pytest.approx(1.0, rel=EXACT)
    tip = beam.mesh.node_dofs("tip")[:2]
    e1 = beam.e0.copy()
    e1[tip] += 0.7 * np.asarray(direction) + 0.01 * n  # along the line, then 1 cm off it
    C, Ce = (np.array(x) for x in f(e1))
    assert C.item() == pytest.approx(0.01, rel=1e-9)
    expected = np.zeros(beam.n)
    expected[tip] = n  # C_e' lambda = lambda n: the guide's force is normal to the line
    assert Ce.ravel() == pytest.approx(expected, abs=EXACT)
    with pytest.raises(ValueError, match="zero vector"):
        slider_normal((0.0, 0.0))


@pytest.mark.parametrize("element", ELEMENTS, ids=lambda el: el.name)
@pytest.mark.parametrize("n_elements", [2, 3])
def test_midspan_deflection_of_a_parabola_and_of_a_rigid_motion(element, n_elements):
    """y = k x (L - x) is cubic-exact on any mesh: w(L/2) = k L^2 / 4; a rigid motion gives 0."""
    beam = _beam(element, n_elements, origin=(0.0, 0.0))
    e = ca.MX.sym("e", beam.n)
    w = ca.Function("w", [e], [beam.midspan_deflection(e)])
    k = 0.2  # 1/m
    x = np.linspace(0.0, L_ROD, n_elements + 1)
    bent = beam.e0.copy()
    for i, xi in enumerate(x):
        d = beam.mesh.node_dofs(i)
        bent[d[:4]] = [xi, k * xi * (L_ROD - xi), 1.0, k * (L_ROD - 2 * xi)]
    assert float(w(bent)) == pytest.approx(k * L_ROD**2 / 4, rel=1e-12)
    c, s_ = np.cos(0.7), np.sin(0.7)
    R = np.array([[c, -s_], [s_, c]])
    rotated = beam.e0.copy()
    for i in range(n_elements + 1):
        d = beam.mesh.node_dofs(i)
        for j in range(0, len(d), 2):
            rotated[d[j : j + 2]] = R @ beam.e0[d[j : j + 2]] + (j == 0) * np.array([0.3, -1.0])
    assert float(w(rotated)) == pytest.approx(0.0, abs=EXACT)
    assert float(w(beam.e0)) == pytest.approx(0.0, abs=EXACT)


@pytest.mark.parametrize("element", ELEMENTS, ids=lambda el: el.name)
def test_projection_lands_on_the_constraints_with_the_least_kinetic_energy_norm(element):
    """The stepper's projection: C = 0 and C' = 0 after it, by a correction M^-1 C_e' mu."""
    beam, _, system = _crank_system(element)
    P = system.projection_function()
    Ce_f = ca.Function("Ce", [system.e, system.t], [ca.jacobian(system.C, system.e)])
    C_f = ca.Function("C", [system.e, system.t], [system.C])
    Cd_f = ca.Function("Cd", [system.e, system.v, system.t], [system.constraint_derivatives()[1]])
    rng = np.random.default_rng(7)
    t = 0.03
    e0 = np.asarray(beam.e0, float) + 1e-3 * rng.normal(size=system.n)
    v0 = rng.normal(size=system.n)
    e1, v1 = (np.array(a).ravel() for a in P(e0, v0, t, []))
    # linear constraints: exact after one step, to rounding of O(1) coordinates
    assert np.abs(np.array(C_f(e1, t))).max() < EXACT
    assert np.abs(np.array(Cd_f(e1, v1, t))).max() < 1e-10  # velocities O(1), speeds ~22 m/s
    M = np.array(system.M)
    Ce = np.array(Ce_f(e1, t))
    # the corrections lie in the range of M^-1 C_e': M de is a combination of the rows of C_e
    for d in (e1 - e0, v1 - v0):
        mu = np.linalg.lstsq(Ce.T, M @ d, rcond=None)[0]
        assert np.abs(Ce.T @ mu - M @ d).max() < 1e-9 * max(1.0, np.abs(M @ d).max())


@pytest.mark.parametrize("element", ELEMENTS, ids=lambda el: el.name)
def test_multipliers_are_the_kkt_multipliers(element):
    """The outputs' lambda (S^-1 factored once, a constant C_e; a joint whose C_e depends on e, a
    rigid distance |r_tip - r_root| = l, takes the KKT path) is a dense KKT solve's."""
    beam, _, crank_system = _crank_system(element)
    tip = beam.mesh.node_dofs(beam.mesh.n_nodes - 1)[:2]
    root = beam.mesh.node_dofs(0)[:2]
    d = crank_system.e[tip] - crank_system.e[root]
    C = ca.vertcat(crank_system.C, ca.dot(d, d) - L_ROD**2)
    distance_system = MechanicalSystem(crank_system.e, crank_system.v, crank_system.t,
                                       crank_system.u, beam.M, crank_system.Q, C)
    rng = np.random.default_rng(3)
    M = np.array(ca.densify(beam.M))
    for system in (crank_system, distance_system):
        Ce, _, Cdd_rest = system.constraint_derivatives()
        parts = ca.Function("parts", [system.e, system.v, system.t], [Ce, system.Q, Cdd_rest])
        for t in TIMES:
            e = np.asarray(beam.e0, float) + 1e-3 * rng.normal(size=system.n)
            v = SPEED * A_CRANK * rng.normal(size=system.n)
            Ce_v, Q_v, rest_v = (np.array(ca.densify(x)) for x in parts(e, v, t))
            K = np.block([[M, -Ce_v.T], [Ce_v, np.zeros((system.m, system.m))]])
            lam = np.linalg.solve(K, np.concatenate([Q_v.ravel(), -rest_v.ravel()]))[system.n:]
            lam_only = np.array(system.multipliers_function()(e, v, t, [])).ravel()
            # two factorisations of the same KKT system (reactions ~1e3-1e7 N from a strained
            # steel rod at 22 m/s): rounding of the largest reaction
            assert np.abs(lam_only - lam).max() <= KKT_TOL * np.abs(lam).max()
