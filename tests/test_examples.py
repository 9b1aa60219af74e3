"""Examples are tests: run each example's ``main(show_plot=False)`` and check one physical number.

``examples/free_falling_pendulum.py`` (Omar & Shabana 2001, section 6, Figs. 4-8)::

    pin  o=====================================o  tip     released from rest, horizontal
       root (0, 0)          L = 1.2 m                     g = 9.81 and 50 m/s^2

The example runs ten scenes (about 20 s on two cores); it is run once per module.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

# Measured 2026-12-14 (docs/reproduction.md): |r_tip(6 el) - r_tip(12 el)| = 8.9e-3 m at t = 1 s,
# and 12 vs 24 elements 3.1e-3 m, the O(h^2) convergence of the shear element. Twice the measured
# 6-vs-12 difference; a broken mesh or element is far outside (6 vs 12 at g = 50: 0.10 m).
MESH_AGREEMENT = 0.02  # m
# Measured max |E(t) - E(0)| = 2.8e-7 J (6 el) while T, U, V swing by up to 70 J: a drift of
# 1e-5 J would be an integration or energy-bookkeeping error, not IDAS's rtol = 1e-6.
ENERGY_DRIFT = 1e-5  # J
FIGURE_SIZE = 150_000  # bytes, the limit for figures committed to docs/figures


def load_example(name: str):
    """Import ``examples/<name>.py`` as a module (examples are not a package)."""
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def pendulum(tmp_path_factory):
    out = tmp_path_factory.mktemp("pendulum")
    return load_example("free_falling_pendulum").main(show_plot=False, out_dir=out), out


def test_pendulum_6_and_12_elements_agree_at_t_1(pendulum):
    numbers, _ = pendulum
    d = numbers["tip_difference_t1"]
    assert d["6_vs_12"] < MESH_AGREEMENT
    assert d["12_vs_24"] < d["6_vs_24"]  # refining the mesh converges


def test_pendulum_conserves_energy(pendulum):
    numbers, _ = pendulum
    assert numbers["energy_drift"]["shear_6el"] < ENERGY_DRIFT
    assert numbers["energy_drift"]["shear_12el"] < ENERGY_DRIFT


def test_pendulum_writes_small_figures(pendulum):
    numbers, out = pendulum
    assert len(numbers["figures"]) == 5
    for path in numbers["figures"]:
        assert Path(path).parent == out
        assert 0 < Path(path).stat().st_size < FIGURE_SIZE


def test_bounded_slew_holds_its_torque_limit_and_leaves_less_vibration():
    """examples/ocp_bounded_slew.py on a smaller grid (20 intervals of Radau IIA(3)): converged,
    the torque within its 20.9 N m limit (IPOPT's bound tolerance 1e-8 relative), at least 10x
    less residual vibration than the rigid arm's bounded optimum (measured 130x at 40 intervals
    of degree 5)."""
    r = load_example("ocp_bounded_slew").main(intervals=20, degree=3)
    assert r.converged
    assert np.abs(r.torque).max() <= 20.9 * (1 + 1e-6)
    assert r.rigid_residual_vibration > 10.0 * r.residual_vibration


# examples/identify_pendulum.py on a small case (4 shear elements, 0.3 s; the full case, 12
# elements over 1 s, recovers E to 0.02 % and the damping to 0.3 %, docs/sweeps.md): what holds
# on any case is that the fit converges from the scene's values and its 95 % intervals hold the
# true values (with this seed; the noise is 1 mm, so the rms residual is 1 mm within 20 %)
IDENTIFY_SMALL = ("beam.elements=4", "solver.t_end=0.3")


def test_identification_recovers_e_and_damping_within_its_intervals():
    r = load_example("identify_pendulum").main(overrides=IDENTIFY_SMALL)
    assert r["converged"]
    true = load_example("identify_pendulum").TRUE
    for key, value in true.items():
        lo, hi = r["intervals"][key]
        assert lo < value < hi, (key, value, lo, hi)
    for rms in r["result"].rms.values():
        assert rms == pytest.approx(1e-3, rel=0.2)
