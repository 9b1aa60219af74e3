"""Work-precision across elements: CPU against the tip error of the *beam*, not of the integrator.

The work-precision study (:mod:`benchmarks.work_precision`) measures integration error against a
converged run of the same 12-element model. Choosing an element is a different question: what
does a tip path within a given distance of the real beam cost? Here each element (the paper's
``shear``, ``shear_locking_free``, ``cable``) runs the default pendulum (h/L = 1/15, nu = 0.3,
law svk, 1 s) on several meshes and tolerances, compiled IDA index-1 (the default path), and its
tip is compared, at every output time, with two references at rtol 1e-8:

- ``error_m``: the 48-element ``shear_locking_free`` run, the Reissner-Timoshenko beam with
  rotary inertia (E I, k G A with Cowper's k, E A) that the element converges to;
- ``own_error_m``: the element's own 48-element run (its discretisation and integration error
  against the continuum model it converges to; the difference to ``error_m`` is the model's).

CPU is the solve call on a prebuilt model (as in the work-precision study), the least of
``--repeats`` interleaved rounds. Writes ``benchmarks/data/work_precision_elements.json``.

    python -m benchmarks.work_precision_elements [--quick] [--json FILE] [--repeats N]
    python -m benchmarks.work_precision_elements --markdown   # the doc's table from the JSON

``--quick``: 6 and 12 elements, rtol 1e-4, reference meshes of 24; writes only with ``--json``.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from ancf_core.scene import load_scene
from ancf_core.run.simulation import simulate
from ancf_core.engine.options import SolverOptions

from benchmarks import provenance
from benchmarks.work_precision import run, tip, with_tolerance

ELEMENTS = ("shear", "shear_locking_free", "cable")
MESHES = (6, 12, 24)
RTOLS = (1e-4, 1e-6)
REFERENCE_ELEMENTS = 48
REFERENCE_RTOL = 1e-8  # the references' integration error is below 1e-7 m at this rtol
# (work_precision: 1e-8 m at rtol 1e-8 on 12 elements)


def scene_of(base, element: str, elements: int):
    """The scene with ``elements`` elements of type ``element`` (no ry outputs: the cable has none)."""
    return replace(base, beam=replace(base.beam, element=element, elements=elements),
                   outputs=replace(base.outputs, ry_norm_at=()))


def reference_tip(base, element: str, elements: int) -> np.ndarray:
    """(N, 2) tip (m) of a compiled index-1 run at :data:`REFERENCE_RTOL`."""
    s = with_tolerance(scene_of(base, element, elements), REFERENCE_RTOL)
    return tip(simulate(s, SolverOptions.of(s, method="index1", compiled=True),
                        progress=False))


def distance(a: np.ndarray, b: np.ndarray) -> float:
    """max_t |a(t) - b(t)| (m)."""
    return float(np.hypot(*(a - b).T).max())


def markdown(info: dict) -> str:
    """The table of docs/verification.md, "The locking-free element": CPU and errors per run."""
    lines = ["| element | elements | rtol | CPU (s) | steps | tip vs Reissner beam (m) | "
             "tip vs own 48 (m) |", "|---|---:|---:|---:|---:|---:|---:|"]
    for r in info["rows"]:
        lines.append(f"| {r['element']} | {r['elements']} | {r['rtol']:.0e} | {r['cpu_s']:.3f} "
                     f"| {r['steps']} | {r['error_m']:.2e} | {r['own_error_m']:.2e} |")
    return "\n".join(lines)


def main(argv=None) -> list[dict]:
    """Run the study, print one line per run and write the JSON."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true",
                   help="6 and 12 elements, rtol 1e-4, references of 24; writes only with --json")
    p.add_argument("--json", default=None,
                   help="default benchmarks/data/work_precision_elements.json")
    p.add_argument("--repeats", type=int, default=None, help="rounds (default 3, quick 1)")
    p.add_argument("--markdown", action="store_true", help="only print the table of the JSON")
    args = p.parse_args(argv)
    stored = Path(args.json or provenance.DATA / "work_precision_elements.json")
    if args.markdown:
        print(markdown(json.loads(stored.read_text())))
        return []
    prov = provenance.envelope(provenance.command("benchmarks.work_precision_elements", argv))
    base = load_scene(None)
    meshes, rtols = ((6, 12), (1e-4,)) if args.quick else (MESHES, RTOLS)
    n_ref = 24 if args.quick else REFERENCE_ELEMENTS
    own = {el: reference_tip(base, el, n_ref) for el in ELEMENTS}
    beam = own["shear_locking_free"]
    settings = [(el, n, rtol) for el in ELEMENTS for n in meshes for rtol in rtols]
    for el, n, _ in settings:  # warm-up: compile (cached) and load each model once
        run(scene_of(base, el, n), el, "index1", True, 1e-3, beam)
    repeats = args.repeats or (1 if args.quick else 3)
    rounds = [[run(scene_of(base, el, n), el, "index1", True, rtol, beam)
               for el, n, rtol in settings] for _ in range(repeats)]
    rows = []
    for (el, n, rtol), runs in zip(settings, zip(*rounds)):
        best = min(runs, key=lambda r: r["cpu_s"])
        s = with_tolerance(scene_of(base, el, n), rtol)
        t = tip(simulate(s, SolverOptions.of(s, method="index1", compiled=True),
                         progress=False))
        rows.append({"element": el, "elements": n, "rtol": rtol, "cpu_s": best["cpu_s"],
                     "cpu_rounds_s": [r["cpu_s"] for r in runs], "steps": best["steps"],
                     "error_m": best["error_m"], "own_error_m": distance(t, own[el])})
        print(rows[-1], flush=True)
    models = {el: distance(own[el], beam) for el in ELEMENTS}
    print("references' distance from the Reissner beam (m):", models)
    path = provenance.output(args.json, stored, args.quick)
    if path:
        provenance.write_json(path, {"repeats": repeats, "reference_elements": n_ref,
                                     "reference_rtol": REFERENCE_RTOL,
                                     "models_vs_reissner_m": models, "rows": rows}, prov,
                              indent=2)
    return rows


if __name__ == "__main__":
    main()
