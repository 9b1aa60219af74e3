"""Work-precision analysis shared by the benchmarks: Pareto fronts, CPU at a given error.

Rows are dicts with ``cpu_s`` (s), ``error_m`` (m) and a ``setting`` label.
"""

from __future__ import annotations

import numpy as np


def pareto(rows: list[dict]) -> list[dict]:
    """Rows not beaten in both CPU and error by another row, by increasing error (a failed run,
    error_m None, is on no front)."""
    front, best = [], np.inf
    finite = [r for r in rows if r.get("error_m") is not None]
    for r in sorted(finite, key=lambda r: (r["error_m"], r["cpu_s"])):
        if r["cpu_s"] < best:
            front.append(r)
            best = r["cpu_s"]
    return front


def cpu_at_error(rows: list[dict], target: float, key: str = "cpu_s") -> dict:
    """CPU ``key`` (s) to reach tip error ``target`` (m): log-log interpolation on the Pareto front.

    ``bound`` is "interpolated", "upper bound" (every run is more accurate than ``target``: the
    cheapest run's CPU) or "not reached" (cpu None).
    """
    front = pareto([dict(r, cpu_s=r[key]) for r in rows])
    if not front:
        return {"cpu_s": None, "bound": "not reached", "setting": None}
    errs = np.log([r["error_m"] for r in front])
    cpus = np.log([r["cpu_s"] for r in front])
    if np.log(target) >= errs[-1]:
        return {"cpu_s": front[-1]["cpu_s"], "bound": "upper bound", "setting": front[-1]["setting"]}
    if np.log(target) < errs[0]:
        return {"cpu_s": None, "bound": "not reached", "setting": None}
    k = int(np.searchsorted(errs, np.log(target)))
    k = max(k, 1)
    w = (np.log(target) - errs[k - 1]) / (errs[k] - errs[k - 1])
    return {"cpu_s": float(np.exp(cpus[k - 1] + w * (cpus[k] - cpus[k - 1]))),
            "bound": "interpolated", "setting": f"{front[k - 1]['setting']} .. {front[k]['setting']}"}


def best_of(rounds: list[list[dict]]) -> list[dict]:
    """Per setting, the run with the least CPU over rounds; ``cpu_rounds_s`` keeps them all."""
    out = []
    for runs in zip(*rounds):
        best = dict(min(runs, key=lambda r: r["cpu_s"]))
        best["cpu_rounds_s"] = [r["cpu_s"] for r in runs]
        out.append(best)
    return out
