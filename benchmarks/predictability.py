"""How far can a trajectory of the default pendulum be trusted? Runs at several tolerances over
20 s, their divergence against the tightest run, a Lyapunov estimate, and what stays meaningful.

::

    pin  o=====================================o  tip     the embedded default scene, 20 s

The falling flexible pendulum is irregular: two runs that differ by the integration error at
the start separate exponentially. For each rtol (atol = rtol / 100) the tip distance to the
rtol 1e-11 run is recorded at every output; the predictability horizon at that rtol is the first
time the distance exceeds 1 mm. The growth rate lambda (1/s) is the slope of log(distance)
between 1e-9 m and 1e-3 m, fitted over all runs. The total energy (a first integral) and the
time-averaged tip height are compared over the whole 20 s.

    python -m benchmarks.predictability [--t-end 20] [--quick] [--json FILE]

About 2.5 minutes. Writes ``benchmarks/data/predictability.json`` and prints the table of
docs/verification.md, "How far a trajectory is valid". ``--quick``: 2 s, rtol 1e-5 and 1e-7
against 1e-9; writes only with ``--json``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from ancf_core.scene import load_scene
from ancf_core.run.simulation import simulate

from benchmarks import provenance

DATA = Path(__file__).resolve().parent / "data" / "predictability.json"
RTOLS = [1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10]
REFERENCE_RTOL = 1e-11
HORIZON_DISTANCE = 1e-3  # m: a tip 1 mm off the reference is no longer "the" trajectory
FIT_WINDOW = (1e-9, 1e-3)  # m: the exponential phase, above round-off and below saturation


def run(rtol: float, t_end: float) -> dict:
    scene = load_scene(None, overrides=[f"solver.t_end={t_end}", f"solver.rtol={rtol}",
                                        f"solver.atol={rtol / 100}"])
    cpu = time.process_time()
    r = simulate(scene, progress=False)
    return {"rtol": rtol, "cpu": time.process_time() - cpu, "t": r["time"],
            "tip": np.column_stack([r["tip_x"], r["tip_y"]]), "E": r["energy_total"],
            "tip_y": r["tip_y"]}


def main(argv=None) -> dict:
    """Run the study; print the table of docs/verification.md and write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--t-end", type=float, default=None, help="s (default 20, quick 2)")
    parser.add_argument("--quick", action="store_true", help="2 s, two tolerances, a looser reference")
    parser.add_argument("--json", default=None, help="default benchmarks/data/predictability.json")
    args = parser.parse_args(argv)
    prov = provenance.envelope(provenance.command("benchmarks.predictability", argv))
    args.t_end = args.t_end or (2.0 if args.quick else 20.0)
    rtols, reference_rtol = ([1e-5, 1e-7], 1e-9) if args.quick else (RTOLS, REFERENCE_RTOL)
    times = (*(t for t in (1, 2, 5, 10) if t < args.t_end), args.t_end)  # s, distances reported
    ref = run(reference_rtol, args.t_end)
    rows, slopes = [], []
    for rtol in rtols:
        r = run(rtol, args.t_end)
        d = np.linalg.norm(r["tip"] - ref["tip"], axis=1)
        past = np.flatnonzero(d > HORIZON_DISTANCE)
        horizon = float(r["t"][past[0]]) if past.size else None
        window = (d > FIT_WINDOW[0]) & (d < FIT_WINDOW[1])
        if window.sum() >= 5:
            slopes.append(np.polyfit(r["t"][window], np.log(d[window]), 1)[0])
        E0 = r["E"][0]
        rows.append({"rtol": rtol, "cpu_s": r["cpu"], "horizon_s": horizon,
                     "distance_at": {f"{t:g}": float(d[np.argmin(abs(r['t'] - t))])
                                     for t in times},
                     "energy_drift_J": float(np.abs(r["E"] - E0).max()),
                     "mean_tip_y_m": float(r["tip_y"].mean()),
                     "mean_tip_y_ref_m": float(ref["tip_y"].mean())})
    result = {"t_end": args.t_end, "reference_rtol": reference_rtol,
              "lyapunov_per_s": float(np.median(slopes)) if slopes else None,
              "lyapunov_fits": [float(s) for s in slopes], "rows": rows}
    path = provenance.output(args.json, DATA, args.quick)
    if path:
        provenance.write_json(path, result, prov)
    print(f"lambda = {result['lyapunov_per_s'] or float('nan'):.2f} 1/s (fits {np.round(slopes, 2)})\n")
    print(f"| rtol | horizon (s, tip 1 mm off) | tip distance at {' / '.join(f'{t:g}' for t in times)} s (m) "
          "| max abs(E - E0) (J) | mean tip_y (m), reference | CPU (s) |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        dist = " / ".join(f"{v:.1e}" for v in r["distance_at"].values())
        h = f"{r['horizon_s']:.2f}" if r["horizon_s"] is not None else f"> {args.t_end:g}"
        print(f"| {r['rtol']:.0e} | {h} | {dist} | {r['energy_drift_J']:.1e} "
              f"| {r['mean_tip_y_m']:.4f}, {r['mean_tip_y_ref_m']:.4f} | {r['cpu_s']:.2f} |")
    return result


if __name__ == "__main__":
    main()
