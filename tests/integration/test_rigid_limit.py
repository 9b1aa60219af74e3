"""A stiff flexible pendulum approaches the rigid physical pendulum (Omar & Shabana 2001, sec. 6).

The default pendulum (L = 1.2 m, b x h = 0.02 m x 0.08 m, rho = 5540 kg/m^3, pinned at the root,
released from rest horizontally under g = 9.81 m/s^2) is made stiff (E = 1e8, 1e9 Pa) and compared
with the rigid pendulum

    theta'' = m g (L/2) cos(theta) / I_pin,        theta measured down from the horizontal,

I_pin = m (L^2/3 + h^2/12) for the shear element, whose cross-section gradient r_y carries the
rotary inertia of the section, and m L^2/3 for the cable element (a line of mass). The flexible
beam deviates from it by a quasi-static bending of order 1/E plus a release transient (at t = 0
the unstrained beam falls freely, the rigid one does not); Kelvin-Voigt damping (beta = 2e-3 s)
removes the transient without touching the rigid-body motion. Higher E is much more expensive
(E = 1e11 took minutes), so the limit is checked through its 1/E rate.

    y ^
      |  pin                         g
      o===========================o  |    m = rho b h L = 10.64 kg,  m g = 104.3 N
    root (0, 0)       L = 1.2 m  tip v
"""

import numpy as np
import pytest
import scipy.integrate

from ancf_core.engine.options import SolverOptions
from ancf_core.scene import load_scene
from ancf_core.run.simulation import simulate

pytestmark = pytest.mark.integration

ELEMENTS = ("cable", "shear")
E_SOFT, E_STIFF = 1e8, 1e9  # Pa; a factor 10 apart
DAMPING = 2e-3  # s, Kelvin-Voigt beta: zeta ~ 0.1-1 in the lowest bending modes at these E
N_ELEMENTS = 4  # enough for the quasi-static bending of a stiff beam; runs take 0.1-1.8 s
RIGID_RTOL = 1e-12  # the reference pendulum is solved far below the beam's integration error
LATE = 0.2  # s: the release transient has decayed (damping) when the pin force is compared

# Tip-position error max_t |r_tip - r_rigid| over [0, 1] s, all measured with the settings above.
# 1/E rate: 1.20e-2 / 1.10e-3 = 10.9 (cable), 8.66e-3 / 7.27e-4 = 11.9 (shear); a pure 1/E law
# gives 10, so [7, 14] accepts it with room for the O(1/E^2) terms and nothing slower or faster.
TIP_RATE_RANGE = (7.0, 14.0)
# At E = 1e9 Pa: measured 1.10e-3 m (cable), 7.27e-4 m (shear); bounds ~1.4x the measurement.
TIP_ERROR_STIFF = {"cable": 1.5e-3, "shear": 1.0e-3}  # m
# Mean pin-force error |F - F_rigid| over [0.2, 1] s at E = 1e8 -> 1e9 Pa: 5.67 -> 0.18-0.19 N
# (cable), 4.31 -> 0.092 N (shear), ratios 29-31 and 47 (faster than 1/E: the damping of the
# transient grows with the frequencies, zeta = beta omega / 2 ~ sqrt(E)). Require a factor 5.
FORCE_SHRINK = 5.0
# ... and to be small against m g = 104.3 N at E = 1e9 Pa; bounds ~1.6x the measurement.
FORCE_ERROR_STIFF = {"cable": 0.3, "shear": 0.15}  # N
# Which rigid pendulum? Mean tip error over [0.2, 1] s at E = 1e9 Pa against the pendulum with
# and without the section's rotary inertia m h^2/12: shear 2.74e-4 vs 1.45e-3 m (5.3x closer to
# its own), cable 3.78e-4 vs 1.26e-3 m (3.3x). Require a factor 2.
OWN_INERTIA_FACTOR = 2.0


# The tolerances the numbers above were measured at (the defaults until they became rtol 1e-5 /
# atol 1e-7): the 1/E rate needs the integration error well below the 1e-3 m flexibility at
# E = 1e9 Pa; at rtol 1e-5 the cable's stiff case is 1.9e-3 m off (rate 6.2, rotary test fails).
# atol_v = 100 atol: with the velocities at atol the damped stiff beams were in a failure cycle
# (shear at E = 1e9 Pa: 477 of 1490 steps failed the error test, 1.9 s compiled); at 1e-6 m/s
# 133 of 1153 (0.54 s), the tip within 4e-6 m of that run, against bounds of order 1e-3 m.
TOLERANCES = ("solver.rtol=1e-6", "solver.atol=1e-8", "solver.atol_v=1e-6")


def _scene(element, E):
    return load_scene(None, overrides=[
        f"beam.element={element}", f"beam.elements={N_ELEMENTS}", f"material.E={E}",
        f"material.damping={DAMPING}", "outputs.ry_norm_at=[]", *TOLERANCES])


def _mass(scene):
    b = scene.beam
    return scene.material.rho * b.width * b.height * b.length


def pin_inertia(scene, rotary=None):
    """Moment of inertia (kg m^2) about the pin; ``rotary`` (default: shear) adds m h^2/12."""
    b, m = scene.beam, _mass(scene)
    rotary = b.element == "shear" if rotary is None else rotary
    return m * (b.length**2 / 3 + (b.height**2 / 12 if rotary else 0.0))


def rigid_pendulum(scene, t, inertia):
    """Tip position (m) and pin force (N, ground on beam) of the rigid pendulum at times t (s)."""
    L, g, m = scene.beam.length, scene.gravity.g, _mass(scene)
    k = m * g * (L / 2) / inertia  # 1/s^2

    def rhs(_, y):
        return [y[1], k * np.cos(y[0])]

    sol = scipy.integrate.solve_ivp(rhs, (0.0, t[-1]), [0.0, 0.0], t_eval=t, method="DOP853",
                                    rtol=RIGID_RTOL, atol=RIGID_RTOL)
    theta, omega = sol.y
    alpha = k * np.cos(theta)
    # centre of mass c = (L/2) (cos theta, -sin theta); m c'' = F + m g_vec, g_vec = (0, -g)
    a_c = (L / 2) * np.array([-np.sin(theta) * alpha - np.cos(theta) * omega**2,
                              -np.cos(theta) * alpha + np.sin(theta) * omega**2])
    force = m * a_c - m * np.array([[0.0], [-g]])
    return L * np.cos(theta), -L * np.sin(theta), force


@pytest.fixture(scope="module")
def runs():
    """(element, E) -> (scene, results), simulated once for the whole module."""
    cache = {}

    def get(element, E):
        if (element, E) not in cache:
            scene = _scene(element, E)
            options = SolverOptions.of(scene, compiled=False)
            cache[element, E] = scene, simulate(scene, options, progress=False)
        return cache[element, E]

    return get


def _tip_error(scene, r, inertia=None):
    x, y, _ = rigid_pendulum(scene, r["time"], pin_inertia(scene) if inertia is None else inertia)
    return np.hypot(r["tip_x"] - x, r["tip_y"] - y)


def _late_force_error(scene, r):
    _, _, F = rigid_pendulum(scene, r["time"], pin_inertia(scene))
    late = r["time"] >= LATE - 1e-12
    return np.hypot(r["pin_fx"] - F[0], r["pin_fy"] - F[1])[late].mean()


@pytest.mark.parametrize("element", ELEMENTS)
def test_tip_approaches_rigid_pendulum_like_one_over_E(runs, element):
    soft, stiff = (_tip_error(*runs(element, E)).max() for E in (E_SOFT, E_STIFF))
    rate = soft / stiff
    assert TIP_RATE_RANGE[0] < rate < TIP_RATE_RANGE[1], (soft, stiff)
    assert stiff < TIP_ERROR_STIFF[element]


@pytest.mark.parametrize("element", ELEMENTS)
def test_pin_force_approaches_rigid_pendulum(runs, element):
    """F = m a_c - m g_vec from theta, theta', theta''; the mean after the release transient."""
    soft, stiff = (_late_force_error(*runs(element, E)) for E in (E_SOFT, E_STIFF))
    assert soft / stiff > FORCE_SHRINK, (soft, stiff)
    assert stiff < FORCE_ERROR_STIFF[element]


@pytest.mark.parametrize("element", ELEMENTS)
def test_each_element_carries_its_own_rotary_inertia(runs, element):
    """The shear element's r_y carries m h^2/12 about the centreline; the cable element does not."""
    scene, r = runs(element, E_STIFF)
    late = r["time"] >= LATE - 1e-12
    own = _tip_error(scene, r)[late].mean()
    other = _tip_error(scene, r, pin_inertia(scene, rotary=element != "shear"))[late].mean()
    assert other > OWN_INERTIA_FACTOR * own, (own, other)
