"""The cost floor: one evaluation of the elastic force and of its assembled Jacobian.

    python -m benchmarks.model_cost [elements]

Prints the mean of 200 calls (ms) for the default pendulum with ``elements`` (default 12) shear
elements; writes nothing. Takes seconds: it has no ``--quick``.
"""

from __future__ import annotations

import argparse
import time

import casadi as ca
import numpy as np

from ancf_core.model.build import build_beam_of
from ancf_core.scene import load_scene


def main(argv=None) -> dict:
    """Print the mean time (ms) of Q_elastic(e) and dQ/de for the pendulum mesh."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("elements", type=int, nargs="?", default=12)
    n = p.parse_args(argv).elements
    beam = build_beam_of(load_scene(None, overrides=[f"beam.elements={n}", "outputs.ry_norm_at=[]"]))
    e = ca.MX.sym("e", beam.n)
    Q = ca.Function("Q", [e], [beam.elastic_force(e)])
    K = ca.Function("K", [e], [ca.jacobian(beam.elastic_force(e), e)])
    x = beam.e0 + 1e-3 * np.random.default_rng(0).random(beam.n)
    out = {}
    for f in (Q, K):
        f(x)
        t0 = time.process_time()
        for _ in range(200):
            f(x)
        out[f.name()] = 1e3 * (time.process_time() - t0) / 200
    print(f"{n} elements: Q_elastic {out['Q']:.3f} ms, assembled Jacobian {out['K']:.3f} ms "
          f"({K.sparsity_out(0).nnz()} non-zeros)")
    return out


if __name__ == "__main__":
    main()
