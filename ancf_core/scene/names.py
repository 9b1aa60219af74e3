"""The names a scene may use for a model's inputs and outputs, with their units and descriptions.

The schema validates ``fmu.inputs`` and ``[[inputs]]`` against :data:`INPUTS`, the checks the
stretch columns by :func:`ry_norm_name`; the output table of :mod:`ancf_core.model.outputs`
builds its expressions on top of these names. Plain data, no casadi.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Quantity:
    """A named quantity: an output column or a model input.

    Attributes
    ----------
    name : str
        Column / FMU variable name.
    unit : str
        SI unit ("1" for dimensionless).
    description : str
        What the number is.
    """

    name: str
    unit: str
    description: str


INPUTS = (
    Quantity("tip_force_x", "N", "x force on the tip node"),
    Quantity("tip_force_y", "N", "y force on the tip node"),
    Quantity("root_torque", "N.m", "counter-clockwise moment on the root cross-section"),
    Quantity("pivot_ax", "m/s2", "x acceleration of the first joint's ground point"),
    Quantity("pivot_ay", "m/s2", "y acceleration of the first joint's ground point"),
)
"""Inputs a model can be built with; each is held constant over an integrator call."""

INPUT_NAMES = tuple(d.name for d in INPUTS)
"""The names of :data:`INPUTS`, in their order."""

PIVOT_INPUTS = ("pivot_ax", "pivot_ay")
"""The inputs that move the first joint's ground point (its motion is integrated by the
stepper, so they need a pin joint and cannot be driven by a signal); the others are loads."""


def ry_norm_name(x: float) -> str:
    """Column name of the cross-section stretch at arc length ``x`` (m) from the root, in
    millimetres: ``ry_norm_400mm`` at 0.4 m, ``ry_norm_412p5mm`` at 0.4125 m. No dot: FMI's
    structured naming reads one as a hierarchy."""
    mm = f"{round(x * 1e3, 6):.10g}".replace(".", "p")
    return f"ry_norm_{mm}mm"
