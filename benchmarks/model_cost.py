"""The cost floor: one evaluation of the elastic force and of its assembled Jacobian.

    python benchmarks/model_cost.py [elements]
"""

from __future__ import annotations

import sys
import time

import casadi as ca
import numpy as np

from ancf_core.model import build_beam_of
from ancf_core.scene import load_scene


def main(argv=None) -> dict:
    """Print the mean time (ms) of Q_elastic(e) and dQ/de for the pendulum mesh."""
    n = int((argv if argv is not None else sys.argv[1:] or ["12"])[0])
    beam = build_beam_of(load_scene(None, overrides=[f"beam.elements={n}", "outputs.ry_norm_nodes=[]"]))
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
