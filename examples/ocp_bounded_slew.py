"""A user's own task on the library call: turn the cable arm by 60 degrees in 0.15 s, rest to
rest, with the motor's torque limit |tau| <= 20.9 N m, and compare with the rigid-body optimum.

Run ``python examples/ocp_bounded_slew.py [--intervals 40]``.
"""

from pathlib import Path

import numpy as np

from ancf_core.rest_to_rest import rest_to_rest
from ancf_core.scene import load_scene

SCENE = Path(__file__).resolve().parent / "scenes" / "flexible_arm_cable.toml"


def main(intervals: int = 40, degree: int | None = None):
    """Solve the bounded slew; returns the :class:`ancf_core.control.rest_to_rest.RestToRest`."""
    r = rest_to_rest(load_scene(SCENE), np.radians(60.0), 0.15, torque_bound=20.9,
                     intervals=intervals, degree=degree)
    print(f"{r.status} after {r.iterations} iterations ({r.wall_time:.0f} s); peak torque "
          f"{np.abs(r.torque).max():.2f} N m; int tau^2 = {r.objective:.3f} x the rigid optimum")
    print(f"residual tip vibration: {r.residual_vibration:.2e} m optimal, "
          f"{r.rigid_residual_vibration:.2e} m rigid-optimal "
          f"({r.rigid_residual_vibration / r.residual_vibration:.0f}x less)")
    return r


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--intervals", type=int, default=40)
    main(parser.parse_args().intervals)
