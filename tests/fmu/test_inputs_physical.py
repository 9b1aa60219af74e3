"""FMU inputs act as the physics says: a tip force bends a cantilever to its static deflection, a
pivot acceleration swings a stiff pendulum like a rigid one in an accelerating frame.

(a) Steel cantilever (examples/scenes/cantilever_tip_force.toml without its own tip load, so
the FMU input ``tip_force_y`` is the only load), held constant from t = 0::

    clamp |==========================================o  tip     L = 1 m, 10 mm x 10 mm,
    root (0, 0)                                      |         E I = 175 N m^2, nu = 0, g = 0
                                                     v  P = 1.75 N (P L^2 / (E I) = 0.01)

Heavier stiffness-proportional damping than the scene's (beta = 0.03 s: zeta = 0.79 in the
first bending mode, omega_1 = 3.516 sqrt(E I / (rho A L^4)) = 52.5 rad/s) lets the suddenly
applied load settle within 0.3 s; damping does not change the static state. References:
Euler-Bernoulli P L^3 / (3 E I) for the cable element (its cubic Hermite shape contains the
exact deflection), Timoshenko P L^3 / (3 E I) + P L / (G A) (k = 1, svk law at nu = 0) for the
shear element, which converges to it at O(h^2) (tests/unit/test_statics.py).

(b) The default pendulum made stiff (E = 1e9 Pa, beta = 2e-3 s, 4 elements, as in
tests/integration/test_rigid_limit.py) with its pin accelerating at constant (a_x, a_y)::

    y ^    a = (a_x, a_y)
      |  pin --> moves                g
      o===========================o   |     m = rho b h L = 10.64 kg, d = L/2
    root (0, 0)       L = 1.2 m   tip v

The rigid reference, theta measured down (clockwise) from +x, tip at p(t) + L (cos, -sin):
in the pin's frame gravity becomes g_eff = (-a_x, -g - a_y), whose moment about the pin gives

    I_pin theta'' = m d ((g + a_y) cos(theta) + a_x sin(theta)),

so a forward push (a_x > 0) swings the hanging beam backwards (theta > 90 deg) and an upward
acceleration acts as stronger gravity. I_pin = m (L^2/3 + h^2/12) for the shear element (the
cross-section's rotary inertia), m L^2/3 for the cable element.
"""

import numpy as np
import pytest
import scipy.integrate

from fmu_support import CANTILEVER, Unpacked, build

pytestmark = pytest.mark.fmu

# --- (a) cantilever ---------------------------------------------------------------------------
P = 1.75  # N, downwards: P L^2 / (E I) = 0.01, deep in the linear range
E, b, L = 2.1e11, 0.01, 1.0  # Pa, m (square section), m
EI, GA = E * b**4 / 12, E / 2 * b * b  # N m^2, N (G = E / 2 at nu = 0)
SETTLE = 0.3  # s; e^(-zeta_1 omega_1 t) = e^(-12.4) = 4e-6 of the initial overshoot
CANTILEVER_ELEMENTS = 4
# Cable: exact on any mesh; what remains is the geometric nonlinearity O((P L^2/(E I))^2) and
# the settling. Measured -8.4e-6 relative at t = 0.3 s (2026-12-14); 1e-4 leaves 10x.
CABLE_STATIC = 1e-4
# Shear, 4 elements: the linear-statics mesh error -1.56e-2 (tests/unit/test_statics.py, L/h =
# 20; it does not depend on slenderness: 1.2e-3 relative spread up to L/h = 500; here L/h =
# 100). Measured -1.567e-2 through the FMU; the band 1e-3 around it is 50x the spread and
# the settling, yet a tenth of the error itself.
SHEAR_MESH_ERROR = -1.56e-2
SHEAR_BAND = 1e-3
# The clamp's reactions balance the load: F_y = P, M = P x_tip (counter-clockwise); measured
# relative errors 4e-6 (force), 7e-6 (moment, the tip moved back by 6.7e-6 m).
REACTION = 1e-4

# --- (b) accelerating pivot -------------------------------------------------------------------
PIVOT = {"pivot_ax": 4.0, "pivot_ay": 2.0}  # m/s^2
L_P, B_P, H_P, RHO, G = 1.2, 0.02, 0.08, 5540.0, 9.81
# (element, stop time): the shear element at E = 1e9 Pa gets expensive after ~0.22 s (CVODES
# takes ~1e-5 s steps, see docs/fmu.md), so it is checked over the first 0.2 s of the swing.
PIVOT_RUNS = [("cable", 0.5), ("shear", 0.2)]
# max_t |r_tip - r_rigid|: the flexible-vs-rigid deviation (the release transient, then the
# quasi-static bending ~ 1/E). Measured 2026-12-14 with this pivot: 1.33e-3 m (cable, 0.5 s),
# 8.8e-4 m (shear, at t = 0.03 s in the release transient); with a static pin 1.10e-3 and
# 7.3e-4 m over 1 s (test_rigid_limit). ~1.5x the measurement. Flipping the sign of a_x
# moves the tip by ~0.6 m at 0.5 s.
RIGID_DEVIATION = {"cable": 2e-3, "shear": 1.3e-3}  # m


@pytest.fixture(scope="module")
def cantilever(tmp_path_factory):
    path = build(tmp_path_factory, "cantilever", CANTILEVER, [
        "loads=[]", "fmu.inputs=['tip_force_y']", f"beam.elements={CANTILEVER_ELEMENTS}",
        "material.damping=0.03"])
    fmu = Unpacked(path)
    yield fmu
    fmu.close()


@pytest.fixture(scope="module")
def pivot_pendulum(tmp_path_factory):
    path = build(tmp_path_factory, "pivot", None, [
        "beam.elements=4", "material.E=1e9", "material.damping=2e-3",
        "outputs.ry_norm_at=[]", "fmu.inputs=['pivot_ax', 'pivot_ay']"])
    fmu = Unpacked(path)
    yield fmu
    fmu.close()


def settled(fmu, element):
    beam = fmu.instance()
    try:
        beam.initialize(element=element)
        out = beam.run(SETTLE, 0.02, {"tip_force_y": -P})
    finally:
        beam.free()
    return out[-1]


def test_cable_cantilever_settles_at_the_euler_bernoulli_deflection(cantilever):
    final = settled(cantilever, "cable")
    deflection = P * L**3 / (3 * EI)
    assert -final["tip_y"] / deflection - 1 == pytest.approx(0.0, abs=CABLE_STATIC)
    assert final["clamp_fy"] == pytest.approx(P, rel=REACTION)
    assert final["clamp_m"] == pytest.approx(P * final["tip_x"], rel=REACTION)


def test_shear_cantilever_settles_at_timoshenko_within_the_mesh_error(cantilever):
    final = settled(cantilever, "shear")
    deflection = P * L**3 / (3 * EI) + P * L / GA
    error = -final["tip_y"] / deflection - 1
    assert error == pytest.approx(SHEAR_MESH_ERROR, abs=SHEAR_BAND)
    assert final["clamp_fy"] == pytest.approx(P, rel=REACTION)
    assert final["clamp_m"] == pytest.approx(P * final["tip_x"], rel=REACTION)


def rigid_tip(t, element, ax, ay):
    """Tip of the rigid pendulum on the accelerating pin (module docstring), at times t (s)."""
    m, d = RHO * B_P * H_P * L_P, L_P / 2
    inertia = m * (L_P**2 / 3 + (H_P**2 / 12 if element == "shear" else 0.0))

    def rhs(_, y):
        return [y[1], m * d / inertia * ((G + ay) * np.cos(y[0]) + ax * np.sin(y[0]))]

    sol = scipy.integrate.solve_ivp(rhs, (0, t[-1]), [0.0, 0.0], t_eval=t, rtol=1e-12, atol=1e-12)
    theta = sol.y[0]
    return 0.5 * ax * t**2 + L_P * np.cos(theta), 0.5 * ay * t**2 - L_P * np.sin(theta)


@pytest.mark.parametrize("element, stop", PIVOT_RUNS)
def test_stiff_pendulum_on_accelerating_pivot_swings_like_the_rigid_one(pivot_pendulum, element, stop):
    beam = pivot_pendulum.instance()
    try:
        beam.initialize(element=element)
        out = beam.run(stop, 0.01, PIVOT)
    finally:
        beam.free()
    x, y = rigid_tip(out["time"], element, PIVOT["pivot_ax"], PIVOT["pivot_ay"])
    deviation = np.hypot(out["tip_x"] - x, out["tip_y"] - y)
    assert deviation.max() < RIGID_DEVIATION[element]
    # the pin follows the prescribed motion: the constraint holds relative to the moving point
    assert np.max(out["constraint_residual"]) < 1e-9
