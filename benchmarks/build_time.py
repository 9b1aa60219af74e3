"""Model build time and symbolic graph size against the number of elements.

Element formulas are SX Functions mapped over the elements, so the MX graph of the assembled
forces must not grow with the mesh. Prints, per element type and mesh: the time to assemble the
beam (mass matrix, maps), to build the scene model, to build the index-1 DAE and its IDAS
integrator, and the node counts of the elastic-force and DAE graphs.

    python benchmarks/build_time.py [6 12 48 192]
"""

from __future__ import annotations

import sys
import time

import casadi as ca
import numpy as np

from ancf_core.integrate import build_integrator
from ancf_core.model import build_beam_of, build_model
from ancf_core.scene import load_scene
from casadi_models.dae import build_dae


def measure(element: str, n: int) -> dict:
    """Build times (s) and graph sizes for the pendulum with ``n`` elements of ``element``."""
    scene = load_scene(None, overrides=[f"beam.element='{element}'", f"beam.elements={n}",
                                        "outputs.ry_norm_nodes=[]"])
    t0 = time.perf_counter()
    beam = build_beam_of(scene)
    t1 = time.perf_counter()
    model = build_model(scene)
    t2 = time.perf_counter()
    dae = build_dae(model.system, "index1")
    F = build_integrator(dae, np.array([0.01, 0.02]), scene.solver, False)
    t3 = time.perf_counter()
    e = ca.MX.sym("e", beam.n)
    q_graph = ca.Function("Q", [e], [beam.elastic_force(e)]).n_nodes()
    dae_graph = ca.Function("dae", [dae.x, dae.z, dae.p], [dae.ode, dae.alg]).n_nodes()
    return {"element": element, "n": n, "coords": beam.n, "beam_s": t1 - t0,
            "model_s": t2 - t1, "dae_integrator_s": t3 - t2, "Q_nodes": q_graph,
            "dae_nodes": dae_graph, "integrator": F.name()}


def main(argv=None) -> list[dict]:
    """Print the table for the meshes given on the command line (default 6 12 48 192)."""
    sizes = [int(a) for a in (argv if argv is not None else sys.argv[1:])] or [6, 12, 48, 192]
    rows = []
    print("| element | elements | coordinates | beam (s) | scene model (s) | DAE + integrator (s) "
          "| Q graph nodes | DAE graph nodes |\n|---|---|---|---|---|---|---|---|")
    for element in ("shear", "cable"):
        for n in sizes:
            r = measure(element, n)
            rows.append(r)
            print(f"| {element} | {n} | {r['coords']} | {r['beam_s']:.3f} | {r['model_s']:.3f} | "
                  f"{r['dae_integrator_s']:.3f} | {r['Q_nodes']} | {r['dae_nodes']} |", flush=True)
    return rows


if __name__ == "__main__":
    main()
