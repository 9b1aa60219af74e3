"""The check of a rest-to-rest slew (:mod:`ancf_core.control.rest_to_rest`): a torque sequence
re-simulated by the project's own integrator (:class:`ancf_core.engine.stepper.Stepper`), and the
tip's distance from its target, during and after the torque.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ancf_core.engine.stepper import Stepper

AFTER = 1.0  # s simulated with zero torque after T to measure the residual vibration
DT_AFTER = 2e-3  # s between samples of the residual vibration (mode 2 of 2 cable elements: 15 ms)


def midpoint_torques(grid_torques, T: float, per_interval: int) -> np.ndarray:
    """The piecewise-linear torque through ``grid_torques`` (N + 1 values, N m) at the midpoints
    of ``per_interval`` equal steps per interval: what a Stepper holds over each step."""
    N = len(grid_torques) - 1
    t = (np.arange(N * per_interval) + 0.5) * T / (N * per_interval)
    return np.interp(t, np.linspace(0.0, T, N + 1), grid_torques)


def resimulate(stepper: Stepper, torques, h: float, after: float = AFTER,
               dt: float = DT_AFTER) -> dict:
    """Hold each of ``torques`` (N m) for ``h`` (s), then zero torque for ``after`` (s), sampling
    every ``dt`` (s). Returns time (s), tip_x, tip_y (m), the torque sequence and the root
    cross-section's angle (rad) at the end of the torque."""
    names = stepper.model.output_names
    ix, iy = names.index("tip_x"), names.index("tip_y")
    stepper.reset()
    rows = [stepper.outputs()]
    for u in torques:
        stepper.step(h, [u])
        rows.append(stepper.outputs())
    e, _ = stepper.coordinates()
    root_angle = float(stepper.model.beam.section_angle(ca.DM(e), "root"))
    for _ in range(int(round(after / dt))):
        stepper.step(dt, [0.0])
        rows.append(stepper.outputs())
    y = np.array(rows)
    return {"time": y[:, 0], "tip_x": y[:, ix], "tip_y": y[:, iy], "root_angle_T": root_angle,
            "torque": np.append(torques, 0.0), "T": len(torques) * h}


def tip_deviation(run: dict, target) -> np.ndarray:
    """|r_tip - target| (m) at every sample of a :func:`resimulate` run."""
    return np.hypot(run["tip_x"] - target[0], run["tip_y"] - target[1])


def residual_vibration(run: dict, target) -> float:
    """Largest tip distance (m) from ``target`` after the torque of a :func:`resimulate` run."""
    after = run["time"] >= run["T"] - 1e-12
    return float(tip_deviation(run, target)[after].max())
