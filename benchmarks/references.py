"""The default pendulum's converged tip, the reference of the speed-against-error studies.

:func:`pendulum_tip` is stored in ``benchmarks/data/reference_<scene>.npz`` and used by
``benchmarks.work_precision`` and ``benchmarks.radau_floor``. The closed forms the tests share
(the slider-crank's kinematics, the statics' large-deflection references) live with the tests,
in ``tests/integration/`` (``slider_crank_references.py``, ``statics_references.py``): the tests
import nothing of ``benchmarks``, the studies import them as ``tests.integration....`` (they run
as ``python -m benchmarks.<study>`` from the repository root).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parent / "data"


# ------------------------------------------------------------------------ the pendulum's tip
PENDULUM_TOLERANCES = ((1e-10, 1e-12), (5e-11, 5e-13))  # (rtol, atol): check, reference


def pendulum_tip(scene=None, path: str | Path | None = None) -> np.ndarray:
    """(N, 2) converged tip positions (m) of ``scene`` (default: the embedded pendulum).

    Read from ``path`` (default ``benchmarks/data/reference_<scene>.npz``); when it is missing,
    computed on the index-1 DAE at rtol 5e-11, atol 5e-13, checked against twice the tolerance
    (the difference is stored), and written with a JSON of its provenance next to it.
    """
    from dataclasses import replace

    from ancf_core.scene import load_scene
    from ancf_core.run.simulation import simulate

    from benchmarks import provenance

    scene = load_scene(None) if scene is None else scene
    path = Path(path) if path else DATA / f"reference_{scene.name}.npz"
    if path.exists():
        return np.load(path)["tip"]
    prov = provenance.envelope(f"benchmarks.references.pendulum_tip (scene {scene.name})")

    def tip(rtol, atol):
        r = simulate(replace(scene, solver=replace(scene.solver, rtol=rtol, atol=atol)),
                     form="index1")
        return np.column_stack([r["tip_x"], r["tip_y"]])

    (rc, ac), (rr, ar) = PENDULUM_TOLERANCES
    a, b = tip(rc, ac), tip(rr, ar)
    check = float(np.abs(a - b).max())
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, tip=b, halving_difference=check)
    provenance.write_json(path.with_suffix(".json"), {
        "scene": scene.name, "form": "index1", "rtol": rr, "atol": ar,
        "halving_difference_m": check, "why": "reference of benchmarks.work_precision"}, prov,
        indent=2)
    return b
