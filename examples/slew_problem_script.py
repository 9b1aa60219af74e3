"""A user's own optimal-control script on the library's transcription: the slew of the cable arm
as an open ``casadi.Opti`` (``ancf_core.ocp.slew_problem``), changed in Opti's own language.

::

          y
          ^    o  tip: at rest at L (cos 60, sin 60) at t = T = 0.2 s
          |   /
     tau  |  /            tau(t): torque on the root cross-section, piecewise linear
      ->  o=============================o  tip: at rest along +x at t = 0
    pin (0, 0)             L = 1 m         aluminium, 2 cable elements, g = 0

The library sets the dynamics, the rest start, the terminal conditions on the modes the grid
holds, the scaling, the initial guess, IPOPT's options and min int tau^2 (``prob.opti.f``, 1.0 =
the rigid optimum). The script adds what its motor needs:

- the torque at rest at both ends: zero rate, i.e. the first and last grid values after the
  zero end values are zero as well (the torque is zero at t = 0 and T already);
- a smoothing term, ``SMOOTHING`` times int (dtau/dt)^2 dt over its value for the rigid
  optimum's ramp (the rigid-optimal torque falls linearly by 2 c over T);
- a torque-rate bound, |dtau/dt| <= ``RATE_BOUND`` times the rigid ramp's rate 2 c / T;

and ``prob.solve()`` solves it and re-simulates the torque with the project's integrator.

Run ``python examples/slew_problem_script.py [--intervals N] [--degree D]``.
"""

from pathlib import Path

import casadi as ca
import numpy as np

from ancf_core.ocp import slew_problem
from ancf_core.scene import load_scene

SCENE = Path(__file__).resolve().parent / "scenes" / "flexible_arm_cable.toml"
ANGLE, DURATION = np.radians(60.0), 0.2  # rad, s: the task
SMOOTHING = 0.05  # weight of the torque-rate term against int tau^2 (both over their rigid values)
RATE_BOUND = 5.0  # |dtau/dt| over the rigid optimum's ramp rate


def main(intervals: int | None = None, degree: int | None = None) -> dict:
    """Build, change and solve the slew; returns the problem, its
    :class:`ancf_core.control.slew_check.RestToRest` and the torque rates (N m/s)."""
    scene = load_scene(SCENE, overrides=["beam.elements=2"])
    prob = slew_problem(scene, ANGLE, DURATION, intervals=intervals, degree=degree)
    opti, tau = prob.opti, prob.torque
    h = prob.t[1] - prob.t[0]
    rate = (tau[1:] - tau[:-1]) / h  # N m/s, constant over each interval
    ramp = float(np.sqrt(prob.cost_scale * 12.0 / DURATION**3))  # 2 c / T of the rigid optimum
    opti.subject_to(tau[1] == 0)
    opti.subject_to(tau[-2] == 0)
    opti.minimize(opti.f + SMOOTHING * h * ca.sumsqr(rate) / (ramp**2 * DURATION))
    opti.subject_to(opti.bounded(-RATE_BOUND, rate / ramp, RATE_BOUND))
    r = prob.solve()
    rates = np.diff(r.torque) / h
    print(f"{r.status} after {r.iterations} iterations ({r.cpu_time:.0f} s CPU), "
          f"{len(r.t) - 1} intervals; objective {r.objective:.3f}; peak torque rate "
          f"{np.abs(rates).max():.0f} N m/s ({np.abs(rates).max() / ramp:.2f} x the rigid ramp)")
    print(f"residual tip vibration: {r.residual_vibration:.2e} m optimal, "
          f"{r.rigid_residual_vibration:.2e} m rigid-optimal "
          f"({r.rigid_residual_vibration / r.residual_vibration:.0f}x less)")
    return {"problem": prob, "result": r, "rates": rates, "ramp": ramp}


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--intervals", type=int, default=None)
    parser.add_argument("--degree", type=int, default=None)
    args = parser.parse_args()
    main(args.intervals, args.degree)
