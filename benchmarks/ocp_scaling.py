"""How does the rest-to-rest call scale with the mesh? The cable arm's 90 degree slew in 0.22 s
on 2, 4, 8 and 16 elements, implicit form (and the explicit form where it is affordable).

::

     tau  o===========o  2 ... 16 cable elements, 40 intervals of Radau IIA(5)
    pin

Each row is :func:`ancf_core.control.rest_to_rest.rest_to_rest` on ``examples/scenes/flexible_arm_cable.toml``
with ``beam.elements`` set: IPOPT's status and iterations, wall and CPU time of the whole call
(model, transcription, guess, IPOPT, both re-simulations), the NLP's size and the residual
vibration of the optimal and of the rigid-optimal torque re-simulated by the project's integrator.

    python -m benchmarks.ocp_scaling [--quick] [--element cable] [--elements 2 4 8 16]
        [--explicit 2 4] [--json FILE]

The shear-deformable elements run on ``examples/scenes/flexible_arm.toml`` (their cross-sections
quasi-static in the implicit form). Writes ``benchmarks/data/ocp_scaling.json`` (cable),
``ocp_scaling_shear.json`` or ``ocp_scaling_locking_free.json``. ``--quick``: 2 elements, 20
intervals of degree 3; writes only with ``--json``. The machine's load is in the file's provenance: on a shared machine
compare CPU times, not wall times.
"""

from __future__ import annotations

import argparse

import numpy as np

from ancf_core.control.rest_to_rest import rest_to_rest
from ancf_core.scene import load_scene

from benchmarks import provenance

SCENES = {"cable": provenance.ROOT / "examples" / "scenes" / "flexible_arm_cable.toml",
          "shear": provenance.ROOT / "examples" / "scenes" / "flexible_arm.toml"}
DATA = provenance.DATA / "ocp_scaling.json"
# each element its own file, so that a shear study leaves the cable's table as it was
DATA_BY_ELEMENT = {"cable": DATA, "shear": provenance.DATA / "ocp_scaling_shear.json",
                   "shear_locking_free": provenance.DATA / "ocp_scaling_locking_free.json"}


def solve(elements: int, form: str, intervals=None, degree=None, element="cable") -> dict:
    """One row."""
    scene = load_scene(SCENES["cable" if element == "cable" else "shear"],
                       overrides=[f"beam.elements={elements}", f"beam.element={element}"])
    r = rest_to_rest(scene, np.pi / 2, 0.22, intervals=intervals, degree=degree, form=form)
    return {"element": element, "elements": elements, "form": form, "status": r.status, "converged": r.converged,
            "iterations": r.iterations, "wall_time": r.wall_time, "cpu_time": r.cpu_time,
            "objective": r.objective, "residual": r.residual_vibration,
            "rigid_residual": r.rigid_residual_vibration,
            "ratio": r.rigid_residual_vibration / r.residual_vibration,
            "prediction_error": r.prediction_error, "starts": [list(x) for x in r.starts]}


def markdown(rows) -> str:
    """The docs' table."""
    out = ["| element | elements | form | IPOPT | iterations | CPU (s) | wall (s) | "
           "int tau^2 / rigid | residual (m) | ratio rigid / optimal | prediction error (m) | starts |",
           "|---|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---|"]
    for r in rows:
        out.append(f"| {r['element']} | {r['elements']} | {r['form']} | {r['status']} | {r['iterations']} | "
                   f"{r['cpu_time']:.0f} | {r['wall_time']:.0f} | {r['objective']:.4f} | "
                   f"{r['residual']:.2e} | {r['ratio']:.0f} | {r['prediction_error']:.1e} | "
                   f"{', '.join(s[0] for s in r.get('starts', [])) or '-'} |")
    return "\n".join(out)


def main(argv=None) -> list:
    """Solve each mesh, write and print the table."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="2 elements, 20 intervals of degree 3")
    p.add_argument("--elements", type=int, nargs="*", default=[2, 4, 8, 16])
    p.add_argument("--explicit", type=int, nargs="*", default=[2, 4],
                   help="meshes also solved in the explicit form")
    p.add_argument("--element", default="cable", help="cable, shear or shear_locking_free")
    p.add_argument("--json", default=None, help="default benchmarks/data/ocp_scaling.json")
    args = p.parse_args(argv)
    prov = provenance.envelope(provenance.command("benchmarks.ocp_scaling", argv))
    if args.element not in DATA_BY_ELEMENT:
        p.error(f"--element {args.element!r}: one of {', '.join(DATA_BY_ELEMENT)}")
    path = provenance.output(args.json, DATA_BY_ELEMENT[args.element], args.quick)
    grid = {"intervals": 20, "degree": 3} if args.quick else {}
    jobs = [(2, "implicit")] if args.quick else (
        [(n, "implicit") for n in args.elements] + [(n, "explicit") for n in args.explicit])
    rows = []
    for elements, form in jobs:
        rows.append(solve(elements, form, element=args.element, **grid))
        r = rows[-1]
        print(f"{elements} elements, {form}: {r['status']}, {r['iterations']} iterations, "
              f"CPU {r['cpu_time']:.0f} s, wall {r['wall_time']:.0f} s, ratio {r['ratio']:.0f}",
              flush=True)
        if path:  # after every mesh: a stopped study keeps what it measured
            provenance.write_json(path, {"rows": rows, "grid": grid or "defaults"}, prov)
    print(markdown(rows))
    return rows


if __name__ == "__main__":
    main()
