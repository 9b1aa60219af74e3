"""Print the convergence tables of docs/verification.md (statics): every element and law, 1-64 elements.

    cd tests && PYTHONPATH=.. python -m integration.statics_tables > /tmp/tables.md

Takes a few minutes on two cores. Each entry is a relative error against the reference named in
the table's caption; "fail" means solve_static raised StaticError (the load path was not
followed to load factor 1).
"""

from __future__ import annotations

import sys
import time

import numpy as np

from ancf_core.run.statics import StaticError, solve_static
from casadi_models import lame_parameters

from .statics_references import (E_STEEL, LENGTH, cantilever, circle_tip, elastica,
                                 extensible_circle_tip, section_rotations, timoshenko_tip)

MESHES = (1, 2, 4, 8, 16, 32, 64)
MODELS = (  # (element, law, nu)
    ("cable", "svk", 0.0),
    ("shear", "svk", 0.0),
    ("shear", "paper", 0.0),
    ("shear", "svk", 0.3),
    ("shear", "paper", 0.3),
    ("shear", "svk_split", 0.3),
)
LINEAR_LOAD = 1e-4  # P L^2/(E I): tip deflection 3e-5 L, geometric nonlinearity ~1e-9 relative
LINEAR_SLENDERNESS = 0.1  # h/L: the shear term is 0.5 % (k = 1, nu = 0) of the deflection


def shear_coefficient(element: str, law: str) -> float:
    """Timoshenko k the element converges to: 1 (svk, svk_split), 1/2 (paper); cable: no shear."""
    if element == "cable":
        return np.inf
    return 0.5 if law == "paper" else 1.0


def linear_error(element, n, law, nu):
    """Signed relative error of the small-deflection tip deflection against Timoshenko."""
    h = LENGTH * LINEAR_SLENDERNESS
    A, I = h * h, h**4 / 12
    P = LINEAR_LOAD * E_STEEL * I / LENGTH**2
    r = solve_static(cantilever(element, n, law=law, nu=nu, h_over_L=LINEAR_SLENDERNESS,
                                value=LINEAR_LOAD))
    _, G = lame_parameters(E_STEEL, nu)
    w = timoshenko_tip(P, LENGTH, E_STEEL, I, G, A, shear_coefficient(element, law))
    return -r["tip_y"][-1] / w - 1.0


def moment_error(element, n, law, nu, phi):
    """|tip - circle| / L under the tip moment phi E I / L (h/L = 1/100)."""
    r = solve_static(cantilever(element, n, law=law, nu=nu, load="moment", value=phi))
    return np.hypot(*(np.array([r["tip_x"][-1], r["tip_y"][-1]]) / LENGTH - circle_tip(phi)))


def force_error(element, n, law, nu, alpha, ref):
    """|tip - elastica| / L under the tip force alpha E I / L^2 (h/L = 1/100)."""
    r = solve_static(cantilever(element, n, law=law, nu=nu, value=alpha))
    return np.hypot(r["tip_x"][-1] / LENGTH - ref[0], r["tip_y"][-1] / LENGTH - ref[1])


def table(title, error, signed=False):
    """One markdown table: a row per model, a column per mesh, and the last observed order."""
    print(f"\n{title}\n")
    print("| element, law, nu | " + " | ".join(str(n) for n in MESHES) + " | order 16->32 |")
    print("|---" * (len(MESHES) + 2) + "|")
    for element, law, nu in MODELS:
        errors, cells = {}, []
        for n in MESHES:
            t = time.perf_counter()
            try:
                errors[n] = error(element, n, law, nu)
                cells.append(f"{errors[n]:+.2e}" if signed else f"{abs(errors[n]):.2e}")
            except StaticError:
                cells.append("fail")
            print(f"  {element} {law} {nu} {n}: {time.perf_counter() - t:.2f} s", file=sys.stderr)
        order = (f"{np.log2(abs(errors[16] / errors[32])):.2f}"
                 if 16 in errors and 32 in errors and errors[32] != 0 else "-")
        print(f"| {element}, {law}, {nu:g} | " + " | ".join(cells) + f" | {order} |", flush=True)


def cable_extensible_table():
    """The cable against its own extensible continuum model (statics_references)."""
    print("\nCable under a tip moment, |tip - extensible closed form| / L (h/L = 1/100)\n")
    print("| phi | " + " | ".join(str(n) for n in MESHES[2:]) + " |")
    print("|---" * (len(MESHES) - 1) + "|")
    for phi in (np.pi / 2, np.pi, 2 * np.pi):
        cells = []
        for n in MESHES[2:]:
            r = solve_static(cantilever("cable", n, load="moment", value=phi))
            tip, _ = extensible_circle_tip(phi, 0.01)
            cells.append(f"{np.hypot(*(np.array([r['tip_x'][-1], r['tip_y'][-1]]) - tip)):.2e}")
        print(f"| {phi:.4f} | " + " | ".join(cells) + " |", flush=True)


def slenderness_table():
    """Curvature-thickness locking: the shear element's large-rotation error grows with L/h."""
    print("\nShear element (svk, nu = 0), quarter circle, |tip - circle| / L against slenderness\n")
    meshes = (8, 16, 32, 64)
    print("| h/L | " + " | ".join(str(n) for n in meshes) + " |")
    print("|---" * (len(meshes) + 1) + "|")
    for h_over_L in (1 / 20, 1 / 100, 1 / 500):
        cells = []
        for n in meshes:
            try:
                r = solve_static(cantilever("shear", n, h_over_L=h_over_L, load="moment",
                                            value=np.pi / 2))
                tip = np.array([r["tip_x"][-1], r["tip_y"][-1]]) / LENGTH
                cells.append(f"{np.hypot(*(tip - circle_tip(np.pi / 2))):.2e}")
            except StaticError:
                cells.append("fail")
        print(f"| 1/{1 / h_over_L:.0f} | " + " | ".join(cells) + " |", flush=True)


def locking_table():
    """Bending stiffness over E I from the linear tip rotation (phi = 1e-4, 4 elements)."""
    print("\nBending stiffness / (E I) from a small tip moment (4 shear elements, h/L = 1/100)\n")
    laws = ("svk", "paper", "svk_split")
    print("| nu | (1 - nu)/((1 + nu)(1 - 2 nu)) | " + " | ".join(laws) + " |")
    print("|---" * (len(laws) + 2) + "|")
    phi = 1e-4
    for nu in (0.0, 0.1, 0.2, 0.3, 0.4, 0.45):
        cells = []
        for law in laws:
            r = solve_static(cantilever("shear", 4, law=law, nu=nu, load="moment", value=phi))
            cells.append(f"{phi / section_rotations(r)[-1]:.6f}")
        print(f"| {nu:g} | {(1 - nu) / ((1 + nu) * (1 - 2 * nu)):.6f} | " + " | ".join(cells)
              + " |", flush=True)


def main():
    t0 = time.perf_counter()
    table(f"Small deflection, tip force P L^2/(E I) = {LINEAR_LOAD:g}, h/L = {LINEAR_SLENDERNESS:g}: "
          "w / w_Timoshenko - 1 (k from the law, G = mu(nu))", linear_error, signed=True)
    for phi, name in ((np.pi / 2, "quarter"), (np.pi, "half"), (2 * np.pi, "full")):
        table(f"Tip moment phi = M L/(E I) = {phi:.4f} ({name} circle), h/L = 1/100: "
              "|tip - circle| / L", lambda *a, phi=phi: moment_error(*a, phi))
    for alpha in (1.0, 3.0, 10.0):
        ref = elastica(alpha)
        table(f"Tip force P L^2/(E I) = {alpha:g} (elastica), h/L = 1/100: |tip - elastica| / L",
              lambda *a, alpha=alpha, ref=ref: force_error(*a, alpha, ref))
    cable_extensible_table()
    slenderness_table()
    locking_table()
    print(f"\n(total {time.perf_counter() - t0:.0f} s)", file=sys.stderr)


if __name__ == "__main__":
    main()
