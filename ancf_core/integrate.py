"""Time integration of a scene's index-reduced DAE with CasADi's SUNDIALS interfaces.

The integrator is built once per run over a relative output grid of one chunk; the DAE's time
is shifted by a parameter so that the same integrator advances every chunk. Chunks give the
progress bar its ticks and keep every output computed before a failure.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from tqdm import tqdm

from casadi_models.dae import Dae, build_dae
from ancf_core.compiled import resolve_dae
from ancf_core.model import SceneModel

log = logging.getLogger(__name__)

METHOD_FORMS = {"index1": "index1", "ggl": "ggl", "eliminate": "eliminated"}
CHUNK_SECONDS = 1.0  # simulated seconds per integrator call: one progress tick, one restart
# IDACalcIC's trial step (s) for a restart whose consistent-initialisation failed with the usual
# 1 ms: measured at t = 19 s of the 20 s default pendulum (velocities up to 290 1/s, the largest
# eigenvalue of M^-1 K 2.4e6 1/s^2): IDA_LINESEARCH_FAIL at 1e-3, 1e-4 and 1e-5 s, passes at 1e-6
# and 1e-8 s (with z held to atol 1e-9; since Z_ATOL_FLOOR the 1 ms trial passes there too).
# Used only after a failure, so runs that pass keep their step sequence.
RESTART_FIRST_TIME = 1e-6
# Absolute tolerance of GGL's z = [e'', lambda, mu] in IDAS's Newton convergence test
# (suppress_algebraic keeps z out of the error test only; the Newton test weighs every
# component). At the scene's atol (1e-6 m/s^2, N, m/s) the index-2 corrections do not converge:
# 24005 steps and 11958 convergence failures to t = 2 ms on the 4-element shear slider-crank,
# 287 steps with 1 for the accelerations (measured). 1e-3: the fewest steps over the scenes
# measured (1e-1 to 1 hit error-test-failure bursts there); the states carry the accuracy.
GGL_Z_ATOL = 1e-3
# The index-1 z = [e'', lambda] at the scene's atol, but not below this floor (m/s^2, N): at
# atol 1e-11 (rtol 1e-9) IDACalcIC's line search failed at restarts of the FMU stepper
# (t = 0.183 s of the default pendulum, 0.296 s of the 6-element cable, h = 1 ms), the KKT z
# being exact only to round-off; with the floor 1e-8 both run to 1 s at rtol 1e-9 and 1e-10
# (tests/integration/test_stepper.py), and the restart at t = 19 s of the 20 s default pendulum
# (atol 1e-9) initialises with the 1 ms trial step (tests/integration/test_stability.py). With
# atol_v > 0 (BDF-2 at loose tolerances) z gets 1: 1e-3 made the cable's 1 mm runs 1.7-2x dearer.
Z_ATOL_FLOOR = 1e-8
# Share of IDAS steps that fail its error test above which a run is in a failure cycle: the
# damped steel cantilevers at atol_v = atol failed 50-92 % of their steps (12x the cost of the
# scenes' atol_v = 100 atol, up to 4e-6 m off at rtol 1e-8; docs/performance.md, "Velocity
# tolerance on damped steel"), healthy runs measured 0-5 % (the default pendulum 0-2 %).
FAILURE_CYCLE_SHARE = 0.25


class IntegrationError(RuntimeError):
    """IDAS stopped before the end time; ``results`` holds every output computed before that."""

    def __init__(self, message: str, t_reached: float, reason: str, results=None):
        super().__init__(message)
        self.t_reached = t_reached
        self.reason = reason
        self.results = results


@dataclass(frozen=True)
class Trajectory:
    """States at the output times of one run.

    Attributes
    ----------
    t : numpy.ndarray
        Output times (s), starting at 0.
    e, v : numpy.ndarray
        (n_times, n) nodal coordinates and velocities.
    stats : dict
        Integrator statistics summed over the chunks, CPU and wall times (s).
    failure : str or None
        The solver's reason when it stopped early.
    """

    t: np.ndarray
    e: np.ndarray
    v: np.ndarray
    stats: dict = field(default_factory=dict)
    failure: str | None = None


def plugin(dae: Dae) -> str:
    """The SUNDIALS solver for a DAE form: IDAS with algebraic variables, CVODES for an ODE."""
    return "idas" if dae.z.numel() else "cvodes"


def integrator_options(solver, dae: Dae, first_time: float = 1e-3) -> dict:
    """IDAS or CVODES options for ``dae`` from the scene's ``[solver]`` table (docs/scenes.md)."""
    name = plugin(dae)
    opts = {
        "reltol": solver.rtol,
        "abstol": solver.atol,
        "max_num_steps": int(solver.max_steps),
        "disable_internal_warnings": True,
    }
    # CasADi 3.8.2: IDAS honours max_multistep_order, CVODES only max_order (measured: CVODES
    # kept order 5 with max_multistep_order = 2)
    opts["max_multistep_order" if name == "idas" else "max_order"] = int(solver.max_order)
    if name == "idas":
        opts.update({
            # z = [e'', lambda(, mu)] is a function of the states in the index-1 form and must
            # stay out of the error test in the index-2 (GGL) form; the states carry accuracy.
            "suppress_algebraic": True,
            # z0 comes from the exact KKT solve at every (re)start; IDACalcIC then finds x'.
            # first_time scales its trial step: the default (the last output time) failed, and
            # so did 5 ms on the steel cantilever (IDA_CONV_FAIL at t = 0); 1 ms passed. Without
            # IDACalcIC, x' = 0 failed there too, and the exact x' as init_xdot cost 80x more
            # steps (measured, cause not found).
            "calc_ic": True,
            "first_time": min(first_time, 1e-3),
        })
        # CasADi's default "qr" declares its sparse QR singular when a diagonal entry of R
        # falls below an absolute 1e-12 (its eps option). GGL's Newton matrix couples the
        # position constraints to lambda through h^2, and its rows are in N, m and m/s
        # (row norms 1 to 1e9 on the steel scenes): min |R_ii| is 3.6e-13 at h = 1e-6 on
        # the 8-element cable slider-crank, IDACalcIC's first trial step, so every
        # factorisation "failed" (IDA_NO_RECOVERY), and step cuts only shrink it (the steel
        # cantilever went to h = 1e-21, IDA_CONV_FAIL). CSparse's LU pivots instead, and on the
        # index-1 form it is also faster: default pendulum 76 against 83 ms per run, compiled
        # (docs/performance.md, "Late evening"); the cable ties.
        opts["linear_solver"] = "csparse"
    atol_v = getattr(solver, "atol_v", 0.0)
    if atol_v > 0 and name != "idas":
        raise ValueError(f"solver.atol_v = {atol_v!r}: per-component tolerances need IDAS (the "
                         f"'index1' or 'ggl' method); CasADi's CVODES has no abstolv")
    if name == "idas":
        # Velocities may get their own absolute tolerance (m/s): the stiff axial and
        # cross-section modes carry velocity oscillations of tiny displacement that need not be
        # resolved. IDAS reads abstolv over [x; z]; z is out of the error test but not out of
        # the Newton convergence test (z_atol).
        n = dae.state.size1_in(0)  # full coordinates; state() picks the form's layout
        x_atol = dae.state(np.full(n, solver.atol),
                           np.full(n, atol_v if atol_v > 0 else solver.atol))
        opts["abstolv"] = np.array(x_atol).ravel().tolist() + [z_atol(solver, dae)] * dae.z.numel()
    return opts


def failure_cycle_advice(stats: dict, solver) -> str | None:
    """A warning when IDAS (or CVODES) failed its error test on more than FAILURE_CYCLE_SHARE of
    its steps (at least 100 steps), else None: the run was far dearer, and often less accurate,
    than its tolerances promise."""
    steps, fails = int(stats.get("nsteps", 0)), int(stats.get("netfails", 0))
    if steps < 100 or fails <= FAILURE_CYCLE_SHARE * steps:
        return None
    hint = ("set solver.atol_v (m/s) to about 100 atol for a stiff, damped scene"
            if getattr(solver, "atol_v", 0.0) <= 0 else "tighten rtol or loosen solver.atol_v")
    return (f"the integrator failed its error test on {fails} of {steps} steps "
            f"({100 * fails / steps:.0f} %): a failure cycle, usually fast damped modes whose "
            f"velocities are held to atol = {solver.atol:g}; {hint} (docs/performance.md, "
            f"\"Velocity tolerance on damped steel\")")


def z_atol(solver, dae: Dae) -> float:
    """IDAS's absolute tolerance of z in its Newton test and IDACalcIC (m/s^2, N, ...)."""
    if dae.form == "ggl":
        return GGL_Z_ATOL
    return 1.0 if getattr(solver, "atol_v", 0.0) > 0 else max(solver.atol, Z_ATOL_FLOOR)


def chunk_dae(dae: Dae) -> dict:
    """The DAE dict of one chunk: its time is relative, p = [inputs; time offset (s)]."""
    t_off = ca.MX.sym("t_offset")
    shifted = ca.substitute([dae.ode, dae.alg], [dae.t], [dae.t + t_off])
    d = dae.casadi_dict()
    d["ode"] = shifted[0]
    if "alg" in d:
        d["alg"] = shifted[1]
    d["p"] = ca.vertcat(dae.p, t_off)
    return d


def build_integrator(dae: Dae, grid: np.ndarray, solver, library: ca.Function | None = None,
                     first_time: float | None = None) -> ca.Function:
    """IDAS/CVODES Function over the relative ``grid`` (s) with p = [inputs; time offset (s)].

    ``library``: the compiled :func:`chunk_dae` (None: interpreted). ``first_time`` (s):
    IDACalcIC's trial step, at most 1 ms; default: the first output time.
    """
    opts = integrator_options(solver, dae, float(grid[0]) if first_time is None else first_time)
    return make_integrator("ancf", plugin(dae), library or chunk_dae(dae), list(grid), opts)


def make_integrator(name: str, solver_name: str, dae, grid: list, opts: dict) -> ca.Function:
    """``casadi.integrator`` from t = 0 over ``grid`` (s) for a DAE dict or Function."""
    return ca.integrator(name, solver_name, dae, 0.0, grid, opts)


def integrate(model: SceneModel, u=None, form: str | None = None, compiled: bool | None = None,
              progress: bool | None = None) -> Trajectory:
    """Integrate the scene's motion from its reference configuration at rest.

    Parameters
    ----------
    model : SceneModel
        The built model.
    u : array_like, optional
        Constant inputs (units of ``model.inputs``); zeros by default.
    form : str, optional
        ``"index1"``, ``"ggl"`` or ``"eliminated"``; default from ``scene.solver.method``.
    compiled : bool or "auto", optional
        Run the DAE as compiled C from the code cache (:mod:`ancf_core.codecache`); default
        ``scene.solver.compiled`` ("auto": when a C compiler is found).
    progress : bool, optional
        Show a tqdm bar; default: only on a terminal.
    """
    solver = model.scene.solver
    form = form or METHOD_FORMS[solver.method]
    system = model.system
    u = model.default_u() if u is None else np.asarray(u, float)
    dae = build_dae(system, form, solver.baumgarte)
    n_out = int(round(solver.t_end / solver.dt_out))
    times = np.linspace(0.0, n_out * solver.dt_out, n_out + 1)
    per_chunk = max(1, min(n_out, int(round(CHUNK_SECONDS / solver.dt_out))))
    cpu0, wall0 = time.process_time(), time.perf_counter()
    library = resolve_dae(model, dae, "chunk", chunk_dae,
                          solver.compiled if compiled is None else compiled)
    e0, v0 = model.beam.e0, np.zeros(system.n)
    integrators = {}

    def chunk(n: int, first_time: float | None = None) -> ca.Function:
        # built once per chunk length (at most three) and trial step
        if (n, first_time) not in integrators:
            integrators[n, first_time] = build_integrator(dae, times[1 : n + 1], solver,
                                                          library, first_time)
        return integrators[n, first_time]

    chunk(per_chunk)
    build_cpu = time.process_time() - cpu0
    started_at = time.time()  # Unix time (s) at which stepping starts: for start-up studies
    X, failure = [np.array(dae.state(e0, v0)).T], None  # blocks of states, one row per output
    stats = {"nsteps": 0, "nfevals": 0, "nlinsetups": 0, "netfails": 0}
    bar = tqdm(total=n_out, unit="out", disable=None if progress is None else not progress)
    k = 0
    while k < n_out and failure is None:
        take = min(per_chunk, n_out - k)
        xs, failure = _restart(chunk, take, dae, system, X[-1][-1], times[k], u, stats)
        if failure is not None and take > 1:
            failure = None  # redo the chunk output by output to keep what was reached
            for _ in range(take):
                xs, failure = _restart(chunk, 1, dae, system, X[-1][-1], times[k], u, stats)
                if failure is not None:
                    break
                X.append(xs)
                k += 1
                bar.update(1)
            continue
        X.append(xs)
        k += len(xs)
        bar.update(len(xs))
    bar.close()
    stats.update(cpu_time=time.process_time() - cpu0, wall_time=time.perf_counter() - wall0,
                 build_cpu_time=build_cpu, started_at=started_at, form=form, compiled=library is not None, chunks=-(-n_out // per_chunk))
    advice = failure_cycle_advice(stats, solver)
    if advice:
        log.warning(advice)
    Xa = np.vstack(X).T
    N = Xa.shape[1]
    e, v = dae.split(Xa, times[:N], u)
    return Trajectory(times[:N], e, v, stats, failure)


def _restart(chunk, n: int, dae: Dae, system, x, t: float, u, stats: dict):
    """:func:`_advance` over ``n`` outputs; once more with a tiny IDACalcIC step if that failed."""
    xs, failure = _advance(chunk(n), dae, system, x, t, u, stats)
    if failure is not None and "IDACalcIC" in failure:
        xs, failure = _advance(chunk(n, RESTART_FIRST_TIME), dae, system, x, t, u, stats)
    return xs, failure


def _advance(F: ca.Function, dae: Dae, system, x, t: float, u, stats: dict):
    """One integrator call from state x at time t (s): (the states at its outputs, one row each;
    the failure or None).

    The call starts from the exact algebraic variables of x (KKT solve): IDAS's own z at the end
    of the previous call is only Newton-consistent, and restarting from it failed.
    """
    p = np.concatenate([u, [t]])
    try:
        if dae.z.numel():
            e, v = dae.coordinates(x, t, u)
            z = dae.initial_algebraic(system, np.array(e).ravel(), np.array(v).ravel(), t, u)
            res = F(x0=x, z0=z, p=p)
        else:
            res = F(x0=x, p=p)
    except RuntimeError as err:
        return np.zeros((0, np.size(x))), _reason(err, F)
    _accumulate(stats, F.stats())
    return np.array(res["xf"]).T, None


def _accumulate(total: dict, stats: dict) -> None:
    for key in ("nsteps", "nfevals", "nlinsetups", "netfails"):
        total[key] += int(stats.get(key, 0))


def _reason(err: Exception, F: ca.Function) -> str:
    lines = [ln.strip() for ln in str(err).splitlines() if ln.strip()]
    flag = next((ln for ln in lines if "IDA_" in ln or "return flag" in ln.lower()), lines[-1] if lines else "")
    return flag
