"""Energy and constraint invariants of whole pendulum runs (Omar & Shabana 2001, sec. 6).

Undamped, T + U + V is a first integral: its drift is integration error and shrinks with the
tolerance. The pin's constraint C = r_root - r_ground is linear in the nodal coordinates; a BDF
method (linear in the states) keeps linear invariants exactly, so with the index-1 form the
residual stays at rounding level however long the run, Baumgarte terms or not. With Kelvin-Voigt
damping the energy can only decrease.

    pin o=========================o tip     default: 12 shear elements, E = 0.7 MPa, g = 9.81
"""

import dataclasses

import numpy as np
import pytest

from ancf_core.engine.options import SolverOptions
from ancf_core.engine.integrate import IntegrationError
from ancf_core.scene import load_scene
from ancf_core.run.simulation import simulate

pytestmark = pytest.mark.integration

RTOL_LOOSE, RTOL_TIGHT = 1e-5, 1e-7
ATOL_PER_RTOL = 1e-2  # atol = 1e-2 rtol: states are O(0.1-1) (m, -, m/s), so rtol governs
# drift = ptp(T + U + V) over [0, 1] s; measured drift / (rtol max|V|), max|V| = 72.3 J (shear),
# 73.3 J (cable): 1.2e-3, 3.3e-3 (shear, rtol 1e-5, 1e-7), 5.7e-4, 1.4e-3 (cable). Bound 3x above.
DRIFT_PER_RTOL = 1e-2
# drift(1e-5) / drift(1e-7): 8.36e-7 / 2.41e-8 = 35 (shear), 4.15e-7 / 1.00e-8 = 41 (cable), i.e.
# drift ~ rtol^0.8. Require a factor 10 for the factor 100 in rtol.
DRIFT_REDUCTION = 10.0
LONG_RUN = 10.0  # s
BAUMGARTE = 5.0  # 1/s: a correction rate well below the step rates, so it does not stiffen
# max |C| over 10 s, 4 shear elements: measured 3e-21 m (index1), 4e-22 m (Baumgarte 5/s), i.e.
# rounding of the zero acceleration of the pin node; integration error would show as >= 1e-10 m.
RESIDUAL = 1e-12  # m
DAMPING = 1e-3  # s, beta: zeta ~ 0.01-0.1 in the lowest modes of the soft pendulum
# Damped, beta = 1e-3 s: the largest increase of T + U + V between outputs is -1.08e-4 J (it falls
# at every output); allow the undamped drift bound at rtol 1e-6 (7e-7 J) as noise.
ENERGY_NOISE = DRIFT_PER_RTOL * 1e-6 * 72.3  # J
# Energy lost over 1 s with beta = 1e-3 s: measured 0.847 J (of 72 J exchanged); require 0.1 J so
# that a damping term that does nothing fails.
MIN_LOSS = 0.1  # J


def _pendulum(element="shear", overrides=()):
    base = [] if element == "shear" else ["beam.element=cable", "outputs.ry_norm_at=[]"]
    return load_scene(None, overrides=base + list(overrides))


def _energy_drift(scene, rtol):
    """(ptp of T + U + V, max |V|) (J) of a run at ``rtol`` (atol = ATOL_PER_RTOL rtol)."""
    # the scene resolves the solver: with atol set, the velocities are held to it (atol_v = 0)
    scene = dataclasses.replace(scene, solver=dataclasses.replace(
        scene.solver, rtol=rtol, atol=ATOL_PER_RTOL * rtol))
    r = simulate(scene, SolverOptions.of(scene, compiled=False), progress=False)
    return np.ptp(r["energy_total"]), np.abs(r["energy_potential"]).max()


@pytest.mark.parametrize("element", ["shear", "cable"])
def test_energy_drift_scales_with_rtol(element):
    scene = _pendulum(element)
    assert scene.material.damping == 0.0
    drifts = {}
    for rtol in (RTOL_LOOSE, RTOL_TIGHT):
        drift, v_max = _energy_drift(scene, rtol)
        assert drift < DRIFT_PER_RTOL * rtol * v_max, (rtol, drift)
        drifts[rtol] = drift
    assert drifts[RTOL_LOOSE] > DRIFT_REDUCTION * drifts[RTOL_TIGHT], drifts


@pytest.mark.parametrize("baumgarte", [0.0, BAUMGARTE], ids=["plain", "baumgarte"])
def test_constraint_residual_stays_at_rounding_over_a_long_run(baumgarte):
    scene = _pendulum(overrides=[f"solver.t_end={LONG_RUN}", "beam.elements=4",
                                 "outputs.ry_norm_at=[]", f"solver.baumgarte={baumgarte}"])
    r = simulate(scene, SolverOptions.of(scene, compiled=False), progress=False)
    assert r["time"][-1] == pytest.approx(LONG_RUN)
    assert r["constraint_residual"].max() < RESIDUAL


def test_baumgarte_run_survives_chunk_restarts():
    scene = _pendulum("cable", [f"solver.t_end={LONG_RUN}", "beam.elements=4",
                                f"solver.baumgarte={BAUMGARTE}"])
    r = simulate(scene, SolverOptions.of(scene, compiled=False), progress=False)
    assert r["constraint_residual"].max() < RESIDUAL


def test_damped_energy_decreases_monotonically():
    damped = _pendulum(overrides=[f"material.damping={DAMPING}"])
    r = simulate(damped, SolverOptions.of(damped, compiled=False),
                 progress=False)
    energy = r["energy_total"]
    assert np.diff(energy).max() < ENERGY_NOISE
    assert energy[0] - energy[-1] > MIN_LOSS


@pytest.mark.expected_warning("the drift warning is what is tested")
def test_a_conservative_run_that_loses_its_energy_says_so(caplog):
    """Steel at rtol = atol = 1e-2: T + U + V drifts by 28 % of the energy scale (measured) and
    the run warns, in the log and in its statistics (run.json); the default pendulum at the
    default tolerances drifts ~1e-6 of it and stays quiet."""
    import logging

    caplog.set_level(logging.WARNING, logger="ancf_core")
    loose = simulate(load_scene("examples/scenes/pendulum_steel.toml", overrides=[
        "solver.rtol=1e-2", "solver.atol=1e-2", "solver.t_end=0.3", "solver.compiled=false"]),
        progress=False)
    assert any("total energy drifted" in w for w in loose.stats["warnings"])
    assert "total energy drifted" in caplog.text
    quiet = simulate(load_scene(None, overrides=["solver.t_end=0.3", "solver.compiled=false"]),
                     progress=False)
    assert "warnings" not in quiet.stats
