"""A PD controller as a pythonfmu co-simulation slave: the second FMU of the co-simulation tests.

It reads the tip of a pendulum pinned at the origin and returns the moment on the root that
drives the beam's chord angle phi = atan2(tip_y, tip_x) (rad, counter-clockwise from +x) to
``phi_target``::

    root_torque = -k (phi - phi_target) - c phi_dot,   phi_dot = (x vy - y vx) / (x^2 + y^2)

It has no state: the output is computed from the inputs whenever it is read (direct
feedthrough), so it is consistent in initialisation mode too. The file stem is unique because
pythonfmu imports the slave module by its stem.
"""

from __future__ import annotations

import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

INPUTS = (("tip_x", 1.2, "x position of the beam's tip (m)"),
          ("tip_y", 0.0, "y position of the beam's tip (m)"),
          ("tip_vx", 0.0, "x velocity of the beam's tip (m/s)"),
          ("tip_vy", 0.0, "y velocity of the beam's tip (m/s)"))
PARAMETERS = (("k", 20.0, "stiffness gain (N m/rad)"),
              ("c", 10.0, "damping gain (N m s/rad)"),
              ("phi_target", -math.pi / 2, "target chord angle from +x, counter-clockwise (rad)"))


def pd_torque(x: float, y: float, vx: float, vy: float, k: float, c: float, target: float) -> float:
    """The PD law of the module docstring (N m) from tip position (m) and velocity (m/s)."""
    phi = math.atan2(y, x)
    r2 = x * x + y * y
    phi_dot = (x * vy - y * vx) / r2 if r2 > 0 else 0.0  # r2 = 0: no tip position read yet
    return -k * (phi - target) - c * phi_dot


class PdController(Fmi2Slave):
    """PD law on the chord angle of a pinned beam; output ``root_torque`` (N m)."""

    author = "ancf-beam tests"
    description = "PD controller of a pinned beam's chord angle (root torque from tip motion)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.modelName = "pd_controller"
        for name, start, text in INPUTS:
            setattr(self, name, start)
            self.register_variable(Real(name, causality=Fmi2Causality.input,
                                        variability=Fmi2Variability.continuous, description=text))
        for name, start, text in PARAMETERS:
            setattr(self, name, start)
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed, description=text))
        self.register_variable(Real("root_torque", causality=Fmi2Causality.output,
                                    variability=Fmi2Variability.continuous,
                                    description="counter-clockwise moment on the beam's root (N m)",
                                    getter=self.torque))

    def torque(self) -> float:
        """``root_torque`` (N m) from the current inputs."""
        return pd_torque(self.tip_x, self.tip_y, self.tip_vx, self.tip_vy,
                         self.k, self.c, self.phi_target)

    def do_step(self, current_time: float, step_size: float) -> bool:
        return True
