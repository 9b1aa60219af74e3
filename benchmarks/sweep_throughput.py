"""How fast does a sweep run on Dask, and what does a point cost beyond a plain simulate()?

100 points of the default pendulum (1 s each, E varied over 100 values: one compiled library)
through :func:`ancf_core.studies.sweep.run_sweep` on a LocalCluster of 1 and of 2 worker processes,
into fresh folders; and the same 100 scenes by plain ``simulate()`` in one process, for the
overhead per point (loading the scene, building the model, writing the point's files, Dask).

    python -m benchmarks.sweep_throughput [--points 100] [--quick] [--json FILE]

About 3 minutes on two cores. Writes ``benchmarks/data/sweep_throughput.json`` (``--quick``: 20
points, writes only with ``--json``); docs/sweeps.md, "Throughput", quotes it.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from ancf_core.scene import load_scene
from ancf_core.run.simulation import simulate
from ancf_core.studies.sweep import prepare_libraries, run_sweep

from benchmarks import provenance

DATA = Path(__file__).resolve().parent / "data" / "sweep_throughput.json"


def main(argv=None) -> dict:
    """Time the sweep on 1 and 2 workers and the plain loop; print and write the result."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--points", type=int, default=100)
    p.add_argument("--quick", action="store_true", help="20 points")
    p.add_argument("--json", default=None, help="default benchmarks/data/sweep_throughput.json")
    args = p.parse_args(argv)
    prov = provenance.envelope(provenance.command("benchmarks.sweep_throughput", argv))
    n = 20 if args.quick else args.points
    points = [{"material.E": repr(float(E))} for E in np.linspace(6e5, 8e5, n)]
    prepare_libraries(None, [], points[:1])  # compiled once, outside every timing
    result = {"points": n}
    for workers in (1, 2):
        with tempfile.TemporaryDirectory() as out:
            start = time.perf_counter()
            rows = run_sweep(None, points, out, workers=workers, progress=False)
            result[f"wall_{workers}_workers"] = time.perf_counter() - start
            assert all(r["status"] == "ok" for r in rows), rows
    start = time.perf_counter()
    for values in points:
        simulate(load_scene(None, overrides=[f"material.E={values['material.E']}"]),
                 progress=False)
    result["wall_plain_loop"] = time.perf_counter() - start
    result["speedup_2_over_1"] = result["wall_1_workers"] / result["wall_2_workers"]
    result["overhead_per_point_1_worker"] = (result["wall_1_workers"]
                                             - result["wall_plain_loop"]) / n
    print(f"{n} points: 1 worker {result['wall_1_workers']:.1f} s, 2 workers "
          f"{result['wall_2_workers']:.1f} s ({result['speedup_2_over_1']:.2f}x), plain loop "
          f"{result['wall_plain_loop']:.1f} s; overhead per point on 1 worker "
          f"{result['overhead_per_point_1_worker'] * 1e3:.0f} ms")
    path = provenance.output(args.json, DATA, args.quick)
    if path:
        provenance.write_json(path, result, prov)
    return result


if __name__ == "__main__":
    main()
