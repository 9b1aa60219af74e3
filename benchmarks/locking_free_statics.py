"""Large-deflection statics of the three elements against beam theory: issue 20's targets.

    clamp |==============================o tip   <- M = phi E I / L (phi = 2 pi: full circle)
    (0, 0)     steel, L = 1 m, h x h, nu = 0 |
                                         v P: elastica, P L^2/(E I) = 1, 3, 10

Tables (docs/verification.md, "The locking-free element"), from ``ancf_core.run.statics`` with the
references of ``tests/integration/statics_references.py``:

- ``circle``: |tip| / L and the tip rotation error (rad) of the full circle, 16 elements, for
  h/L = 1/10, 1/100, 1/500, 1/1000 and every element (the cable against its own extensible
  closed form, whose tip lies 2 eps L off the root);
- ``convergence``: the full-circle error at h/L = 1/100 on 2 to 32 elements and the observed
  order log2(e_n / e_2n);
- ``elastica``: |tip - elastica| / L and relative to the tip deflection, 8, 16 and 32 elements;
- ``timoshenko``: the linear tip deflection of the deep cantilever (h/L = 1/5) against
  P L^3/(3 E I) + P L/(k G A), k = 5/6, relative.

    python -m benchmarks.locking_free_statics [--quick] [--json FILE]

``--quick``: the locking-free element only, fewer meshes; writes only with ``--json``.
"""

from __future__ import annotations

import argparse
import logging

import numpy as np

from ancf_core.run.statics import solve_static

from benchmarks import provenance
from tests.integration.statics_references import (E_STEEL, cantilever, circle_tip, elastica,
                                                  extensible_circle_tip, section_rotations,
                                                  timoshenko_tip)

ELEMENTS = ("shear_locking_free", "shear", "cable")
FULL = 2 * np.pi


def _tip(r) -> np.ndarray:
    return np.array([r["tip_x"][-1], r["tip_y"][-1]])


def circle_error(element: str, n: int, h_over_L: float) -> tuple[float, float]:
    """(|tip - reference| / L, tip rotation - reference (rad)) of the full circle."""
    r = solve_static(cantilever(element, n, load="moment", value=FULL, h_over_L=h_over_L))
    if element == "cable":
        tip, theta = extensible_circle_tip(FULL, h_over_L)
    else:
        tip, theta = circle_tip(FULL), FULL
    return float(np.linalg.norm(_tip(r) - tip)), float(section_rotations(r)[-1] - theta)


def main(argv=None) -> dict:
    """Run the tables, print them and write the JSON (default
    ``benchmarks/data/locking_free_statics.json``)."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="locking-free element only, fewer meshes")
    p.add_argument("--json", default=None)
    args = p.parse_args(argv)
    logging.disable(logging.WARNING)  # the strain and locking warnings: the tables show them
    prov = provenance.envelope(provenance.command("benchmarks.locking_free_statics", argv))
    elements = ELEMENTS[:1] if args.quick else ELEMENTS
    out = {"circle": [], "convergence": [], "elastica": [], "timoshenko": []}
    for element in elements:
        for hl in (0.1, 0.01, 0.002, 0.001):
            pos, rot = circle_error(element, 16, hl)
            out["circle"].append({"element": element, "h_over_L": hl, "tip_error_L": pos,
                                  "rotation_error_rad": rot})
            print("circle", out["circle"][-1], flush=True)
        previous = None
        for n in ((4, 8, 16) if args.quick else (2, 4, 8, 16, 32)):
            pos, _ = circle_error(element, n, 0.01)
            order = float(np.log2(previous / pos)) if previous else None
            out["convergence"].append({"element": element, "elements": n, "tip_error_L": pos,
                                       "order": order})
            print("convergence", out["convergence"][-1], flush=True)
            previous = pos
        for alpha in (1.0, 3.0, 10.0):
            x, y, _ = elastica(alpha)
            for n in ((16,) if args.quick else (8, 16, 32)):
                tip = _tip(solve_static(cantilever(element, n, load="force", value=alpha)))
                err = float(np.linalg.norm(tip - [x, y]))
                out["elastica"].append({"element": element, "alpha": alpha, "elements": n,
                                        "tip_error_L": err,
                                        "relative_to_deflection": err / np.hypot(1 - x, y)})
                print("elastica", out["elastica"][-1], flush=True)
        h, P_rel = 0.2, 1e-4
        I, A = h**4 / 12, h * h
        w_ref = timoshenko_tip(P_rel * E_STEEL * I, 1.0, E_STEEL, I, E_STEEL / 2, A, 5 / 6)
        for n in (4, 16):
            r = solve_static(cantilever(element, n, load="force", value=P_rel, h_over_L=h))
            out["timoshenko"].append({"element": element, "elements": n,
                                      "relative_error": float(-r["tip_y"][-1] / w_ref - 1)})
            print("timoshenko", out["timoshenko"][-1], flush=True)
    path = provenance.output(args.json, provenance.DATA / "locking_free_statics.json", args.quick)
    if path:
        provenance.write_json(path, out, prov, indent=2)
    return out


if __name__ == "__main__":
    main()
