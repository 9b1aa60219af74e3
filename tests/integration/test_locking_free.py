"""The locking-free shear element (``beam.element = "shear_locking_free"``) against beam theory.

    clamp |==============================o tip   <- M = 2 pi E I / L: a full circle, tip at root
    (0, 0)     steel, L = 1 m, h x h     |
                                         v P: elastica, P L^2/(E I) = 1, 3, 10

The issue-20 targets (docs/theory.md section 16, docs/verification.md "The locking-free
element"): the full circle within 1e-3 L with 16 elements for h/L = 1/10, 1/100, 1/1000 (where
the paper's element is 0.16 L off at h/L = 1/100); the elastica within 0.1 % at 16 elements;
Timoshenko's deep cantilever within 1 %; the fourth-order rate of the cable. References in
statics_references.py. Each tolerance is the target; the measured value is beside it.
"""

import json
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

from ancf_core.cli import main as cli_main
from ancf_core.run.statics import solve_static

from .statics_references import (E_STEEL, LENGTH, cantilever, circle_tip, elastica,
                                 node_positions, section_rotations, timoshenko_tip)

pytestmark = pytest.mark.integration

ELEMENT = "shear_locking_free"
FULL = 2 * np.pi
CIRCLE_TOL = 1e-3  # |tip - root| / L, the target; measured 6.9e-5, 9.8e-5, 3.3e-4 at
# h/L = 1/10, 1/100, 1/1000 (16 elements): the O(h^4) error of the cubic centreline and, at
# 1/1000, its membrane locking, the cable's (docs/theory.md section 16)
CIRCLE_ROTATION = 6e-3  # rad: the tip-section rotation error that moves the tip by CIRCLE_TOL L
# on the circle of radius L/(2 pi); measured -4.3e-4, -6.2e-4, -2.1e-3 (h/L = 1/10, 1/100, 1/1000):
# the cubic centreline cannot follow the arc exactly, and its mismatch loads the nodal shear
PAPER_ELEMENT_OFF = 0.1  # |tip| / L of the paper's element, same case, h/L = 1/100: measured
# 0.158 (issue 20: 0.16); asserted as a lower bound, so the contrast cannot quietly vanish
ELASTICA_TOL = 1e-3  # |tip - elastica| / |tip deflection|, the target 0.1 %; measured 5.5e-5,
# 4.7e-5, 6.4e-5 (alpha = 1, 3, 10; 16 elements), which is the extensible, shear-deformable
# beam's own distance from the inextensible elastica (about (h/L)^2, not discretisation)
DEEP_H = 0.2  # h/L of the deep cantilever
DEEP_LOAD = 1e-4  # P L^2/(E I): small, so that the linear Timoshenko formula applies
TIMOSHENKO_TOL = 1e-2  # relative, the target; measured -1.15e-9 on 4 and 16 elements: the element
# contains the linear cantilever's solution (cubic centreline, nodal shear strain interpolated)
ORDER_MIN = 3.5  # observed order of the circle error 16 -> 32 elements: measured 4.00 (the cable
# 4.00, the paper's element 3.5 still pre-asymptotic at 32); cubic Hermite gives 4
SCENES = Path(__file__).resolve().parents[2] / "examples" / "scenes"
RUN_TIP_DROP = (0.005, 0.02)  # m: the released pendulum's tip falls g t^2/2 = 0.012 m in 0.05 s
# (a rigid bar pinned at one end: 3/2 of that at the tip, less the beam's bending); measured 0.0122
POISSON_TOL = 1e-9  # relative change of the quarter-circle tip rotation from nu = 0 to 0.3: nu
# enters only the shear modulus, which pure bending does not load (measured 1e-13)


def _tip(result):
    return np.array([result["tip_x"][-1], result["tip_y"][-1]]) / LENGTH


@lru_cache(maxsize=None)
def _solve(n, h_over_L=0.01, load="moment", value=FULL, element=ELEMENT, nu=0.0):
    return solve_static(cantilever(element, n, load=load, value=value, h_over_L=h_over_L, nu=nu))


@pytest.mark.parametrize("h_over_L", [
    pytest.param(0.1, marks=pytest.mark.expected_warning(
        "h/L = 1/10 rolled into a circle strains the outer fibre by pi h/L = 31 %: the strain "
        "warning is right")),
    0.01, 0.001])
def test_full_circle_closes_at_every_slenderness(h_over_L):
    """16 elements, M = 2 pi E I / L: the tip is back at the root, its section turned by 2 pi,
    every node on the circle of radius L/(2 pi)."""
    r = _solve(16, h_over_L)
    nodes = node_positions(r) / LENGTH
    R = 1 / FULL
    assert np.linalg.norm(nodes[-1]) < CIRCLE_TOL
    assert np.abs(np.linalg.norm(nodes - [0.0, R], axis=1) - R).max() < CIRCLE_TOL
    assert section_rotations(r)[-1] == pytest.approx(FULL, abs=CIRCLE_ROTATION)


@pytest.mark.expected_warning("the paper's element at l/h = 6.2: the locking warning is right")
def test_the_paper_element_locks_on_the_same_circle():
    assert np.linalg.norm(_tip(_solve(16, element="shear"))) > PAPER_ELEMENT_OFF


def test_fourth_order_convergence_on_the_circle():
    order = np.log2(np.linalg.norm(_tip(_solve(16))) / np.linalg.norm(_tip(_solve(32))))
    assert order > ORDER_MIN


@pytest.mark.parametrize("alpha", [1.0, 3.0, 10.0])
def test_follows_the_elastica(alpha):
    x, y, _ = elastica(alpha)
    tip = _tip(_solve(16, load="force", value=alpha))
    assert np.linalg.norm(tip - [x, y]) < ELASTICA_TOL * np.hypot(1 - x, y)


def test_deep_cantilever_is_timoshenko_with_the_rectangle_coefficient():
    """h/L = 1/5, 4 elements: P L^3/(3 E I) + P L/(k G A), k = 5/6 at nu = 0 (shear is 2.4 % of
    the deflection, so a beam without shear, or k = 1, misses by more than the tolerance)."""
    h = DEEP_H * LENGTH
    I, A = h**4 / 12, h * h
    P = DEEP_LOAD * E_STEEL * I / LENGTH**2
    w = -_solve(4, DEEP_H, load="force", value=DEEP_LOAD)["tip_y"][-1]
    expected = timoshenko_tip(P, LENGTH, E_STEEL, I, E_STEEL / 2, A, 5 / 6)
    assert w == pytest.approx(expected, rel=TIMOSHENKO_TOL)
    assert abs(w / timoshenko_tip(P, LENGTH, E_STEEL, I, E_STEEL / 2, A, 1.0) - 1) > TIMOSHENKO_TOL / 10


def test_no_poisson_locking():
    """The bending stiffness is E I for any nu: the quarter circle turns the tip alike."""
    at_0 = section_rotations(_solve(8, value=np.pi / 2))[-1]
    at_03 = section_rotations(_solve(8, value=np.pi / 2, nu=0.3))[-1]
    assert at_03 == pytest.approx(at_0, rel=POISSON_TOL)
    assert np.linalg.norm(_tip(_solve(8, value=np.pi / 2)) - circle_tip(np.pi / 2)) < CIRCLE_TOL


def test_cli_run_and_static_take_the_element(tmp_path, capsys):
    """``ancf run`` (the default pendulum, 2 elements, 0.05 s) and ``ancf static`` (the shipped
    tip-moment scene, the issue's command) with ``--set beam.element=shear_locking_free``."""
    element = ["--set", f"beam.element={ELEMENT}"]
    assert cli_main(["run", "--out", str(tmp_path / "run"), "--no-plots", *element,
                     "--set", "beam.elements=2", "--set", "solver.t_end=0.05"]) == 0
    assert json.loads((tmp_path / "run" / "run.json").read_text())["status"] == "ok"
    rows = np.loadtxt(tmp_path / "run" / "results.csv", delimiter=",", skiprows=1)
    assert RUN_TIP_DROP[0] < -rows[-1, 2] < RUN_TIP_DROP[1]
    assert cli_main(["static", str(SCENES / "cantilever_tip_moment.toml"), *element,
                     "--set", "beam.elements=16", "--set", "loads[0].value=1099.5574287564277",
                     "--out", str(tmp_path / "static")]) == 0
    lines = (tmp_path / "static" / "static.csv").read_text().splitlines()
    last = dict(zip(lines[0].split(","), map(float, lines[-1].split(","))))
    assert np.hypot(last["tip_x"], last["tip_y"]) < CIRCLE_TOL * LENGTH  # 2 pi E I / L: circle
    assert "tip at (" in capsys.readouterr().out
