"""A solved slew checked the way a user would (:class:`RestToRest`): the optimal torque and the
rigid-body optimum under the same bound re-simulated by the project's integrator
(:mod:`ancf_core.control.resimulation`), the residual vibration after T, the OCP's own motion
against the re-simulated one, and a warning when the grid leaves excited modes free
(:mod:`ancf_core.control.grid`).
"""

from __future__ import annotations

import sys
import time
import warnings
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ancf_core.control.grid import free_mode_report, free_modes
from ancf_core.control.resimulation import midpoint_torques, residual_vibration, resimulate

SUBSTEPS = 10  # re-simulation steps per OCP interval, the torque held at each step's midpoint
# value: a piecewise-linear torque so applied gives the same residual vibration to 1 % as 40 do


@dataclass(frozen=True)
class RestToRest:
    """The solved task and its check by re-simulation.

    Attributes
    ----------
    converged : bool
        IPOPT reported success.
    status : str
        IPOPT's return status.
    iterations : int
        IPOPT iterations of the call (all starts).
    starts : tuple
        (guess, iterations, IPOPT status) of each start: ``"sine"`` (the problem's initial
        guess), then ``"linear"`` only if IPOPT failed from the first.
    objective : float
        The NLP's objective at the optimum: int tau^2 dt over that of the rigid arm's optimum
        under the same bound (-), plus what a user added to it.
    t, torque : numpy.ndarray
        Grid times (s) and torques (N m); the torque is linear in between, zero at both ends.
    residual_vibration : float
        Largest tip distance (m) from the target over
        :data:`ancf_core.control.resimulation.AFTER` s after T, the optimal torque
        re-simulated with the full model.
    rigid_residual_vibration : float
        The same for the rigid arm's optimal torque.
    prediction_error : float
        Largest tip distance (m) over the grid times between the OCP's own motion and the
        re-simulation with the full model: the transcription's error, plus, for a shear-deformable
        element, that of its quasi-static cross-sections.
    held_modes : numpy.ndarray
        Frequencies (rad/s) of the modes held at rest at T.
    free_modes : tuple
        (omega (rad/s), expected tip residual (m)) of the modes the grid leaves free that the
        optimal torque excites (:func:`ancf_core.control.grid.free_modes`); a warning names
        them. Empty when the grid holds every excited mode.
    wall_time : float
        Wall time (s) of the whole call: transcription, guess, IPOPT, re-simulations.
    cpu_time : float
        CPU time (s) of this process over the call (on a loaded machine, what the call cost).
    runs : dict
        The two re-simulations (``"optimal"``, ``"rigid"``) as
        :func:`ancf_core.control.resimulation.resimulate` returns them: time (s), tip_x, tip_y
        (m), torque (N m per step), for plots.
    """

    converged: bool
    status: str
    iterations: int
    objective: float
    t: np.ndarray
    torque: np.ndarray
    residual_vibration: float
    rigid_residual_vibration: float
    held_modes: np.ndarray
    wall_time: float
    prediction_error: float = float("nan")
    cpu_time: float = float("nan")
    starts: tuple = ()
    free_modes: tuple = ()
    runs: dict = field(default_factory=dict, compare=False, repr=False)


def check(tr, stepper, rigid, scene, angle: float, v_opt: np.ndarray, objective: float,
          stats: dict, starts: list, wall: float, cpu: float) -> RestToRest:
    """The :class:`RestToRest` of the transcription ``tr``'s solution ``v_opt`` ([V; U]):
    re-simulations of it and of ``rigid`` (:class:`ancf_core.control.slew_torques.RigidOptimum`)
    by ``stepper``; ``wall``/``cpu``: the call's start times (s)."""
    N, T, h = tr.N, tr.T, tr.h
    torque = np.concatenate([[0.0], tr.u_scale * v_opt[tr.n_free :], [0.0]])
    fine = (np.arange(N * SUBSTEPS) + 0.5) * h / SUBSTEPS
    target = scene.beam.length * np.array([np.cos(angle), np.sin(angle)])
    runs = {"optimal": resimulate(stepper, midpoint_torques(torque, T, SUBSTEPS), h / SUBSTEPS),
            "rigid": resimulate(stepper, rigid.torque(fine), h / SUBSTEPS)}
    residual = {name: residual_vibration(run, target) for name, run in runs.items()}
    predicted = _grid_tips(tr, v_opt)
    resimulated = np.column_stack([runs["optimal"][k][: N * SUBSTEPS + 1 : SUBSTEPS]
                                   for k in ("tip_x", "tip_y")])
    free = tuple(free_modes(tr.ocp, torque, T, rigid.torque(np.linspace(0.0, T, N + 1))))
    if free:
        warnings.warn(f"intervals={N}: {free_mode_report(free)}", stacklevel=_caller())
    return RestToRest(
        converged=bool(stats["success"]), status=stats["return_status"],
        iterations=sum(n for _, n, _ in starts), objective=objective,
        t=np.linspace(0.0, T, N + 1), torque=torque, starts=tuple(starts),
        residual_vibration=residual["optimal"], rigid_residual_vibration=residual["rigid"],
        prediction_error=float(np.hypot(*(predicted - resimulated).T).max()),
        held_modes=tr.modes, free_modes=free, wall_time=time.perf_counter() - wall,
        cpu_time=time.process_time() - cpu, runs=runs)


def _caller() -> int:
    """warnings.warn's stacklevel of the first caller outside ancf_core, from check(): the
    warning is about the user's call (rest_to_rest, or SlewProblem.solve), so it names that."""
    level, frame = 1, sys._getframe(1)
    while frame is not None and frame.f_globals.get("__name__", "").startswith("ancf_core."):
        level, frame = level + 1, frame.f_back
    return level


def _grid_tips(tr, v: np.ndarray) -> np.ndarray:
    """(N + 1, 2) tip positions (m) of the transcription's variables ``v`` at the grid times."""
    f = ca.Function("tips", [tr.V, tr.U], [tr.tip.T])
    return np.array(f(v[: tr.n_free], v[tr.n_free :]))
